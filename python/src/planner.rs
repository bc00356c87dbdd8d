//! `pmcts.planner`: the online planner of one robot (`Planner`, a
//! `pmcts_sim::online::OnlinePlanner`) and what a decision returns (`Plan`, `RootChild`).
//!
//! The planner's state lives behind a `Mutex`, so the class is `frozen` (no borrow flags) and
//! every method takes `&self`. The lock is only ever taken with the GIL released
//! ([`Planner::locked`]): a thread that waits for it never holds the GIL, so two Python threads
//! sharing a planner serialise their calls instead of deadlocking or raising.
//!
//! Settings arrive as Python dicts, written as JSON by Python's own `json.dumps` and read by
//! serde_json into the same `MissionConfig` / `PlannerConfig` as the experiment files'
//! `[mission]` and `[[planners]]` tables (unknown keys rejected), with the path of a bad key in
//! the message (`mission.search.iterations: invalid type ...`).

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pmcts_core::search::{Budget, ChildStats};
use pmcts_motion::Pose2;
use pmcts_sim::GridSpec;
use pmcts_sim::config::{
    MAX_ESTIMATION_CELLS, MissionConfig, PlannerConfig, ValidMission, ValidPlanner,
};
use pmcts_sim::online::{
    Announcement, Estimate, ModelUpdate, OnlinePlanner, Plan as OnlinePlan, TeamSettings,
    TeammateHotspots,
};
use pmcts_sim::world::{CellMask, Mask};
use pyo3::IntoPyObjectExt;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::convert::{format_shape, matrix, vector};
use crate::errors::{IntoPyResult, pmcts_error, value_error};

/// Registers the items of `pmcts.planner` in `module`.
pub(crate) fn register(module: &Bound<'_, PyModule>) -> PyResult<()> {
    module.add_class::<Planner>()?;
    module.add_class::<Plan>()?;
    module.add_class::<RootChild>()?;
    Ok(())
}

/// The largest planning grid: the planner keeps the GP's full covariance over its cells,
/// `8 cells^2` bytes, here at most 1 GiB (the default `world.planning_memory_limit_mb` of the
/// experiment files), so that a typo fails at once instead of exhausting memory.
const MAX_PLANNING_CELLS: usize = 11_585;

/// `value` as JSON text, written by Python's `json.dumps` (NaN and infinities refused).
fn json_text(value: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    let py = value.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    let text = py
        .import("json")?
        .call_method("dumps", (value,), Some(&kwargs))
        .map_err(|error| {
            if error.is_instance_of::<PyTypeError>(py) {
                PyTypeError::new_err(format!(
                    "{name} must hold only JSON values (dicts with str keys, lists, str, int, \
                     float, bool, None): {error}"
                ))
            } else {
                value_error(format!(
                    "{name} holds a value that JSON cannot represent (NaN and infinities are \
                     not allowed): {error}"
                ))
            }
        })?;
    text.extract()
}

/// A serde_json error's message without its position (which is in `json.dumps`'s text, never
/// seen by the user).
fn json_message(error: &serde_json::Error) -> String {
    let message = error.to_string();
    let suffix = format!(" at line {} column {}", error.line(), error.column());
    match message.strip_suffix(&suffix) {
        Some(message) => message.to_owned(),
        None => message,
    }
}

/// `text` (JSON) as a `T`; the error names the dotted path of the bad key under `name`.
fn from_json<T: DeserializeOwned>(text: &str, name: &str) -> PyResult<T> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut deserializer).map_err(|error| {
        let path = error.path().to_string();
        let key = if path == "." {
            name.to_owned()
        } else {
            format!("{name}.{path}")
        };
        value_error(format!("{key}: {}", json_message(error.inner())))
    })
}

/// `text` (JSON) as a planner; the error names the bad key.
///
/// `PlannerConfig` is an internally tagged enum, for which serde buffers the keys and loses
/// their path; the bad key is then found by reading each key alone beside `kind`.
fn planner_from_json(text: &str) -> PyResult<PlannerConfig> {
    from_json(text, "planner").map_err(|error| {
        let Ok(serde_json::Value::Object(table)) = serde_json::from_str(text) else {
            return error;
        };
        let Some(kind) = table.get("kind") else {
            return error;
        };
        table
            .iter()
            .filter(|(key, _)| *key != "kind")
            .find_map(|(key, value)| {
                let alone = serde_json::json!({ "kind": kind, key.as_str(): value });
                serde_json::from_value::<PlannerConfig>(alone)
                    .err()
                    .map(|e| value_error(format!("planner.{key}: {}", json_message(&e))))
            })
            .unwrap_or(error)
    })
}

/// A config as a Python dict (through `json.loads`).
fn to_python<'py, T: Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|error| pmcts_error(format!("cannot write the settings as JSON: {error}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The `mission` argument, validated: `None` (every default) or a dict of `[mission]` keys.
fn mission_config(mission: Option<&Bound<'_, PyAny>>) -> PyResult<ValidMission> {
    let Some(mission) = mission.filter(|m| !m.is_none()) else {
        return MissionConfig::default().validate().into_py_result();
    };
    if !mission.is_instance_of::<PyDict>() {
        return Err(PyTypeError::new_err(format!(
            "mission must be None or a dict of the [mission] keys of an experiment file, got {}",
            mission.get_type().name()?
        )));
    }
    let config: MissionConfig = from_json(&json_text(mission, "mission")?, "mission")?;
    config.validate().into_py_result()
}

/// The `planner` argument, validated: a kind (`"pareto_mcts"`, ...) or a dict with `"kind"`.
fn planner_config(planner: Option<&Bound<'_, PyAny>>) -> PyResult<ValidPlanner> {
    let text = match planner.filter(|p| !p.is_none()) {
        None => r#"{"kind":"pareto_mcts"}"#.to_owned(),
        Some(kind) if kind.is_instance_of::<PyString>() => {
            let kind: String = kind.extract()?;
            serde_json::json!({ "kind": kind }).to_string()
        }
        Some(table) if table.is_instance_of::<PyDict>() => json_text(table, "planner")?,
        Some(other) => {
            return Err(PyTypeError::new_err(format!(
                "planner must be a kind ('pareto_mcts', 'information_mcts', 'ucb_mcts', \
                 'weighted_sum_mcts', 'lawnmower') or a dict with a 'kind' key, got {}",
                other.get_type().name()?
            )));
        }
    };
    planner_from_json(&text)?.validate().into_py_result()
}

/// `(x_min, x_max, y_min, y_max)`, finite and of positive extent.
fn area_bounds(area: &[f64]) -> PyResult<[f64; 4]> {
    let &[x_min, x_max, y_min, y_max] = area else {
        return Err(value_error(format!(
            "area must be (x_min, x_max, y_min, y_max), got {} values",
            area.len()
        )));
    };
    if !(area.iter().all(|v| v.is_finite()) && x_min < x_max && y_min < y_max) {
        return Err(value_error(format!(
            "area = ({x_min}, {x_max}, {y_min}, {y_max}) must be finite with x_min < x_max and \
             y_min < y_max"
        )));
    }
    Ok([x_min, x_max, y_min, y_max])
}

/// A `(rows, cols)` shape with at least `min` rows and columns.
fn grid_shape(shape: &[i64], name: &str, min: i64) -> PyResult<(usize, usize)> {
    match *shape {
        [rows, cols] if rows >= min && cols >= min => Ok((rows as usize, cols as usize)),
        _ => Err(value_error(format!(
            "{name} must be (rows, cols) with rows, cols >= {min}, got {shape:?}"
        ))),
    }
}

/// The grid of `rows x cols` cells over `area`.
fn grid_over(area: [f64; 4], rows: usize, cols: usize) -> GridSpec {
    let [x_min, x_max, y_min, y_max] = area;
    GridSpec {
        rows,
        cols,
        x_min,
        x_max,
        y_min,
        y_max,
    }
}

/// The mask argument: a bool array of the planning grid's shape, copied row-major.
fn mask_flags(mask: &Bound<'_, PyAny>, rows: usize, cols: usize) -> PyResult<Vec<bool>> {
    let py = mask.py();
    let numpy = py.import("numpy")?;
    let array = if mask.is_instance_of::<PyUntypedArray>() {
        mask.clone()
    } else {
        numpy
            .call_method1("asarray", (mask,))
            .map_err(|error| value_error(format!("mask is not a rectangular array: {error}")))?
    };
    let untyped = array.cast::<PyUntypedArray>()?;
    let dtype = untyped.dtype();
    if dtype.kind() != b'b' {
        return Err(PyTypeError::new_err(format!(
            "mask must be a bool array (True = allowed), got an array of {}",
            dtype.repr()?
        )));
    }
    if untyped.shape() != [rows, cols] {
        return Err(value_error(format!(
            "mask must have the shape of planning_shape, ({rows}, {cols}), got an array of \
             shape {}",
            format_shape(untyped.shape())
        )));
    }
    let contiguous = numpy.call_method1("ascontiguousarray", (array,))?;
    let flags = contiguous.cast_into::<PyArrayDyn<bool>>()?;
    Ok(flags.readonly().as_slice()?.to_vec())
}

/// A count given as a Python int: at least 1 and below 2**64.
fn positive_count(name: &str, value: i128) -> PyResult<u64> {
    u64::try_from(value)
        .ok()
        .filter(|&count| count >= 1)
        .ok_or_else(|| value_error(format!("{name} must be in [1, 2**64), got {value}")))
}

/// The budget of one `plan` call, or `None` for the mission's.
fn call_budget(iterations: Option<i128>, time_limit: Option<f64>) -> PyResult<Option<Budget>> {
    let iterations = iterations
        .map(|n| positive_count("iterations", n))
        .transpose()?;
    let time_limit = time_limit
        .map(|seconds| {
            Duration::try_from_secs_f64(seconds)
                .ok()
                .filter(|limit| !limit.is_zero())
                .ok_or_else(|| {
                    value_error(format!(
                        "time_limit must be a finite number of seconds > 0, got {seconds}"
                    ))
                })
        })
        .transpose()?;
    Ok(match (iterations, time_limit) {
        (None, None) => None,
        (Some(n), None) => Some(Budget::iterations(n)),
        (n, Some(limit)) => Some(Budget::iterations_and_time(n.unwrap_or(u64::MAX), limit)),
    })
}

/// A `(rows, cols)` map as a 2-D NumPy array (row 0 south).
fn map_array(
    py: Python<'_>,
    values: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'_, PyArray2<f64>>> {
    PyArray1::from_vec(py, values).reshape([rows, cols])
}

/// Poses as an `(n, 3)` array of `x, y, theta`.
fn pose_array<'py>(py: Python<'py>, poses: &[Pose2]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let values: Vec<f64> = poses.iter().flat_map(|p| [p.x, p.y, p.theta]).collect();
    PyArray1::from_vec(py, values).reshape([poses.len(), 3])
}

/// The online planner of one robot (``pmcts_sim::online::OnlinePlanner``): samples in, "where
/// next?" out.
///
/// ``Planner`` is the robot's whole loop (observe, refit, plan), not one decision: each
/// :meth:`plan` runs one decision of the planner kind given as ``planner``.
///
/// The planner owns a Gaussian-process model of the field over ``area`` and a Monte Carlo tree
/// search over the robot's Dubins motion primitives. A robot's control loop calls
///
/// 1. :meth:`plan` with the robot's pose: the primitive to drive, its waypoints (where to
///    sample, every ``robot.sampling_interval`` metres of path), the root's Pareto set and the
///    time the search took;
/// 2. :meth:`observe` with the samples taken along it;
/// 3. :meth:`estimate` whenever it wants the current map.
///
/// The model's hyperparameters are refitted between decisions on the mission's schedule
/// (``gp.refit_every`` decisions). Every random choice flows from ``seed``: with an iteration
/// budget, the same seed and samples give the same plans, bit for bit, as the Rust
/// ``OnlinePlanner`` (and as ``cargo xtask experiment`` missions) on the same machine.
///
/// Grids are row-major with **row 0 in the south** (``y = y_min``) and column 0 in the west
/// (``x = x_min``): cell ``(row, col)`` of a ``rows x cols`` grid over ``area`` has its centre
/// at ``x = x_min + (col + 0.5) (x_max - x_min) / cols``,
/// ``y = y_min + (row + 0.5) (y_max - y_min) / rows``. With matplotlib, draw such an array with
/// ``imshow(a, origin="lower", extent=area)``.
///
/// Methods may be called from several threads; they run one at a time, and the GIL is released
/// while a call waits and while it plans, observes or estimates.
///
/// Parameters
/// ----------
/// mission : dict, optional
///     The ``[mission]`` keys of an experiment file (``experiments/*.toml``; every key is
///     documented in ``pmcts_sim::config``), as nested dicts, e.g.
///     ``{"search": {"iterations": 300}, "robot": {"turning_radius": 100.0}}``. Keys left out
///     take their defaults (``None``: every default). The dict is written with ``json.dumps``,
///     so it holds plain JSON values. ``sample_budget`` (default 600) is the robot's total
///     number of samples: near its end the search plans only for the samples left, and once
///     it is spent there is nothing left to score (a plan's ``root`` is then empty and the
///     primitive a fallback), so set it to at least what the robot will take. ``start`` is
///     not used (:meth:`plan` takes the pose).
/// planner : str or dict, default "pareto_mcts"
///     The planner: ``"pareto_mcts"``, ``"information_mcts"``, ``"ucb_mcts"``,
///     ``"weighted_sum_mcts"`` or ``"lawnmower"``, or a dict like a ``[[planners]]`` table,
///     e.g. ``{"kind": "pareto_mcts", "chooser": {"most_informative_first": 400}}``.
/// area : tuple of 4 floats, default (0.0, 10000.0, 0.0, 10000.0)
///     The workspace ``(x_min, x_max, y_min, y_max)`` in metres; primitives that leave it are
///     not admissible.
/// planning_shape : tuple of 2 ints, default (30, 30)
///     ``(rows, cols)`` of the planning grid over ``area``, where variance reduction is scored
///     and the model keeps its full covariance (``8 (rows cols)^2`` bytes; at most 11,585
///     cells); at least 2 x 2.
/// mask : numpy.ndarray of bool, shape planning_shape, optional
///     ``True`` where the robot may go, ``False`` where it must not (land, a no-go zone), per
///     planning cell, row 0 in the south; a primitive that crosses a forbidden cell is not
///     admissible. At least one cell must be allowed.
/// seed : int, default 0
///     Seed of every random choice (search, refits), in ``[0, 2**64)``.
///
/// Raises
/// ------
/// ValueError
///     For an unknown planner kind, an unknown mission or planner key, a value out of range
///     (the message names the dotted key, e.g. ``mission.sample_budget``), a bad area or
///     shape, or a mask of the wrong shape or with no allowed cell.
/// TypeError
///     If ``mission`` or ``planner`` has the wrong type or holds values that are not JSON,
///     or ``mask`` is not a bool array.
///
/// Examples
/// --------
/// >>> import math
/// >>> from pmcts import Planner
/// >>> planner = Planner(mission={"search": {"iterations": 50}}, seed=3)
/// >>> pose = (1000.0, 1000.0, 0.8)
/// >>> for _ in range(3):
/// ...     plan = planner.plan(pose)
/// ...     points = plan.waypoints[:, :2]
/// ...     planner.observe(points, [math.sin(x / 2000.0) for x, _ in points])
/// ...     pose = plan.path_end
/// >>> planner.n_decisions, planner.n_samples == len(planner.samples)
/// (3, True)
/// >>> planner.estimate(shape=(60, 60)).shape
/// (60, 60)
#[pyclass(frozen, module = "pmcts.planner", name = "Planner")]
#[derive(Debug)]
pub(crate) struct Planner {
    /// The Rust planner; locked only with the GIL released.
    online: Mutex<OnlinePlanner>,
    mission: ValidMission,
    planner: ValidPlanner,
    /// The planning grid (its extent is the area).
    planning: GridSpec,
    /// The mission's budget, restored after a `plan` call with its own.
    mission_budget: Budget,
}

impl Planner {
    /// Runs `work` on the Rust planner with the GIL released (waiting for the lock included).
    fn locked<T: Send>(
        &self,
        py: Python<'_>,
        work: impl FnOnce(&mut OnlinePlanner) -> T + Send,
    ) -> PyResult<T> {
        py.detach(|| match self.online.lock() {
            Ok(mut online) => Ok(work(&mut online)),
            Err(_) => Err(pmcts_error(
                "this Planner is unusable: an earlier call panicked while it held the planner; \
                 create a new Planner",
            )),
        })
    }

    fn area(&self) -> [f64; 4] {
        let g = self.planning;
        [g.x_min, g.x_max, g.y_min, g.y_max]
    }
}

#[pymethods]
impl Planner {
    #[new]
    #[pyo3(
        signature = (mission = None, planner = None, area = vec![0.0, 10_000.0, 0.0, 10_000.0], planning_shape = vec![30, 30], mask = None, seed = 0),
        text_signature = "(mission=None, planner='pareto_mcts', area=(0.0, 10000.0, 0.0, 10000.0), planning_shape=(30, 30), mask=None, seed=0)"
    )]
    fn new(
        py: Python<'_>,
        mission: Option<&Bound<'_, PyAny>>,
        planner: Option<&Bound<'_, PyAny>>,
        area: Vec<f64>,
        planning_shape: Vec<i64>,
        mask: Option<&Bound<'_, PyAny>>,
        seed: i128,
    ) -> PyResult<Self> {
        let mission = mission_config(mission)?;
        let planner = planner_config(planner)?;
        let area = area_bounds(&area)?;
        let (rows, cols) = grid_shape(&planning_shape, "planning_shape", 2)?;
        if rows.saturating_mul(cols) > MAX_PLANNING_CELLS {
            return Err(value_error(format!(
                "planning_shape ({rows}, {cols}) has {} cells; the model keeps their full \
                 covariance (8 bytes per pair of cells), so at most {MAX_PLANNING_CELLS} cells \
                 (1 GiB) are allowed",
                rows.saturating_mul(cols)
            )));
        }
        let seed = u64::try_from(seed)
            .map_err(|_| value_error(format!("seed must be in [0, 2**64), got {seed}")))?;
        let planning = grid_over(area, rows, cols);
        let mask = match mask.filter(|m| !m.is_none()) {
            Some(mask) => {
                let flags = mask_flags(mask, rows, cols)?;
                Some(CellMask::new(planning, flags).into_py_result()?)
            }
            None => None,
        };
        let online = py
            .detach(|| {
                OnlinePlanner::new(
                    &mission,
                    &planner,
                    planning,
                    mask.as_ref().map(|mask| mask as &dyn Mask),
                    seed,
                )
            })
            .into_py_result()?;
        Ok(Planner {
            online: Mutex::new(online),
            mission_budget: Budget::iterations(mission.search.iterations as u64),
            mission,
            planner,
            planning,
        })
    }

    /// Add samples the robot took: ``values[i]`` measured at ``points[i]``.
    ///
    /// Each sample updates the model at once (a rank-one update of the posterior over the
    /// planning grid, no refit). All or nothing: when any sample is refused, or the model
    /// cannot take the batch, no sample is added and the model stays as it was.
    ///
    /// Parameters
    /// ----------
    /// points : array_like of shape (n, 2)
    ///     Sample positions ``(x, y)`` in metres; ``n`` may be 0.
    /// values : array_like of shape (n,)
    ///     The measured values.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape, a NaN or infinite point or value, or a point outside the area
    ///     (naming the sample), or values so large that the model's mean would overflow.
    /// TypeError
    ///     If ``points`` or ``values`` does not hold real numbers.
    /// PmctsError
    ///     If the model update fails (the model stays as it was).
    #[pyo3(signature = (points, values))]
    fn observe(
        &self,
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let points = matrix(points, "points", "(n, 2)", Some(2))?;
        let expected = format!("(n,) with n = points.shape[0] = {}", points.n_rows);
        let values = vector(values, "values", &expected, Some(points.n_rows))?;
        let points: Vec<[f64; 2]> = points
            .values
            .chunks_exact(2)
            .map(|p| [p[0], p[1]])
            .collect();
        self.locked(py, move |online| online.observe(&points, &values))?
            .into_py_result()
    }

    /// Choose the primitive to drive from ``pose``.
    ///
    /// Refits the model first if a refit is due (unless the call has a ``time_limit``), then
    /// runs the search (the GIL is released meanwhile). The search budget is the mission's
    /// ``search.iterations`` unless this call gives its own; a budget given here applies to
    /// this call only. A failed refit is not an error of the plan: the previous model stays in
    /// use and :attr:`Plan.model_update` says so.
    ///
    /// Parameters
    /// ----------
    /// pose : tuple of 3 floats
    ///     The robot's pose ``(x, y, theta)``: metres, and the heading in radians
    ///     counter-clockwise from the +x axis.
    /// iterations : int, optional
    ///     Search iterations for this call (at least 1). Default: the mission's
    ///     ``search.iterations``, or no limit when ``time_limit`` is given.
    /// time_limit : float, optional
    ///     Wall-time limit of this call, in seconds (> 0), counted from the call: it returns
    ///     within the limit plus about one search iteration. A due refit is not run inside it
    ///     but deferred (``Plan.model_update == "deferred"``): call :meth:`update_model`
    ///     between decisions. With a time limit the choice depends on the machine's speed and
    ///     load; without one it is reproducible.
    ///
    /// Returns
    /// -------
    /// Plan
    ///     The chosen primitive, its waypoints, the root's Pareto set and statistics.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a pose that is not 3 finite numbers, lies outside the area or on a masked cell,
    ///     or a budget out of range.
    /// StuckError
    ///     When no motion from ``pose`` stays on water (the planner changes nothing).
    #[pyo3(signature = (pose, iterations = None, time_limit = None))]
    fn plan(
        &self,
        py: Python<'_>,
        pose: Vec<f64>,
        iterations: Option<i128>,
        time_limit: Option<f64>,
    ) -> PyResult<Plan> {
        let pose = match pose[..] {
            [x, y, theta] if x.is_finite() && y.is_finite() && theta.is_finite() => {
                Pose2::new(x, y, theta)
            }
            _ => {
                return Err(value_error(format!(
                    "pose must be (x, y, theta), three finite numbers, got {pose:?}"
                )));
            }
        };
        let budget = call_budget(iterations, time_limit)?;
        let mission_budget = self.mission_budget;
        self.locked(py, move |online| {
            if let Some(budget) = budget {
                online.set_budget(budget)?;
            }
            let plan = online.plan(pose);
            if budget.is_some() {
                online.set_budget(mission_budget)?;
            }
            plan.map(Plan::from)
        })?
        .into_py_result()
    }

    /// The current map: the model's mean (and standard deviation) on a grid over the area.
    ///
    /// On the planning grid (the default) these are the numbers the planner sees; on another
    /// grid they are computed at its cell centres (``O(n)`` per cell for the mean and
    /// ``O(n^2)`` for the standard deviation, with ``n`` samples, or ``O(M)`` and ``O(M^2)``
    /// with the sparse model's ``M`` inducing points).
    ///
    /// Parameters
    /// ----------
    /// shape : tuple of 2 ints, optional
    ///     ``(rows, cols)`` of the grid over the area, at most 2**24 cells. Default: the
    ///     planning grid.
    /// return_std : bool, default False
    ///     Also return the posterior (latent) standard deviation.
    ///
    /// Returns
    /// -------
    /// mean : numpy.ndarray of shape (rows, cols)
    ///     The posterior mean at each cell centre; row 0 is the south edge.
    /// std : numpy.ndarray of shape (rows, cols)
    ///     The posterior standard deviation; returned only when ``return_std`` is true.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a shape that is not two ints >= 1, or too many cells.
    /// PmctsError
    ///     If a prediction fails.
    #[pyo3(signature = (shape = None, return_std = false))]
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        shape: Option<Vec<i64>>,
        return_std: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let grid = match shape {
            None => self.planning,
            Some(shape) => {
                let (rows, cols) = grid_shape(&shape, "shape", 1)?;
                if rows.saturating_mul(cols) > MAX_ESTIMATION_CELLS {
                    return Err(value_error(format!(
                        "shape ({rows}, {cols}) has more than {MAX_ESTIMATION_CELLS} cells"
                    )));
                }
                grid_over(self.area(), rows, cols)
            }
        };
        let Estimate { mean, std_dev, .. } = self
            .locked(py, move |online| online.estimate(grid, return_std))?
            .into_py_result()?;
        let mean = map_array(py, mean, grid.rows, grid.cols)?;
        match std_dev {
            Some(std_dev) if return_std => {
                let std_dev = map_array(py, std_dev, grid.rows, grid.cols)?;
                (mean, std_dev).into_bound_py_any(py)
            }
            _ => Ok(mean.into_any()),
        }
    }

    /// The model's prediction at arbitrary points: the posterior mean, and on request its
    /// standard deviation (latent, or of a noisy reading with ``include_noise``, as predictive
    /// scores such as NLPD use it).
    ///
    /// Parameters
    /// ----------
    /// points : array_like of shape (n, 2)
    ///     Positions ``(x, y)`` in metres (outside the area too).
    /// return_std : bool, default False
    ///     Also return the standard deviation.
    /// include_noise : bool, default False
    ///     With ``return_std``, the standard deviation of a noisy reading (the model's noise
    ///     variance added).
    ///
    /// Returns
    /// -------
    /// mean : numpy.ndarray of shape (n,)
    /// std : numpy.ndarray of shape (n,)
    ///     Returned only when ``return_std`` is true.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     For a wrong shape or a point that is not finite.
    /// PmctsError
    ///     If a prediction fails.
    #[pyo3(signature = (points, return_std = false, include_noise = false))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'_, PyAny>,
        return_std: bool,
        include_noise: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let points = pairs(points)?;
        let (mean, std_dev) = self
            .locked(py, move |online| {
                online.predict(&points, return_std, include_noise && return_std)
            })?
            .into_py_result()?;
        let mean = PyArray1::from_vec(py, mean);
        match std_dev {
            Some(std_dev) if return_std => {
                (mean, PyArray1::from_vec(py, std_dev)).into_bound_py_any(py)
            }
            _ => Ok(mean.into_any()),
        }
    }

    /// Refit the model now if a refit is due after the last decision.
    ///
    /// :meth:`plan` does it first unless it has a ``time_limit``; call this between decisions
    /// (while the robot drives) to keep refits out of deadline-bound plans, or to see the
    /// refitted model in :meth:`estimate` before the next plan (as the experiments do before
    /// scoring a map).
    ///
    /// Returns
    /// -------
    /// str
    ///     ``"not_due"``, ``"applied"``, or ``"refit_failed"`` when the hyperparameter search
    ///     failed from every start (the model was rebuilt with the previous hyperparameters).
    ///
    /// Raises
    /// ------
    /// PmctsError
    ///     If the rebuilt model cannot be factorised; the previous model stays in use and the
    ///     next :meth:`plan` works.
    fn update_model(&self, py: Python<'_>) -> PyResult<&'static str> {
        let update = self
            .locked(py, OnlinePlanner::update_model)?
            .into_py_result()?;
        Ok(update_label(&update).0)
    }

    /// Save the whole planner (samples, model, hyperparameters, random streams, decision
    /// count, settings, area and mask) to ``path``, checksummed and written atomically, to
    /// restore it with :meth:`Planner.load` after a restart.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The file to write (its directory is created if missing).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If the mission keeps the search tree between decisions
    ///     (``search.reuse_tree``), which is not saved.
    /// PmctsError
    ///     If the file cannot be written.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        self.locked(py, move |online| online.save(&path))?
            .into_py_result()
    }

    /// The planner saved at ``path`` by :meth:`save`: it plans exactly as the saved one would
    /// have, bit for bit.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     A file written by :meth:`save`.
    ///
    /// Returns
    /// -------
    /// Planner
    ///     The restored planner, with the settings, area and mask it was saved with.
    ///
    /// Raises
    /// ------
    /// PmctsError
    ///     If the file cannot be read, or is truncated, damaged, altered, of another format
    ///     version or not a saved planner (the message names the file).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Planner> {
        let online = py.detach(|| OnlinePlanner::load(&path)).into_py_result()?;
        Ok(Planner {
            mission_budget: Budget::iterations(online.mission().search.iterations as u64),
            mission: online.mission().clone(),
            planner: online.planner_config().clone(),
            planning: online.planning_grid(),
            online: Mutex::new(online),
        })
    }

    /// Make this planner robot ``robot`` of a team: its plans then score their information
    /// given its teammates' announced plans too (:meth:`teammate_plan`), and
    /// :meth:`observe_teammate` adds their samples. Samples observed before count as its own.
    ///
    /// Parameters
    /// ----------
    /// robot : int
    ///     Its identity in the team, in ``[0, 2**32)``.
    /// plan_lifetime : int, default 4
    ///     A teammate's plan is used for at most this many of this robot's decisions (>= 1),
    ///     fewer if the teammate's samples of that decision arrive sooner; so a teammate whose
    ///     messages stop no longer shapes this robot's plans.
    /// teammate_hotspots : {"kept", "discounted"}, default "kept"
    ///     Whether a teammate's plan also lowers the hotspot value of the cells it will sample.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If it already is a robot of a team, or for a setting out of range.
    #[pyo3(signature = (robot, plan_lifetime = 4, teammate_hotspots = "kept"))]
    fn join_team(
        &self,
        py: Python<'_>,
        robot: i64,
        plan_lifetime: i64,
        teammate_hotspots: &str,
    ) -> PyResult<()> {
        let robot = robot_id(robot)?;
        let plan_lifetime = usize::try_from(plan_lifetime)
            .map_err(|_| value_error(format!("plan_lifetime must be >= 1, got {plan_lifetime}")))?;
        let teammate_hotspots = match teammate_hotspots {
            "kept" => TeammateHotspots::Kept,
            "discounted" => TeammateHotspots::Discounted,
            other => {
                return Err(value_error(format!(
                    "teammate_hotspots must be \"kept\" or \"discounted\", got {other:?}"
                )));
            }
        };
        let settings = TeamSettings {
            plan_lifetime,
            teammate_hotspots,
        };
        self.locked(py, move |online| online.join_team(robot, settings))?
            .into_py_result()
    }

    /// The message announcing ``plan``, the plan of this robot's latest decision, to its
    /// teammates. Send it however the robots talk; the receiver passes it to
    /// :meth:`teammate_plan`.
    ///
    /// Parameters
    /// ----------
    /// plan : Plan
    ///     What the latest :meth:`plan` returned.
    ///
    /// Returns
    /// -------
    /// dict
    ///     ``robot`` (int), ``decision`` (int) and ``points`` (float64 array of shape (k, 2),
    ///     where it will sample).
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If this planner is not a robot of a team, or has not planned yet.
    fn announce<'py>(&self, py: Python<'py>, plan: &Plan) -> PyResult<Bound<'py, PyDict>> {
        let (robot, decisions) =
            self.locked(py, |online| (online.robot(), online.state().decisions()))?;
        let robot = robot.ok_or_else(|| {
            value_error("only a robot of a team announces plans (join_team first)")
        })?;
        let decision = decisions
            .checked_sub(1)
            .ok_or_else(|| value_error("nothing to announce before a plan"))?;
        let points: Vec<f64> = plan.waypoints.iter().flat_map(|p| [p.x, p.y]).collect();
        let k = points.len() / 2;
        let message = PyDict::new(py);
        message.set_item("robot", robot)?;
        message.set_item("decision", decision)?;
        message.set_item("points", PyArray1::from_vec(py, points).reshape([k, 2])?)?;
        Ok(message)
    }

    /// Hold a teammate's announced plan: the next plans score their information given its
    /// points too (as observations whose values are not known: exact for the variance, the
    /// mean untouched).
    ///
    /// Parameters
    /// ----------
    /// robot : int
    ///     The teammate.
    /// decision : int
    ///     Its decision that chose the plan.
    /// points : array_like of shape (k, 2)
    ///     Where it will sample.
    ///
    /// Returns
    /// -------
    /// bool
    ///     True if held; False for a stale plan, of a decision whose samples already arrived.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Nothing changed: this planner is not in a team, the plan is this robot's own, or a
    ///     point is not finite or lies outside the area.
    #[pyo3(signature = (robot, decision, points))]
    fn teammate_plan(
        &self,
        py: Python<'_>,
        robot: i64,
        decision: i64,
        points: &Bound<'_, PyAny>,
    ) -> PyResult<bool> {
        let plan = Announcement {
            robot: robot_id(robot)?,
            decision: decision_index(decision)?,
            points: pairs(points)?,
        };
        self.locked(py, move |online| online.teammate_plan(&plan))?
            .into_py_result()
    }

    /// Add a teammate's samples of its decision ``decision`` (all or nothing, as
    /// :meth:`observe`), and let go of its plans up to that decision. They do not count as
    /// this robot's own samples.
    ///
    /// Parameters
    /// ----------
    /// robot : int
    ///     The teammate.
    /// decision : int
    ///     Its decision whose samples these are.
    /// points : array_like of shape (n, 2)
    ///     Sample positions ``(x, y)`` in metres.
    /// values : array_like of shape (n,)
    ///     The measured values.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     Nothing changed: as :meth:`observe`, or this planner is not in a team, or the
    ///     samples are this robot's own.
    #[pyo3(signature = (robot, decision, points, values))]
    fn observe_teammate(
        &self,
        py: Python<'_>,
        robot: i64,
        decision: i64,
        points: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let robot = robot_id(robot)?;
        let decision = decision_index(decision)?;
        let points = pairs(points)?;
        let expected = format!("(n,) with n = points.shape[0] = {}", points.len());
        let values = vector(values, "values", &expected, Some(points.len()))?;
        self.locked(py, move |online| {
            online.observe_teammate(robot, decision, &points, &values)
        })?
        .into_py_result()
    }

    /// Keep every motion at least ``separation`` metres from the teammates' held plans and
    /// from where each teammate's latest sample that arrived was taken (None: no such check,
    /// the default). An optional admissibility check: where it leaves no motion, :meth:`plan`
    /// loiters, escapes or raises :class:`StuckError`, as near a coast.
    ///
    /// Parameters
    /// ----------
    /// separation : float or None
    ///     Metres (> 0), or None to drop the check.
    ///
    /// Raises
    /// ------
    /// ValueError
    ///     If this planner is not a robot of a team, or for a separation that is not positive
    ///     and finite.
    #[pyo3(signature = (separation))]
    fn set_min_separation(&self, py: Python<'_>, separation: Option<f64>) -> PyResult<()> {
        self.locked(py, move |online| online.set_min_separation(separation))?
            .into_py_result()
    }

    /// This robot's identity in its team, or None for a lone planner.
    #[getter]
    fn robot(&self, py: Python<'_>) -> PyResult<Option<u32>> {
        self.locked(py, |online| online.robot())
    }

    /// Samples this robot took itself (all of them for a lone planner).
    #[getter]
    fn n_own_samples(&self, py: Python<'_>) -> PyResult<usize> {
        self.locked(py, |online| online.own_samples())
    }

    /// The teammates' plans the next plan uses: a list of ``(robot, decision, points)``.
    #[getter]
    fn teammate_plans<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let plans: Vec<Announcement> =
            self.locked(py, |online| online.teammate_plans().cloned().collect())?;
        plans
            .into_iter()
            .map(|plan| {
                let k = plan.points.len();
                let points: Vec<f64> = plan.points.into_iter().flatten().collect();
                let points = PyArray1::from_vec(py, points).reshape([k, 2])?;
                (plan.robot, plan.decision, points).into_bound_py_any(py)
            })
            .collect()
    }

    /// Every sample observed so far, in order: a float64 array of shape (n, 3) with columns
    /// ``x, y, value``.
    #[getter]
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let values: Vec<f64> = self.locked(py, |online| {
            online
                .samples()
                .iter()
                .flat_map(|s| [s.x, s.y, s.value])
                .collect()
        })?;
        let n = values.len() / 3;
        PyArray1::from_vec(py, values).reshape([n, 3])
    }

    /// Number of samples observed so far.
    #[getter]
    fn n_samples(&self, py: Python<'_>) -> PyResult<usize> {
        self.locked(py, |online| online.samples().len())
    }

    /// Number of decisions (:meth:`plan` calls that succeeded) so far.
    #[getter]
    fn n_decisions(&self, py: Python<'_>) -> PyResult<usize> {
        self.locked(py, |online| online.state().decisions())
    }

    /// Number of motion primitives of the robot: a plan's ``primitive`` is in
    /// ``range(n_primitives)``.
    #[getter]
    fn n_primitives(&self, py: Python<'_>) -> PyResult<usize> {
        self.locked(py, |online| online.primitives().len())
    }

    /// The workspace ``(x_min, x_max, y_min, y_max)``.
    #[getter(area)]
    fn area_tuple(&self) -> (f64, f64, f64, f64) {
        let [x_min, x_max, y_min, y_max] = self.area();
        (x_min, x_max, y_min, y_max)
    }

    /// ``(rows, cols)`` of the planning grid.
    #[getter]
    fn planning_shape(&self) -> (usize, usize) {
        (self.planning.rows, self.planning.cols)
    }

    /// The mission settings in use, every default filled in (a new dict on each access).
    #[getter]
    fn mission<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.mission)
    }

    /// The planner settings in use, every default filled in (a new dict on each access).
    #[getter]
    fn planner<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.planner)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let (n_samples, n_decisions) = self.locked(py, |online| {
            (online.samples().len(), online.state().decisions())
        })?;
        let [x_min, x_max, y_min, y_max] = self.area();
        Ok(format!(
            "Planner(planner='{}', area=({x_min:?}, {x_max:?}, {y_min:?}, {y_max:?}), \
             planning_shape=({}, {}), n_samples={n_samples}, n_decisions={n_decisions})",
            self.planner.label(),
            self.planning.rows,
            self.planning.cols,
        ))
    }
}

/// A robot's identity from Python.
fn robot_id(robot: i64) -> PyResult<u32> {
    u32::try_from(robot)
        .map_err(|_| value_error(format!("robot must be in [0, 2**32), got {robot}")))
}

/// A decision index from Python.
fn decision_index(decision: i64) -> PyResult<usize> {
    usize::try_from(decision)
        .map_err(|_| value_error(format!("decision must be >= 0, got {decision}")))
}

/// An (n, 2) array of points.
fn pairs(points: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let points = matrix(points, "points", "(n, 2)", Some(2))?;
    Ok(points
        .values
        .chunks_exact(2)
        .map(|p| [p[0], p[1]])
        .collect())
}

/// What :meth:`Planner.plan` chose (read-only).
///
/// Array attributes are new arrays on each access.
#[pyclass(frozen, module = "pmcts.planner", name = "Plan")]
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Plan {
    primitive: Option<usize>,
    motion: &'static str,
    waypoints: Vec<Pose2>,
    path_end: Pose2,
    path_length: f64,
    root: Vec<RootChild>,
    pareto_front: Vec<usize>,
    iterations: u64,
    non_finite_returns: u64,
    model_update: &'static str,
    model_update_error: Option<String>,
    elapsed: Duration,
}

/// The Python name of a model update, and its message if it failed.
fn update_label(update: &ModelUpdate) -> (&'static str, Option<String>) {
    match update {
        ModelUpdate::NotDue => ("not_due", None),
        ModelUpdate::Applied => ("applied", None),
        ModelUpdate::Deferred => ("deferred", None),
        ModelUpdate::RefitFailed(reason) => ("refit_failed", Some(reason.clone())),
        ModelUpdate::Failed(reason) => ("failed", Some(reason.clone())),
        // A kind added later in Rust: named generically until it has a name here.
        _ => ("other", None),
    }
}

impl From<OnlinePlan> for Plan {
    fn from(plan: OnlinePlan) -> Plan {
        Plan {
            primitive: plan.primitive,
            motion: plan.motion.label(),
            path_end: plan.path.end(),
            path_length: plan.path.length(),
            waypoints: plan.waypoints,
            root: plan.root.into_iter().map(RootChild::from).collect(),
            pareto_front: plan.pareto_front,
            iterations: plan.iterations,
            non_finite_returns: plan.non_finite_returns,
            model_update: update_label(&plan.model_update).0,
            model_update_error: update_label(&plan.model_update).1,
            elapsed: plan.elapsed,
        }
    }
}

#[pymethods]
impl Plan {
    /// The chosen primitive's index in the robot's library, or None for a lawnmower's sweep
    /// path, a loiter and an escape.
    #[getter]
    fn primitive(&self) -> Option<usize> {
        self.primitive
    }

    /// What kind of motion the path is: ``"primitive"``, a lawnmower's ``"sweep"`` or
    /// ``"detour"``, or, when no primitive was admissible from the pose, ``"loiter"`` (an arc of
    /// a safe circle at the turning radius) or ``"escape"`` (the shortest admissible Dubins path
    /// out of a dead end).
    #[getter]
    fn motion(&self) -> &'static str {
        self.motion
    }

    /// Where to sample along the path: a float64 array of shape (k, 3), rows ``x, y, theta``,
    /// one every ``robot.sampling_interval`` metres of arc length (the start excluded).
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pose_array(py, &self.waypoints)
    }

    /// The pose ``(x, y, theta)`` at the end of the path: the next decision's pose once the
    /// robot has driven it.
    #[getter]
    fn path_end(&self) -> (f64, f64, f64) {
        (self.path_end.x, self.path_end.y, self.path_end.theta)
    }

    /// Length of the path in metres.
    #[getter]
    fn path_length(&self) -> f64 {
        self.path_length
    }

    /// The root's Pareto set: the tried primitives whose mean return vectors no other tried
    /// primitive dominates (every objective maximised), as a list of :class:`RootChild`.
    #[getter]
    fn pareto_set(&self) -> Vec<RootChild> {
        self.pareto_front
            .iter()
            .map(|&index| self.root[index].clone())
            .collect()
    }

    /// Every primitive the search tried from the root, as a list of :class:`RootChild`.
    #[getter]
    fn root(&self) -> Vec<RootChild> {
        self.root.clone()
    }

    /// Search iterations run (0 for the lawnmower).
    #[getter]
    fn iterations(&self) -> u64 {
        self.iterations
    }

    /// Simulated trajectories whose return was not finite (replaced by the worst return seen).
    #[getter]
    fn non_finite_returns(&self) -> u64 {
        self.non_finite_returns
    }

    /// What became of a model update due before this decision: ``"not_due"``, ``"applied"``,
    /// ``"deferred"`` (the call had a ``time_limit``: :meth:`Planner.update_model` applies
    /// it), ``"refit_failed"`` (the hyperparameter search failed; the model was rebuilt with
    /// the previous hyperparameters) or ``"failed"`` (the previous model stays in use).
    #[getter]
    fn model_update(&self) -> &'static str {
        self.model_update
    }

    /// Why the model update failed (``"refit_failed"`` or ``"failed"``), else None.
    #[getter]
    fn model_update_error(&self) -> Option<String> {
        self.model_update_error.clone()
    }

    /// Wall time of the decision in seconds, measured by the Rust planner (a due model refit
    /// included).
    #[getter]
    fn elapsed(&self) -> f64 {
        self.elapsed.as_secs_f64()
    }

    fn __repr__(&self) -> String {
        let primitive = self
            .primitive
            .map_or_else(|| "None".to_owned(), |p| p.to_string());
        let front: Vec<usize> = self
            .pareto_front
            .iter()
            .map(|&index| self.root[index].primitive)
            .collect();
        format!(
            "Plan(primitive={primitive}, path_length={:.1}, waypoints={}, pareto_set={front:?}, \
             iterations={}, elapsed={:.6})",
            self.path_length,
            self.waypoints.len(),
            self.iterations,
            self.elapsed.as_secs_f64(),
        )
    }
}

/// One primitive the search tried from the root (read-only): its index, visits and mean return.
#[pyclass(frozen, eq, module = "pmcts.planner", name = "RootChild")]
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RootChild {
    primitive: usize,
    visits: u64,
    mean_return: Vec<f64>,
}

impl From<ChildStats<usize>> for RootChild {
    fn from(child: ChildStats<usize>) -> RootChild {
        RootChild {
            primitive: child.action,
            visits: child.n_visits,
            mean_return: child.mean_return,
        }
    }
}

#[pymethods]
impl RootChild {
    /// The primitive's index in the robot's library.
    #[getter]
    fn primitive(&self) -> usize {
        self.primitive
    }

    /// Search iterations through this child.
    #[getter]
    fn visits(&self) -> u64 {
        self.visits
    }

    /// Mean return vector of the trajectories through it (raw, not normalised): a float64
    /// array, ``[variance reduction, hotspot value]`` for Pareto MCTS, one value for the
    /// single-objective planners.
    #[getter]
    fn mean_return<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.mean_return)
    }

    fn __repr__(&self) -> String {
        format!(
            "RootChild(primitive={}, visits={}, mean_return={:?})",
            self.primitive, self.visits, self.mean_return
        )
    }
}
