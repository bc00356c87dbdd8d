//! `pmcts.experiment`: `run_experiment`, the experiment harness of `cargo xtask experiment`
//! (`pmcts_experiment::run_experiment`) called from Python.
//!
//! The built-in experiments are the repository's `experiments/*.toml`, read at run time from
//! the repository root: `root=`, or by default the checkout this extension was built from
//! (`CARGO_MANIFEST_DIR/..`, fixed at build time). Relative paths inside an experiment file are
//! taken from that root, as `cargo xtask experiment` does.

use std::path::{Path, PathBuf};

use pmcts_experiment::{
    ExperimentConfig, ExperimentError, Overrides, RunOptions, SUMMARY_HEADER, StudyConfig,
    run_experiment as run,
};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::errors::{IntoPyResult, pmcts_error, value_error};

/// Registers the items of `pmcts.experiment` in `module`.
pub(crate) fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_function(wrap_pyfunction!(run_experiment, module)?)
}

/// The repository checkout the extension was built from (`python/..`).
fn build_root() -> PathBuf {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest_dir.parent().unwrap_or(manifest_dir).to_path_buf()
}

/// An I/O error on `path` as the matching Python exception.
fn io_error(path: &Path, what: &str, error: &std::io::Error) -> PyErr {
    let message = format!("cannot {what} {}: {error}", path.display());
    if error.kind() == std::io::ErrorKind::NotFound {
        PyFileNotFoundError::new_err(message)
    } else {
        PyOSError::new_err(message)
    }
}

/// Whether the `config` string names a file rather than a built-in experiment.
fn names_a_file(config: &str) -> bool {
    config.ends_with(".toml") || config.contains('/') || config.contains(std::path::MAIN_SEPARATOR)
}

/// The experiment file's text and its origin for messages.
fn experiment_text(config: &Bound<'_, PyAny>, root: &Path) -> PyResult<(String, String)> {
    let name = if config.is_instance_of::<PyString>() {
        let name: String = config.extract()?;
        (!names_a_file(&name)).then_some(name)
    } else {
        None
    };
    let Some(name) = name else {
        // A path: str or os.PathLike.
        let path: PathBuf = config.extract()?;
        let text = std::fs::read_to_string(&path)
            .map_err(|error| io_error(&path, "read the experiment file", &error))?;
        return Ok((text, path.display().to_string()));
    };
    let directory = root.join("experiments");
    let mut known: Vec<String> = std::fs::read_dir(&directory)
        .map_err(|error| {
            io_error(
                &directory,
                "list the built-in experiments in (pass root=, the repository checkout, or a \
                 path to a TOML file)",
                &error,
            )
        })?
        .filter_map(Result::ok)
        .filter_map(|entry| {
            let path = entry.path();
            (path.extension()? == "toml")
                .then(|| path.file_stem()?.to_str().map(str::to_owned))
                .flatten()
        })
        .collect();
    known.sort();
    if !known.contains(&name) {
        return Err::<(String, String), _>(ExperimentError::UnknownExperiment { name, known })
            .into_py_result();
    }
    let path = directory.join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path)
        .map_err(|error| io_error(&path, "read the experiment file", &error))?;
    Ok((text, format!("built-in {name} ({})", path.display())))
}

/// A Python int that must be at least 1.
fn at_least_one(name: &str, value: Option<i64>) -> PyResult<Option<u64>> {
    value
        .map(|v| {
            u64::try_from(v)
                .ok()
                .filter(|&v| v >= 1)
                .ok_or_else(|| value_error(format!("{name} must be >= 1, got {v}")))
        })
        .transpose()
}

/// The rows of `summary.csv` as dicts, numbers converted.
fn summary_rows<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyList>> {
    let text = std::fs::read_to_string(path).map_err(|error| io_error(path, "read", &error))?;
    let malformed =
        |line: usize, what: &str| pmcts_error(format!("{}:{line}: {what}", path.display()));
    let mut lines = text.lines();
    if lines.next() != Some(SUMMARY_HEADER) {
        return Err(malformed(
            1,
            &format!("expected the header {SUMMARY_HEADER}"),
        ));
    }
    let names: Vec<&str> = SUMMARY_HEADER.split(',').collect();
    let rows = PyList::empty(py);
    for (index, line) in lines.enumerate().filter(|(_, line)| !line.is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(malformed(index + 2, "wrong number of fields"));
        }
        let row = PyDict::new(py);
        row.set_item(names[0], fields[0])?;
        for column in 1..3 {
            let count: u64 = fields[column]
                .parse()
                .map_err(|_| malformed(index + 2, "not an integer"))?;
            row.set_item(names[column], count)?;
        }
        for column in 3..names.len() {
            let value: f64 = fields[column]
                .parse()
                .map_err(|_| malformed(index + 2, "not a number"))?;
            row.set_item(names[column], value)?;
        }
        rows.append(row)?;
    }
    Ok(rows)
}

/// Run an experiment: every planner on every seed, as ``cargo xtask experiment`` does.
///
/// Writes ``<out_dir>/<name>/`` (``name`` is the file's ``experiment.name``): one JSON file
/// per trial under ``trials/``, ``summary.csv``, per-decision tables, figures, ``report.md``
/// and ``manifest.json`` (see ``docs/experiments.md``). Trials already stored there by the
/// same configuration are not run again. The trials run in parallel on ``jobs`` threads with
/// the GIL released; progress bars are off, and an interrupt (Ctrl-C) takes effect only once the
/// run returns. With the default iteration budgets the results are the same, bit for bit, as
/// those of ``cargo xtask experiment`` on the same machine.
///
/// Parameters
/// ----------
/// config : str or os.PathLike
///     A built-in experiment, by name (``"synthetic"``, ``"real"``, ``"ocean"``, ...: the files
///     ``experiments/<name>.toml`` under ``root``), or the path of an experiment file (a string
///     ending in ``.toml`` or containing a path separator, or a path object). Study files (with
///     a ``[study]`` table) are not accepted.
/// out_dir : str or os.PathLike, default "results"
///     The output root (relative to the current directory).
/// quick : bool, default False
///     Apply the file's ``[quick]`` overrides (the smoke run of ``--quick``).
/// seeds : int, optional
///     Number of seeds (seed indices ``0..seeds``), overriding ``experiment.seeds``.
/// samples : int, optional
///     Samples per mission, overriding ``mission.sample_budget``.
/// jobs : int, optional
///     Worker threads. Default: one per core.
/// root : str or os.PathLike, optional
///     The repository checkout holding ``experiments/``, against which relative paths in the
///     file (grid fields) are resolved. Default: the checkout this package was built from.
///
/// Returns
/// -------
/// output_dir : pathlib.Path
///     The experiment directory ``<out_dir>/<name>``, absolute.
/// rows : list of dict
///     The rows of ``summary.csv``: ``planner`` (str), ``seed`` (int, the seed index),
///     ``samples`` (int), and the floats ``rmse``, ``mae``, ``hotspot_rmse``,
///     ``hotspot_mae`` and ``hotspot_fraction`` (hotspots: cells above the median) of that
///     planner on that seed after that many samples.
///
/// Raises
/// ------
/// ValueError
///     For an unknown built-in name (the message lists the known ones), invalid TOML, an
///     unknown key or a value out of range (naming the key), a study file, or ``seeds``,
///     ``samples`` or ``jobs`` below 1.
/// FileNotFoundError
///     If the file, or the ``experiments/`` directory of ``root``, does not exist.
/// PmctsError
///     If trials fail (the others are still run and stored), stored trials come from another
///     configuration, or an output cannot be written.
///
/// Examples
/// --------
/// >>> import tempfile
/// >>> from pmcts import run_experiment
/// >>> with tempfile.TemporaryDirectory() as out:  # doctest: +SKIP
/// ...     path, rows = run_experiment("synthetic", out_dir=out, quick=True, seeds=1, samples=20)
/// ...     sorted({row["planner"] for row in rows})
/// ['information_mcts', 'pareto_mcts', 'ucb_mcts']
#[pyfunction]
#[pyo3(
    signature = (config, out_dir = PathBuf::from("results"), quick = false, seeds = None, samples = None, jobs = None, root = None),
    text_signature = "(config, out_dir='results', quick=False, seeds=None, samples=None, jobs=None, root=None)"
)]
#[allow(clippy::too_many_arguments)]
fn run_experiment<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    out_dir: PathBuf,
    quick: bool,
    seeds: Option<i64>,
    samples: Option<i64>,
    jobs: Option<i64>,
    root: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyList>)> {
    let seeds = at_least_one("seeds", seeds)?;
    let samples = at_least_one("samples", samples)?.map(|n| n as usize);
    let jobs = at_least_one("jobs", jobs)?.map(|n| n as usize);
    let root = root.unwrap_or_else(build_root);
    let (text, origin) = experiment_text(config, &root)?;
    if StudyConfig::is_study(&text) {
        return Err(value_error(format!(
            "{origin} is a study (it has a [study] table); run_experiment runs plain experiment \
             files: run studies with `cargo xtask experiment <name>`"
        )));
    }
    let mut experiment = ExperimentConfig::from_toml(&text, &origin, quick).into_py_result()?;
    experiment.resolve_paths(&root);
    experiment
        .apply(&Overrides {
            seeds,
            samples,
            ..Overrides::default()
        })
        .into_py_result()?;
    let out_dir =
        std::path::absolute(&out_dir).map_err(|error| io_error(&out_dir, "resolve", &error))?;
    let options = RunOptions {
        out_dir,
        jobs,
        shard: None,
        show_progress: false,
        source_dir: root,
    };
    let summary = py.detach(|| run(&experiment, &options)).into_py_result()?;
    let rows = summary_rows(py, &summary.experiment_dir.join("summary.csv"))?;
    let path = py
        .import("pathlib")?
        .getattr("Path")?
        .call1((summary.experiment_dir,))?;
    Ok((path, rows))
}
