//! Running an experiment: trials in parallel on a local thread pool, each stored as it finishes;
//! finished trials skipped on a rerun; shards; merging shards; redrawing outputs.

use crate::error::ExperimentError;
use crate::figures;
use crate::manifest::{self, Host, MANIFEST_FILE, Manifest, shard_manifest_file};
use crate::progress::{Progress, TrialProgress};
use crate::report::{self, ReportContext};
use crate::rescore::{self, Rescoring};
use crate::seeding::{trial_seed, world_seed};
use crate::tables;
use crate::trials::{self, TrialRecord, TrialSpec, trial_path, write_atomically};
use pmcts_sim::record::MissionOutcome;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

/// Everything the runner needs to know about an experiment, independent of how a trial runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentPlan {
    /// The experiment's name (the output directory is `<out>/<name>`).
    pub name: String,
    /// A sentence or two for the report.
    pub description: String,
    /// Hash of everything that determines a trial's result (see `ExperimentConfig::plan`).
    pub config_hash: String,
    /// The resolved configuration, stored in the manifest.
    pub config: serde_json::Value,
    /// Planner labels, in configuration order.
    pub planners: Vec<String>,
    /// Number of seeds; the seed indices are `0..seeds`.
    pub seeds: u64,
    /// The experiment seed every world and trial seed derives from.
    pub base_seed: u64,
    /// The sample counts recorded in `summary.csv`.
    pub summary_samples: Vec<usize>,
    /// The seed index drawn in the path figures.
    pub figure_seed: u64,
    /// Samples per mission (the length of the per-trial progress bars).
    pub sample_budget: usize,
}

impl ExperimentPlan {
    /// Every trial, in trial order: for each seed index, every planner.
    #[must_use]
    pub fn trials(&self) -> Vec<TrialSpec> {
        let n_planners = self.planners.len() as u64;
        (0..self.seeds)
            .flat_map(|seed_index| {
                self.planners
                    .iter()
                    .enumerate()
                    .map(move |(planner_index, planner)| {
                        let trial_index = seed_index * n_planners + planner_index as u64;
                        TrialSpec {
                            trial_index,
                            planner_index,
                            planner: planner.clone(),
                            seed_index,
                            world_seed: world_seed(self.base_seed, seed_index),
                            trial_seed: trial_seed(self.base_seed, trial_index),
                        }
                    })
            })
            .collect()
    }
}

/// Runs one trial: a mission of `spec.planner` in the world of `spec.world_seed`, with its own
/// random stream from `spec.trial_seed`.
///
/// Implementations must be deterministic functions of `spec` (and their own configuration): the
/// runner relies on it for byte-identical outputs at any thread count.
pub trait TrialRunner: Sync {
    /// Runs the trial. `checkpoint` is a file the mission may use to save and resume its state;
    /// `progress` takes the sample count as the mission advances.
    ///
    /// # Errors
    /// Whatever stops the mission, as an [`ExperimentError`] naming the trial (usually an
    /// [`ExperimentError::Mission`] holding the mission's own error as its source).
    fn run_trial(
        &self,
        spec: &TrialSpec,
        checkpoint: &Path,
        progress: &TrialProgress,
    ) -> Result<MissionOutcome, ExperimentError>;

    /// Checks, once and before any trial runs, what every trial needs (for missions: that the
    /// world, with its field file, builds), so that a bad input is reported once instead of by
    /// every trial. `first` is the first trial that will run. Default: nothing to check.
    ///
    /// # Errors
    /// What would make the trials fail, naming the input.
    fn prepare(&self, first: &TrialSpec) -> Result<(), ExperimentError> {
        let _ = first;
        Ok(())
    }
}

/// Shard `index` of `count` (numbered from 0): the trials whose index is `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number, `0 <= index < count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// A shard, checked.
    ///
    /// # Errors
    /// [`ExperimentError::Option`] unless `count > 0` and `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Self, ExperimentError> {
        if count == 0 {
            return Err(shard_error(format!(
                "the shard count must be > 0, got {index}/{count}"
            )));
        }
        if index >= count {
            return Err(shard_error(format!(
                "the shard index must be < the count (shards are numbered from 0), got {index}/{count}"
            )));
        }
        Ok(Self { index, count })
    }

    /// Whether trial number `trial_index` belongs to this shard.
    #[must_use]
    pub fn contains(self, trial_index: u64) -> bool {
        trial_index % self.count as u64 == self.index as u64
    }
}

fn shard_error(message: String) -> ExperimentError {
    ExperimentError::Option {
        option: "--shard".to_owned(),
        message,
    }
}

impl FromStr for Shard {
    type Err = ExperimentError;

    /// Parses `i/n`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parse = |part: &str| part.trim().parse::<usize>().ok();
        match text.split_once('/') {
            Some((index, count)) => match (parse(index), parse(count)) {
                (Some(index), Some(count)) => Shard::new(index, count),
                _ => Err(shard_error(format!(
                    "expected i/n with whole numbers, got `{text}`"
                ))),
            },
            None => Err(shard_error(format!(
                "expected i/n (e.g. 0/4), got `{text}`"
            ))),
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, formatter: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(formatter, "{}/{}", self.index, self.count)
    }
}

/// How to run an experiment.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The output root; results go to `out_dir/<name>/`.
    pub out_dir: PathBuf,
    /// Worker threads (`None`: one per available core).
    pub jobs: Option<usize>,
    /// Run only this shard of the trials (no summary, figures or report: merge the shards).
    pub shard: Option<Shard>,
    /// Draw progress bars (only when standard error is a terminal).
    pub show_progress: bool,
    /// Directory whose git revision the manifest records.
    pub source_dir: PathBuf,
}

/// What a run or merge did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// The experiment directory, `<out>/<name>`.
    pub experiment_dir: PathBuf,
    /// Trials run by this invocation.
    pub trials_run: usize,
    /// Trials found finished and skipped.
    pub trials_skipped: usize,
    /// Output files written besides the trials (tables, report, figures, manifest).
    pub outputs: Vec<PathBuf>,
    /// Wall-clock time (seconds).
    pub wall_time_seconds: f64,
}

/// The file holding a trial's mission checkpoint while it runs.
#[must_use]
pub fn checkpoint_path(experiment_dir: &Path, spec: &TrialSpec) -> PathBuf {
    experiment_dir
        .join("checkpoints")
        .join(format!("{}.bin", spec.file_stem()))
}

/// Writes, syncs and removes a probe file in `dir`: an error naming `dir` if it is not writable
/// (read-only, full, or not a directory).
///
/// The probe is named like the temporary files of [`write_atomically`](crate::trials::write_atomically)
/// (`.<name>.<pid>.tmp`), so a process killed between its creation and its removal leaves the same
/// harmless, never-read leftover as a killed write.
fn check_writable(dir: &Path) -> Result<(), ExperimentError> {
    let probe = dir.join(format!(".write-probe.{}.tmp", std::process::id()));
    let result = std::fs::File::create(&probe).and_then(|mut file| {
        std::io::Write::write_all(&mut file, b"probe")?;
        file.sync_all()
    });
    let _ = std::fs::remove_file(&probe);
    result.map_err(|source| ExperimentError::io(dir, source))
}

/// Checks that a stored trial belongs to this plan and is the trial `spec`.
fn check_stored(
    path: &Path,
    stored: &TrialRecord,
    plan: &ExperimentPlan,
    spec: &TrialSpec,
) -> Result<(), ExperimentError> {
    if stored.config_hash != plan.config_hash {
        return Err(ExperimentError::ConfigMismatch {
            path: path.to_path_buf(),
            stored: stored.config_hash.clone(),
            expected: plan.config_hash.clone(),
        });
    }
    if stored.experiment != plan.name || &stored.spec != spec {
        return Err(ExperimentError::Merge {
            path: path.to_path_buf(),
            message: format!(
                "the file holds trial {:?} of experiment `{}`, expected {:?} of `{}`",
                stored.spec, stored.experiment, spec, plan.name
            ),
        });
    }
    Ok(())
}

/// The trials of `plan` selected by `options.shard`: those already stored in `experiment_dir`
/// (read and checked against the plan) and those still to run.
fn stored_and_pending(
    plan: &ExperimentPlan,
    options: &RunOptions,
    experiment_dir: &Path,
) -> Result<(Vec<TrialRecord>, Vec<TrialSpec>), ExperimentError> {
    let mut stored = Vec::new();
    let mut pending = Vec::new();
    let selected = plan.trials().into_iter().filter(|spec| {
        options
            .shard
            .is_none_or(|shard| shard.contains(spec.trial_index))
    });
    for spec in selected {
        let path = trial_path(experiment_dir, &spec);
        if path.exists() {
            let record = TrialRecord::read(&path)?;
            check_stored(&path, &record, plan, &spec)?;
            stored.push(record);
        } else {
            pending.push(spec);
        }
    }
    Ok((stored, pending))
}

/// Runs the trials of `plan` (those of `options.shard`), skipping finished ones, then writes the
/// summary, per-decision tables, report, figures and manifest (for a shard: the shard manifest).
///
/// Every finished trial is written to `<out>/<name>/trials/<planner>-seed<k>.json` as soon as it
/// finishes. A stored trial with another configuration hash is an error
/// ([`ExperimentError::ConfigMismatch`]) raised before any trial runs, so results are never
/// overwritten or mixed. A failing trial does not stop the others; the run then reports every
/// failure ([`ExperimentError::Trials`]) and writes no summary.
///
/// # Errors
/// As described above, plus I/O errors naming the file.
pub fn run_plan<R: TrialRunner>(
    plan: &ExperimentPlan,
    runner: &R,
    options: &RunOptions,
) -> Result<RunSummary, ExperimentError> {
    let start = RunStart::now(&options.source_dir);
    let experiment_dir = options.out_dir.join(&plan.name);
    let jobs = thread_count(options.jobs)?;
    let (mut finished, pending) = stored_and_pending(plan, options, &experiment_dir)?;
    let trials = TrialCounts {
        run: pending.len(),
        skipped: finished.len(),
    };
    // A read-only or full output directory, and an input every trial needs, are errors before
    // any trial runs.
    prepare_output(&experiment_dir)?;
    if let Some(first) = pending.first() {
        runner.prepare(first)?;
    }
    let pool = thread_pool(jobs)?;
    finished.extend(run_pending(
        plan,
        runner,
        options,
        &experiment_dir,
        &pool,
        &pending,
    )?);
    finished.sort_by_key(|record| record.spec.trial_index);
    // Every trial finished, so no checkpoint is left; an error here only means the directory
    // was never created or holds someone else's files, and either way it is left alone.
    let _ = std::fs::remove_dir(experiment_dir.join("checkpoints"));

    let started = start.instant;
    let mut manifest = run_manifest(plan, options, start, trials, jobs);
    let outputs = if let Some(shard) = options.shard {
        manifest.wall_time_seconds = started.elapsed().as_secs_f64();
        let path = experiment_dir.join(shard_manifest_file(shard.index, shard.count));
        write_atomically(&path, &manifest.to_json(&path)?)?;
        vec![path]
    } else {
        // On the run's own pool, so that --jobs also bounds the re-scoring.
        let (mut outputs, figure_result) =
            pool.install(|| write_outputs(&experiment_dir, &manifest, &finished))?;
        manifest.wall_time_seconds = started.elapsed().as_secs_f64();
        let path = experiment_dir.join(MANIFEST_FILE);
        write_atomically(&path, &manifest.to_json(&path)?)?;
        outputs.push(path);
        figure_result?;
        outputs
    };
    Ok(RunSummary {
        experiment_dir,
        trials_run: trials.run,
        trials_skipped: trials.skipped,
        outputs,
        wall_time_seconds: manifest.wall_time_seconds,
    })
}

/// When a run started and from which source, as its manifest records them.
struct RunStart {
    instant: Instant,
    started_at: String,
    git_revision: String,
    git_dirty: Option<bool>,
}

impl RunStart {
    /// Now, with the git revision of `source_dir`: the source the trials run from, asked before
    /// they run, since a run can take hours and the working tree can move on meanwhile.
    fn now(source_dir: &Path) -> Self {
        let instant = Instant::now();
        let started_at = manifest::utc_timestamp(manifest::unix_seconds_now());
        let (git_revision, git_dirty) = manifest::git_revision(source_dir);
        Self {
            instant,
            started_at,
            git_revision,
            git_dirty,
        }
    }
}

/// The trials a run ran, and those it found finished and skipped.
#[derive(Clone, Copy)]
struct TrialCounts {
    run: usize,
    skipped: usize,
}

/// Creates the experiment directory and its `trials/`, and checks that both can be written.
fn prepare_output(experiment_dir: &Path) -> Result<(), ExperimentError> {
    std::fs::create_dir_all(trials::trials_dir(experiment_dir))
        .map_err(|source| ExperimentError::io(experiment_dir, source))?;
    check_writable(&trials::trials_dir(experiment_dir))?;
    check_writable(experiment_dir)
}

/// A thread pool of `jobs` worker threads.
fn thread_pool(jobs: usize) -> Result<rayon::ThreadPool, ExperimentError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|error| ExperimentError::ThreadPool {
            message: error.to_string(),
        })
}

/// Runs the `pending` trials on `pool` (each stored as it finishes, with a progress bar when
/// `options` ask for them) and returns their records in `pending`'s order; a failing trial does
/// not stop the others, and every failure is reported together ([`ExperimentError::Trials`]).
fn run_pending<R: TrialRunner>(
    plan: &ExperimentPlan,
    runner: &R,
    options: &RunOptions,
    experiment_dir: &Path,
    pool: &rayon::ThreadPool,
    pending: &[TrialSpec],
) -> Result<Vec<TrialRecord>, ExperimentError> {
    let progress = Progress::new(options.show_progress, pending.len(), plan.sample_budget);
    let results: Vec<Result<TrialRecord, ExperimentError>> = pool.install(|| {
        pending
            .par_iter()
            .map(|spec| {
                let bar = progress.start_trial(&spec.file_stem());
                let result = run_one(plan, runner, experiment_dir, spec, &bar);
                progress.finish_trial(bar);
                result
            })
            .collect()
    });
    progress.finish();
    let mut records = Vec::with_capacity(results.len());
    let mut failures = Vec::new();
    for result in results {
        match result {
            Ok(record) => records.push(record),
            Err(error) => failures.push(error),
        }
    }
    if failures.is_empty() {
        Ok(records)
    } else {
        Err(ExperimentError::Trials { failures })
    }
}

/// The manifest of a run of `plan` that started at `start` and ran `trials` on `jobs` threads
/// (its wall time still 0).
fn run_manifest(
    plan: &ExperimentPlan,
    options: &RunOptions,
    start: RunStart,
    trials: TrialCounts,
    jobs: usize,
) -> Manifest {
    Manifest {
        format: manifest::MANIFEST_FORMAT,
        experiment: plan.name.clone(),
        crate_version: env!("CARGO_PKG_VERSION").to_owned(),
        git_revision: start.git_revision,
        git_dirty: start.git_dirty,
        config_hash: plan.config_hash.clone(),
        config: plan.config.clone(),
        planners: plan.planners.clone(),
        seeds: (0..plan.seeds).collect(),
        summary_samples: plan.summary_samples.clone(),
        figure_seed: plan.figure_seed,
        shard: options.shard.map(|shard| shard.to_string()),
        merged_from: Vec::new(),
        trials_run: trials.run,
        trials_skipped: trials.skipped,
        jobs,
        host: Host::current(),
        started_at: start.started_at,
        wall_time_seconds: 0.0,
    }
}

/// The worker threads of `--jobs` (`None`: one per available core).
fn thread_count(jobs: Option<usize>) -> Result<usize, ExperimentError> {
    match jobs {
        Some(0) => Err(ExperimentError::Option {
            option: "--jobs".to_owned(),
            message: "must be > 0, got 0".to_owned(),
        }),
        Some(jobs) => Ok(jobs),
        None => Ok(std::thread::available_parallelism().map_or(1, usize::from)),
    }
}

fn run_one<R: TrialRunner>(
    plan: &ExperimentPlan,
    runner: &R,
    experiment_dir: &Path,
    spec: &TrialSpec,
    progress: &TrialProgress,
) -> Result<TrialRecord, ExperimentError> {
    let checkpoint = checkpoint_path(experiment_dir, spec);
    if let Some(dir) = checkpoint.parent() {
        std::fs::create_dir_all(dir).map_err(|source| ExperimentError::io(dir, source))?;
    }
    let outcome = runner.run_trial(spec, &checkpoint, progress)?;
    let record = TrialRecord {
        experiment: plan.name.clone(),
        config_hash: plan.config_hash.clone(),
        spec: spec.clone(),
        outcome,
    };
    let path = trial_path(experiment_dir, spec);
    write_atomically(&path, &record.to_json(&path)?)?;
    if checkpoint.exists() {
        std::fs::remove_file(&checkpoint)
            .map_err(|source| ExperimentError::io(&checkpoint, source))?;
    }
    Ok(record)
}

/// Writes `summary.csv`, `all_decisions.csv`, `decisions/*.csv`, `report.md` and
/// `figures/*.png` for `records`,
/// and, when the configuration asks for it (`experiment.rescore`), `rescored.csv` and
/// `common_hyperparameters.csv` (computed on the current rayon pool).
///
/// Returns the files written and, separately, the outcome of drawing the figures, so that a
/// caller can still write its manifest when drawing fails.
fn write_outputs(
    experiment_dir: &Path,
    manifest: &Manifest,
    records: &[TrialRecord],
) -> Result<(Vec<PathBuf>, Result<(), ExperimentError>), ExperimentError> {
    let mut ordered: Vec<&TrialRecord> = records.iter().collect();
    ordered.sort_by_key(|record| (record.spec.planner_index, record.spec.seed_index));
    let ordered: Vec<TrialRecord> = ordered.into_iter().cloned().collect();
    let mut outputs = write_tables(experiment_dir, manifest, &ordered)?;
    let rescoring = rescore::requested(&manifest.config)?.map(|gp| rescore::rescore(&gp, &ordered));
    if let Some(rescoring) = &rescoring {
        outputs.extend(rescoring.write(experiment_dir)?);
    }
    let context = report_context(manifest, rescoring.as_ref());
    let path = experiment_dir.join("report.md");
    write_atomically(&path, report::render(&context, &ordered).as_bytes())?;
    outputs.push(path);
    let figure_result = match figures::draw_all(
        &experiment_dir.join("figures"),
        &manifest.planners,
        &ordered,
        manifest.figure_seed,
    ) {
        Ok(written) => {
            outputs.extend(written);
            Ok(())
        }
        Err(error) => Err(error),
    };
    Ok((outputs, figure_result))
}

/// Writes `summary.csv`, `all_decisions.csv` and `decisions/*.csv` for `ordered` and returns
/// the files written.
fn write_tables(
    experiment_dir: &Path,
    manifest: &Manifest,
    ordered: &[TrialRecord],
) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut outputs = Vec::with_capacity(ordered.len() + 1);
    let path = experiment_dir.join("summary.csv");
    write_atomically(
        &path,
        tables::summary_csv(ordered, &manifest.summary_samples).as_bytes(),
    )?;
    outputs.push(path);
    let path = experiment_dir.join(tables::ALL_DECISIONS_FILE);
    write_atomically(&path, tables::all_decisions_csv(ordered).as_bytes())?;
    outputs.push(path);
    if let Some(text) = crate::evaluation::evaluations_csv(ordered) {
        let path = experiment_dir.join(crate::evaluation::EVALUATIONS_FILE);
        write_atomically(&path, text.as_bytes())?;
        outputs.push(path);
    }
    for record in ordered {
        let path = experiment_dir
            .join("decisions")
            .join(format!("{}.csv", record.spec.file_stem()));
        write_atomically(
            &path,
            tables::decisions_csv(&record.outcome.decisions).as_bytes(),
        )?;
        outputs.push(path);
    }
    Ok(outputs)
}

/// What the report needs from the manifest (and the re-scoring, if any).
fn report_context<'a>(
    manifest: &'a Manifest,
    rescoring: Option<&'a Rescoring>,
) -> ReportContext<'a> {
    let experiment_settings = manifest.config.get("experiment");
    let description = experiment_settings
        .and_then(|settings| settings.get("description"))
        .and_then(serde_json::Value::as_str)
        .unwrap_or_default();
    let base_seed = experiment_settings
        .and_then(|settings| settings.get("base_seed"))
        .and_then(serde_json::Value::as_u64)
        .unwrap_or_default();
    let mission_settings = manifest.config.get("mission");
    let budget_and_interval = mission_settings.and_then(|mission| {
        let budget = mission.get("sample_budget")?.as_u64()?;
        let interval = mission.get("robot")?.get("sampling_interval")?.as_f64()?;
        Some((usize::try_from(budget).ok()?, interval))
    });
    ReportContext {
        experiment: &manifest.experiment,
        description,
        planners: &manifest.planners,
        base_seed,
        config_hash: &manifest.config_hash,
        summary_samples: &manifest.summary_samples,
        figure_seed: manifest.figure_seed,
        budget_and_interval,
        rescoring,
    }
}

/// The manifests of an experiment directory: `manifest.json` and any shard manifests.
fn read_manifests(dir: &Path) -> Result<Vec<(PathBuf, Manifest)>, ExperimentError> {
    let entries = std::fs::read_dir(dir).map_err(|source| ExperimentError::io(dir, source))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry
            .map_err(|source| ExperimentError::io(dir, source))?
            .path();
        let name = path
            .file_name()
            .map(|name| name.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name == MANIFEST_FILE || (name.starts_with("manifest-shard-") && name.ends_with(".json"))
        {
            paths.push(path);
        }
    }
    paths.sort();
    if paths.is_empty() {
        return Err(ExperimentError::MissingResults {
            path: dir.to_path_buf(),
            message: "no manifest.json or manifest-shard-*.json: not an experiment directory"
                .to_owned(),
        });
    }
    paths
        .into_iter()
        .map(|path| Manifest::read(&path).map(|manifest| (path, manifest)))
        .collect()
}

/// Joins the trials of shard directories (each an `<out>/<name>` directory of a `--shard` run, or
/// of a whole run) into `out_dir/<name>/` and writes the summary, tables, report, figures and a
/// merged manifest there.
///
/// All shards must belong to the same experiment and configuration hash; a trial present in
/// several shards must be identical in all; and every trial of the planners x seeds named by the
/// manifests must be present.
///
/// # Errors
/// [`ExperimentError::Merge`] or [`ExperimentError::MissingResults`] naming the directory or file
/// at fault, I/O errors, figure errors.
pub fn merge(
    shard_dirs: &[PathBuf],
    out_dir: &Path,
    source_dir: &Path,
) -> Result<RunSummary, ExperimentError> {
    let started = Instant::now();
    let started_at = manifest::utc_timestamp(manifest::unix_seconds_now());
    let Some(first_dir) = shard_dirs.first() else {
        return Err(ExperimentError::Option {
            option: "merge".to_owned(),
            message: "no directory given".to_owned(),
        });
    };
    let manifests = read_shard_manifests(shard_dirs)?;
    let reference = &manifests[0].1;
    let seeds = merged_seeds(&manifests);
    let trials = collect_shard_trials(shard_dirs, reference)?;
    check_complete(&trials, &seeds, reference, first_dir)?;

    let experiment_dir = out_dir.join(&reference.experiment);
    let records = write_merged_trials(&experiment_dir, &trials, &seeds, reference)?;
    let mut merged = merged_manifest(&manifests, seeds, shard_dirs, source_dir, started_at);
    let (mut outputs, figure_result) = write_outputs(&experiment_dir, &merged, &records)?;
    // A merged run's wall time: the sum over the shards' runs plus the merge itself.
    merged.wall_time_seconds = manifests
        .iter()
        .map(|(_, manifest)| manifest.wall_time_seconds)
        .sum::<f64>()
        + started.elapsed().as_secs_f64();
    let path = experiment_dir.join(MANIFEST_FILE);
    write_atomically(&path, &merged.to_json(&path)?)?;
    outputs.push(path);
    figure_result?;
    Ok(RunSummary {
        experiment_dir,
        trials_run: 0,
        trials_skipped: records.len(),
        outputs,
        wall_time_seconds: started.elapsed().as_secs_f64(),
    })
}

/// The manifests of every shard directory, in order, checked to be of one experiment and
/// configuration hash (those of the first manifest, which the merge takes as its reference).
fn read_shard_manifests(
    shard_dirs: &[PathBuf],
) -> Result<Vec<(PathBuf, Manifest)>, ExperimentError> {
    let mut manifests = Vec::new();
    for dir in shard_dirs {
        manifests.extend(read_manifests(dir)?);
    }
    let (_, reference) = &manifests[0];
    for (path, manifest) in &manifests {
        if manifest.experiment != reference.experiment
            || manifest.config_hash != reference.config_hash
        {
            return Err(ExperimentError::Merge {
                path: path.clone(),
                message: format!(
                    "experiment `{}` with configuration hash {}, but {} holds `{}` with hash {}",
                    manifest.experiment,
                    manifest.config_hash,
                    shard_dirs[0].display(),
                    reference.experiment,
                    reference.config_hash
                ),
            });
        }
    }
    Ok(manifests)
}

/// The seed indices of all the manifests, sorted, each once.
fn merged_seeds(manifests: &[(PathBuf, Manifest)]) -> Vec<u64> {
    let mut seeds: Vec<u64> = manifests
        .iter()
        .flat_map(|(_, manifest)| manifest.seeds.iter().copied())
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    seeds
}

/// A trial as a shard holds it: its file, its record, and the bytes the merge writes for it.
struct ShardTrial {
    path: PathBuf,
    record: TrialRecord,
    bytes: Vec<u8>,
}

/// Every trial of the shard directories by file stem, each checked to be of the `reference`
/// experiment and configuration; a trial held by several shards must be the same in all.
fn collect_shard_trials(
    shard_dirs: &[PathBuf],
    reference: &Manifest,
) -> Result<BTreeMap<String, ShardTrial>, ExperimentError> {
    let mut by_stem: BTreeMap<String, ShardTrial> = BTreeMap::new();
    for dir in shard_dirs {
        if !trials::trials_dir(dir).exists() {
            continue;
        }
        for record in trials::read_all(dir)? {
            let path = trial_path(dir, &record.spec);
            if record.config_hash != reference.config_hash
                || record.experiment != reference.experiment
            {
                return Err(ExperimentError::ConfigMismatch {
                    path,
                    stored: record.config_hash,
                    expected: reference.config_hash.clone(),
                });
            }
            let bytes = record.to_json(&path)?;
            let stem = record.spec.file_stem();
            if let Some(other) = by_stem.get(&stem) {
                if other.bytes != bytes {
                    return Err(ExperimentError::Merge {
                        path,
                        message: format!(
                            "differs from {} (the same trial with other results)",
                            other.path.display()
                        ),
                    });
                }
                continue;
            }
            by_stem.insert(
                stem,
                ShardTrial {
                    path,
                    record,
                    bytes,
                },
            );
        }
    }
    Ok(by_stem)
}

/// Whether `record` is one of the merged experiment's trials: of one of its `seeds` and of a
/// planner of the `reference` manifest.
fn in_merge(record: &TrialRecord, seeds: &[u64], reference: &Manifest) -> bool {
    seeds.contains(&record.spec.seed_index) && reference.planners.contains(&record.spec.planner)
}

/// An error naming `first_dir` and the first missing trial unless `trials` hold every planner
/// of the `reference` manifest on every one of the `seeds`.
fn check_complete(
    trials: &BTreeMap<String, ShardTrial>,
    seeds: &[u64],
    reference: &Manifest,
    first_dir: &Path,
) -> Result<(), ExperimentError> {
    let expected = seeds.len() * reference.planners.len();
    let present: Vec<&TrialRecord> = trials
        .values()
        .map(|trial| &trial.record)
        .filter(|record| in_merge(record, seeds, reference))
        .collect();
    if present.len() >= expected {
        return Ok(());
    }
    let missing: Vec<String> = seeds
        .iter()
        .flat_map(|seed| {
            reference
                .planners
                .iter()
                .map(move |planner| (planner, *seed))
        })
        .filter(|(planner, seed)| {
            !present
                .iter()
                .any(|record| &&record.spec.planner == planner && record.spec.seed_index == *seed)
        })
        .map(|(planner, seed)| format!("{planner}-seed{seed:04}"))
        .collect();
    Err(ExperimentError::MissingResults {
        path: first_dir.to_path_buf(),
        message: format!(
            "{} of {expected} trials missing (first: {}); merge every shard",
            missing.len(),
            missing.first().map_or("?", String::as_str)
        ),
    })
}

/// Writes every trial into `experiment_dir` (leaving a file that already holds the same bytes
/// alone) and returns the merged experiment's trials in trial order.
fn write_merged_trials(
    experiment_dir: &Path,
    trials: &BTreeMap<String, ShardTrial>,
    seeds: &[u64],
    reference: &Manifest,
) -> Result<Vec<TrialRecord>, ExperimentError> {
    let mut records = Vec::with_capacity(trials.len());
    for trial in trials.values() {
        let path = trial_path(experiment_dir, &trial.record.spec);
        let unchanged = std::fs::read(&path).is_ok_and(|existing| existing == trial.bytes);
        if !unchanged {
            write_atomically(&path, &trial.bytes)?;
        }
        if in_merge(&trial.record, seeds, reference) {
            records.push(trial.record.clone());
        }
    }
    records.sort_by_key(|record| record.spec.trial_index);
    Ok(records)
}

/// The manifest of the merge of `manifests` (the first one the reference), over `seeds`, from
/// `shard_dirs`, started at `started_at` (its wall time still 0).
fn merged_manifest(
    manifests: &[(PathBuf, Manifest)],
    seeds: Vec<u64>,
    shard_dirs: &[PathBuf],
    source_dir: &Path,
    started_at: String,
) -> Manifest {
    let (git_revision, git_dirty) = manifest::git_revision(source_dir);
    let merged_from: Vec<String> = shard_dirs
        .iter()
        .map(|dir| dir.display().to_string())
        .collect();
    Manifest {
        git_revision,
        git_dirty,
        seeds,
        shard: None,
        merged_from,
        trials_run: manifests
            .iter()
            .map(|(_, manifest)| manifest.trials_run)
            .sum(),
        trials_skipped: 0,
        jobs: manifests
            .iter()
            .map(|(_, manifest)| manifest.jobs)
            .max()
            .unwrap_or(1),
        host: Host::current(),
        started_at,
        wall_time_seconds: 0.0,
        ..manifests[0].1.clone()
    }
}

/// Rewrites the summary, tables, report and figures of an experiment directory from its stored
/// trials and `manifest.json` (the manifest itself is left as it is).
///
/// # Errors
/// [`ExperimentError::MissingResults`] without a manifest or with missing trials; trial-file,
/// I/O and figure errors.
pub fn redraw(experiment_dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
    let path = experiment_dir.join(MANIFEST_FILE);
    if !path.exists() {
        return Err(ExperimentError::MissingResults {
            path: experiment_dir.to_path_buf(),
            message: format!("no {MANIFEST_FILE}: run the experiment, or merge its shards, first"),
        });
    }
    let manifest = Manifest::read(&path)?;
    let mut records = Vec::new();
    for record in trials::read_all(experiment_dir)? {
        let in_plan = manifest.seeds.contains(&record.spec.seed_index)
            && manifest.planners.contains(&record.spec.planner);
        if !in_plan {
            continue;
        }
        if record.config_hash != manifest.config_hash {
            return Err(ExperimentError::ConfigMismatch {
                path: trial_path(experiment_dir, &record.spec),
                stored: record.config_hash,
                expected: manifest.config_hash,
            });
        }
        records.push(record);
    }
    let expected = manifest.seeds.len() * manifest.planners.len();
    if records.len() != expected {
        return Err(ExperimentError::MissingResults {
            path: experiment_dir.to_path_buf(),
            message: format!(
                "{} of the manifest's {expected} trials are stored",
                records.len()
            ),
        });
    }
    records.sort_by_key(|record| record.spec.trial_index);
    let (outputs, figure_result) = write_outputs(experiment_dir, &manifest, &records)?;
    figure_result?;
    Ok(outputs)
}

#[cfg(test)]
mod tests {
    use super::check_writable;

    #[test]
    fn only_a_writable_directory_passes_the_probe() {
        let dir = std::env::temp_dir().join(format!("pmcts-runner-probe-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        check_writable(&dir).unwrap();
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "the probe is removed"
        );
        // Not a directory, and missing: errors naming the path.
        let file = dir.join("a-file");
        std::fs::write(&file, b"x").unwrap();
        for path in [file.clone(), dir.join("missing")] {
            let error = check_writable(&path).unwrap_err();
            assert!(
                error.to_string().contains(&path.display().to_string()),
                "{error}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_directory_the_process_cannot_write_fails_the_probe() {
        use std::os::unix::fs::PermissionsExt;
        let dir =
            std::env::temp_dir().join(format!("pmcts-runner-readonly-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o555)).unwrap();
        // Whether this process may write there anyway (root may): the probe must agree.
        let direct = std::fs::write(dir.join("direct"), b"x").is_ok();
        let _ = std::fs::remove_file(dir.join("direct"));
        let probe = check_writable(&dir);
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        match probe {
            Ok(()) => assert!(
                direct,
                "the probe passed a directory that cannot be written"
            ),
            Err(error) => {
                assert!(!direct, "the probe failed a writable directory: {error}");
                assert!(
                    error.to_string().contains(&dir.display().to_string()),
                    "{error}"
                );
            }
        }
    }
}
