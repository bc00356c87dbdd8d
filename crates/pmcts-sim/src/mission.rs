//! The closed loop: plan, drive, sample, update the GP, refit, record, checkpoint, repeat.
//!
//! One mission is one planner on one world and seed. Each decision:
//!
//! 1. the planner chooses a path from the robot's pose on the GP frozen at that moment
//!    ([`crate::planner::Planner::decide`]);
//! 2. the robot drives it and measures the field (with the sensor's noise) every sampling
//!    interval of arc length along it, stopping at the sample budget; readings at masked points
//!    are dropped;
//! 3. each reading updates the GP's posterior over the planning grid incrementally (a rank-one
//!    update, [`GridPosterior::observe_point`]: `O(n^2 + n m + m^2)` for the exact GP,
//!    `O(M^2 + M m + m^2)` for the sparse one); every `gp.refit_every` decisions the
//!    hyperparameters are refitted by marginal likelihood (bounded L-BFGS with seeded restarts,
//!    on at most `gp.refit_max_samples` samples) and the posterior is rebuilt from all samples,
//!    exact or sparse as `gp.model` says (with inducing points chosen afresh); past
//!    `gp.refit_max_samples` samples, refits wait for the samples to grow by `gp.refit_growth`,
//!    which bounds the rebuilding cost per sample;
//! 4. at the metric points (`metrics_every`), the map (the GP mean on the estimation grid,
//!    [`crate::map`]) is scored against the ground truth: RMSE, MAE, hotspot RMSE, hotspot MAE
//!    and the hotspot-sample fraction ([`DecisionRecord`]; NaN between metric points);
//! 5. every `checkpoint_every` decisions the state is checkpointed (when a path is given).
//!
//! **Determinism.** Every random choice flows from the trial seed: ChaCha8 streams of
//! `ChaCha8Rng::seed_from_u64(seed)` for the world (stream 0, [`World::build`]), the search
//! (stream 1), the sensor noise (stream 2), the hyperparameter restarts (stream 3) and the
//! inducing points (stream 4). The
//! search has an iteration budget only (no wall clock), so the same seed gives the same
//! outcome, bit for bit, and a resumed mission equals an uninterrupted one.

use std::path::Path;

use pmcts_env::Sensor;
use pmcts_gp::{
    ExactGp, FitOptions, GridPosterior, HyperparameterSearch, InducingSelection, Kernel,
    KernelKind as GpKernelKind, SparseGp, select_inducing_points,
};
use pmcts_motion::{DubinsPath, Pose2, Workspace};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::checkpoint::{self, Checkpoint, FORMAT_VERSION, Fnv1a};
use crate::config::{GpConfig, KernelKind, MissionConfig, PlannerConfig};
use crate::planner::{DecisionInputs, LawnmowerState, Planner};
use crate::problem::PrimitiveTable;
use crate::record::{DecisionRecord, MissionOutcome, Sample};
use crate::world::World;

const PLANNING_STREAM: u64 = 1;
const SENSOR_STREAM: u64 = 2;
const REFIT_STREAM: u64 = 3;
const INDUCING_STREAM: u64 = 4;

/// Options of [`run_mission_with`].
#[derive(Clone, Copy, Default)]
pub struct MissionOptions<'a> {
    /// Checkpoint file: resumed from if it exists, written every `checkpoint_every` decisions,
    /// removed when the mission finishes.
    pub checkpoint: Option<&'a Path>,
    /// Stop (as if interrupted) after this many decisions of this call, before finishing.
    pub stop_after_decisions: Option<usize>,
    /// Called after every decision with its record (e.g. to drive a progress bar).
    pub on_decision: Option<&'a (dyn Fn(&DecisionRecord) + Sync)>,
}

impl std::fmt::Debug for MissionOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MissionOptions")
            .field("checkpoint", &self.checkpoint)
            .field("stop_after_decisions", &self.stop_after_decisions)
            .field("on_decision", &self.on_decision.map(|_| ".."))
            .finish()
    }
}

/// How [`run_mission_with`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionStatus {
    /// The sample budget was reached (or the decision cap, see [`run_mission`]).
    Finished(MissionOutcome),
    /// Stopped by [`MissionOptions::stop_after_decisions`]; `decisions` were done in total.
    Stopped {
        /// Decisions done so far (including those before a resume).
        decisions: usize,
    },
}

/// Runs one mission of `planner` in `world` with the trial `seed` until the sample budget.
///
/// With `checkpoint`, the mission resumes from that file if it exists (same result as an
/// uninterrupted run), writes it every `config.checkpoint_every` decisions, and deletes it at
/// the end. Checkpointing requires `config.search.reuse_tree = false`, since the search tree is
/// not part of the checkpoint. A mission also ends after `10 * sample_budget` decisions, a cap
/// reached only if most readings fall on masked points.
///
/// # Errors
/// [`SimError::InvalidConfig`] naming the bad key (including a start pose outside the world),
/// [`SimError::Checkpoint`] / [`SimError::Io`] for checkpoint files, [`SimError::Model`] when the
/// GP cannot be factorised even with the largest jitter.
///
/// ```no_run
/// use pmcts_sim::config::{MissionConfig, PlannerConfig, WorldConfig};
/// use pmcts_sim::{World, run_mission};
/// let world = World::build(&WorldConfig::default(), 7)?;
/// let planner = PlannerConfig::ParetoMcts { name: None, chooser: Default::default() };
/// let outcome = run_mission(&MissionConfig::default(), &planner, &world, 7, None)?;
/// println!("final RMSE {}", outcome.decisions.last().unwrap().rmse);
/// # Ok::<(), pmcts_sim::SimError>(())
/// ```
pub fn run_mission(
    config: &MissionConfig,
    planner: &PlannerConfig,
    world: &World,
    seed: u64,
    checkpoint: Option<&Path>,
) -> Result<MissionOutcome, SimError> {
    let options = MissionOptions {
        checkpoint,
        ..MissionOptions::default()
    };
    match run_mission_with(config, planner, world, seed, &options)? {
        MissionStatus::Finished(outcome) => Ok(outcome),
        MissionStatus::Stopped { decisions } => Err(SimError::config(
            "mission",
            format!("stopped after {decisions} decisions without a stop request"),
        )),
    }
}

/// [`run_mission`] with options: a progress callback, and a stop request (used to test resuming).
///
/// # Errors
/// As [`run_mission`].
pub fn run_mission_with(
    config: &MissionConfig,
    planner_config: &PlannerConfig,
    world: &World,
    seed: u64,
    options: &MissionOptions<'_>,
) -> Result<MissionStatus, SimError> {
    config.validate()?;
    planner_config.validate()?;
    if options.checkpoint.is_some() && config.search.reuse_tree {
        return Err(SimError::config(
            "mission.search.reuse_tree",
            "must be false when checkpointing (the search tree is not checkpointed), got true",
        ));
    }
    let grid = world.grid();
    let planning = world.planning_grid();
    let workspace = Workspace::new(grid.x_min, grid.x_max, grid.y_min, grid.y_max)
        .map_err(|error| SimError::config("world", error.to_string()))?;
    for (key, value, low, high) in [
        ("mission.start.x", config.start.x, grid.x_min, grid.x_max),
        ("mission.start.y", config.start.y, grid.y_min, grid.y_max),
    ] {
        if !(low..=high).contains(&value) {
            return Err(SimError::config(
                key,
                format!("must lie in the world [{low}, {high}], got {value}"),
            ));
        }
    }
    let sensor = Sensor::new(config.sensor.noise_std)
        .map_err(|error| SimError::config("mission.sensor.noise_std", error.to_string()))?;
    let table = PrimitiveTable::new(config)?;
    let mut planner = Planner::new(planner_config, config, world)?;
    let fingerprint = fingerprint(config, planner_config, world, seed);

    let resumed = match options.checkpoint {
        Some(path) => checkpoint::load::<MissionState>(path, fingerprint)?,
        None => None,
    };
    let mut state = match resumed {
        Some(checkpoint) => checkpoint.state,
        None => MissionState::start(config, seed),
    };
    if let Some(lawnmower) = state.lawnmower {
        planner.set_lawnmower_state(lawnmower);
    }

    let grid_points = planning.centres();
    let mut model = Model::rebuild(
        &config.gp,
        state.hyperparameters,
        &state.samples[..state.model_base],
        &state.inducing,
        &grid_points,
    )?;
    for sample in &state.samples[state.model_base..] {
        model.observe(sample)?;
    }

    let mut map = crate::map::EstimationMap::new(world);
    let n_cells = planning.len();
    let mut mean = vec![0.0; n_cells];
    let mut std_dev = vec![0.0; n_cells];
    let metrics_every = metrics_every(config, world);
    let mut sample_poses = Vec::new();
    let mut path_poses = Vec::new();
    let interval = config.robot.sampling_interval;
    let budget = config.sample_budget;
    let max_decisions = budget.saturating_mul(10);
    let mut decisions_this_call = 0;

    while state.samples.len() < budget && state.decision < max_decisions {
        if options.stop_after_decisions == Some(decisions_this_call) {
            return Ok(MissionStatus::Stopped {
                decisions: state.decision,
            });
        }
        model.posterior.means(&mut mean);
        model.posterior.std_devs(&mut std_dev);
        let pose = state.pose();
        let choice = {
            let inputs = DecisionInputs {
                table: &table,
                world,
                workspace,
                posterior: &model.posterior,
                mean: &mean,
                std_dev: &std_dev,
                samples_taken: state.samples.len(),
                sample_budget: budget,
                decision: state.decision,
            };
            planner.decide(&inputs, pose, &mut state.planning_rng)?
        };

        // Drive and sample.
        let samples_before = state.samples.len();
        sample_poses.clear();
        table
            .library()
            .robot()
            .sample_along(&choice.path, &mut sample_poses);
        let remaining = budget - state.samples.len();
        let driven = if sample_poses.len() > remaining {
            sample_poses.truncate(remaining);
            choice
                .path
                .truncate(remaining as f64 * interval)
                .unwrap_or(choice.path)
        } else {
            choice.path
        };
        for at in &sample_poses {
            let value = sensor.measure(world.field(), at.x, at.y, &mut state.sensor_rng);
            if value.is_finite() {
                let sample = Sample {
                    x: at.x,
                    y: at.y,
                    value,
                };
                model.observe(&sample)?;
                state.samples.push(sample);
            }
        }
        append_path(&driven, interval, &mut path_poses, &mut state.path);
        let end = driven.end();
        state.position = [end.x, end.y, wrap_angle(end.theta)];
        state.lawnmower = planner.lawnmower_state();
        state.decision += 1;
        state.non_finite_returns += choice.non_finite_returns;

        // Refit the hyperparameters, or switch to the sparse model.
        let gp = &config.gp;
        let n = state.samples.len();
        let refit_due = gp.refit_every > 0
            && state.decision % gp.refit_every == 0
            && n >= gp.refit_min_samples.max(2)
            && (n <= gp.refit_max_samples || n as f64 >= gp.refit_growth * state.model_base as f64);
        let switch_due = gp.is_sparse_at(n) && state.inducing.is_empty();
        if refit_due || switch_due {
            if refit_due {
                state.hyperparameters = refit(
                    gp,
                    state.hyperparameters,
                    &state.samples,
                    &mut state.refit_rng,
                )?;
            }
            state.model_base = n;
            state.inducing = if gp.is_sparse_at(n) {
                inducing_points(
                    gp,
                    state.hyperparameters,
                    &state.samples,
                    &mut state.inducing_rng,
                )?
            } else {
                Vec::new()
            };
            model = Model::rebuild(
                gp,
                state.hyperparameters,
                &state.samples,
                &state.inducing,
                &grid_points,
            )?;
        }

        // Record.
        let last = state.samples.len() >= budget || state.decision >= max_decisions;
        let scored = last
            || metrics_every == 0
            || state.samples.len() / metrics_every > samples_before / metrics_every;
        let record = if scored {
            map.update(&model.posterior)?;
            record(world, &state, Some(map.mean()))?
        } else {
            record(world, &state, None)?
        };
        if let Some(callback) = options.on_decision {
            callback(&record);
        }
        state.decisions.push(record);
        decisions_this_call += 1;

        if let Some(path) = options.checkpoint
            && state.decision % config.checkpoint_every == 0
            && state.samples.len() < budget
        {
            checkpoint::save(
                path,
                &Checkpoint {
                    format_version: FORMAT_VERSION,
                    fingerprint,
                    state: state.clone(),
                },
            )?;
        }
    }

    if let Some(path) = options.checkpoint {
        checkpoint::remove(path)?;
    }
    map.update(&model.posterior)?;
    Ok(MissionStatus::Finished(MissionOutcome {
        planner: planner_config.label().to_owned(),
        seed,
        decisions: state.decisions,
        samples: state.samples,
        path: state.path,
        grid,
        ground_truth: world.ground_truth().to_vec(),
        final_mean: map.into_mean(),
    }))
}

/// The sample interval between metric points (0: every decision); see
/// [`MissionConfig::metrics_every`].
fn metrics_every(config: &MissionConfig, world: &World) -> usize {
    if config.metrics_every > 0 {
        config.metrics_every
    } else if world.grid() == world.planning_grid() {
        0
    } else {
        (config.sample_budget / 50).max(1)
    }
}

/// GP hyperparameters in natural units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Hyperparameters {
    signal_variance: f64,
    length_scale: f64,
    noise_variance: f64,
}

/// Everything that changes during a mission (the body of a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct MissionState {
    /// Decisions done.
    decision: usize,
    /// Robot pose `[x, y, theta]`.
    position: [f64; 3],
    samples: Vec<Sample>,
    decisions: Vec<DecisionRecord>,
    path: Vec<[f64; 3]>,
    hyperparameters: Hyperparameters,
    /// The grid posterior was last rebuilt from `samples[..model_base]`.
    model_base: usize,
    /// The inducing points of the sparse model since that rebuild, `[x, y]`; empty for the
    /// exact model.
    inducing: Vec<[f64; 2]>,
    planning_rng: ChaCha8Rng,
    sensor_rng: ChaCha8Rng,
    refit_rng: ChaCha8Rng,
    inducing_rng: ChaCha8Rng,
    lawnmower: Option<LawnmowerState>,
    non_finite_returns: u64,
}

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

impl MissionState {
    fn start(config: &MissionConfig, seed: u64) -> MissionState {
        let start = config.start;
        MissionState {
            decision: 0,
            position: [start.x, start.y, wrap_angle(start.theta)],
            samples: Vec::with_capacity(config.sample_budget),
            decisions: Vec::new(),
            path: vec![[start.x, start.y, wrap_angle(start.theta)]],
            hyperparameters: Hyperparameters {
                signal_variance: config.gp.signal_variance,
                length_scale: config.gp.length_scale,
                noise_variance: config.gp.noise_variance,
            },
            model_base: 0,
            inducing: Vec::new(),
            planning_rng: stream(seed, PLANNING_STREAM),
            sensor_rng: stream(seed, SENSOR_STREAM),
            refit_rng: stream(seed, REFIT_STREAM),
            inducing_rng: stream(seed, INDUCING_STREAM),
            lawnmower: None,
            non_finite_returns: 0,
        }
    }

    fn pose(&self) -> Pose2 {
        Pose2::new(self.position[0], self.position[1], self.position[2])
    }
}

/// The GP posterior over the planning grid, kept current sample by sample.
struct Model {
    posterior: GridPosterior,
}

fn gp_kernel_kind(kind: KernelKind) -> GpKernelKind {
    match kind {
        KernelKind::Rbf => GpKernelKind::Rbf,
        KernelKind::Matern12 => GpKernelKind::Matern12,
        KernelKind::Matern32 => GpKernelKind::Matern32,
        KernelKind::Matern52 => GpKernelKind::Matern52,
    }
}

fn fit_options(config: &GpConfig) -> FitOptions {
    FitOptions {
        normalize_output: config.normalize_output,
        ..FitOptions::default()
    }
}

fn kernel(config: &GpConfig, hyperparameters: Hyperparameters) -> Result<Kernel, SimError> {
    Ok(Kernel::isotropic(
        gp_kernel_kind(config.kernel),
        hyperparameters.signal_variance,
        hyperparameters.length_scale,
    )?)
}

fn inputs_and_targets(samples: &[Sample]) -> (Vec<f64>, Vec<f64>) {
    let inputs = samples.iter().flat_map(|s| [s.x, s.y]).collect();
    let targets = samples.iter().map(|s| s.value).collect();
    (inputs, targets)
}

fn exact_gp(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    samples: &[Sample],
) -> Result<ExactGp, SimError> {
    let (inputs, targets) = inputs_and_targets(samples);
    Ok(ExactGp::fit(
        kernel(config, hyperparameters)?,
        hyperparameters.noise_variance,
        &inputs,
        2,
        &targets,
        fit_options(config),
    )?)
}

/// `gp.inducing_points` inducing points chosen by k-means++ (in the kernel's scaled
/// coordinates) among the samples' positions.
fn inducing_points(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<[f64; 2]>, SimError> {
    let (inputs, _) = inputs_and_targets(samples);
    let chosen = select_inducing_points(
        &kernel(config, hyperparameters)?,
        &inputs,
        2,
        config.inducing_points,
        InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
        rng,
    )?;
    Ok(chosen.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
}

/// At most `limit` of `samples`, evenly spaced (all of them when there are no more).
fn evenly_spaced(samples: &[Sample], limit: usize) -> Vec<Sample> {
    let n = samples.len();
    if n <= limit {
        return samples.to_vec();
    }
    (0..limit).map(|i| samples[i * n / limit]).collect()
}

impl Model {
    /// The posterior of the GP fitted to `samples` with `hyperparameters`; the one way a model
    /// is built, so that a resumed mission rebuilds exactly what the original run had.
    /// The exact model when `inducing` is empty, else the sparse one on those points.
    fn rebuild(
        config: &GpConfig,
        hyperparameters: Hyperparameters,
        samples: &[Sample],
        inducing: &[[f64; 2]],
        grid_points: &[f64],
    ) -> Result<Model, SimError> {
        let posterior = if inducing.is_empty() {
            GridPosterior::new(&exact_gp(config, hyperparameters, samples)?, grid_points)?
        } else {
            let (inputs, targets) = inputs_and_targets(samples);
            let inducing: Vec<f64> = inducing.iter().flatten().copied().collect();
            let gp = SparseGp::with_inducing(
                kernel(config, hyperparameters)?,
                hyperparameters.noise_variance,
                &inputs,
                2,
                &targets,
                &inducing,
                fit_options(config),
            )?;
            GridPosterior::from_sparse(&gp, grid_points)?
        };
        Ok(Model { posterior })
    }

    fn observe(&mut self, sample: &Sample) -> Result<(), SimError> {
        Ok(self
            .posterior
            .observe_point(&[sample.x, sample.y], sample.value)?)
    }
}

/// Maximum-likelihood hyperparameters from `current` and seeded restarts, on at most
/// `refit_max_samples` of the samples (evenly spaced); keeps `current` if every start fails.
fn refit(
    config: &GpConfig,
    current: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<Hyperparameters, SimError> {
    let mut gp = if samples.len() <= config.refit_max_samples {
        exact_gp(config, current, samples)?
    } else {
        exact_gp(
            config,
            current,
            &evenly_spaced(samples, config.refit_max_samples),
        )?
    };
    let search = HyperparameterSearch {
        restarts: config.refit_restarts,
        signal_variance_bounds: (
            config.signal_variance_bounds[0],
            config.signal_variance_bounds[1],
        ),
        length_scale_bounds: (config.length_scale_bounds[0], config.length_scale_bounds[1]),
        noise_variance_bounds: (
            config.noise_variance_bounds[0],
            config.noise_variance_bounds[1],
        ),
        max_iterations: config.refit_max_iterations,
        ..HyperparameterSearch::default()
    };
    match gp.fit_hyperparameters(rng, &search) {
        Ok(_) => Ok(Hyperparameters {
            signal_variance: gp.kernel().signal_variance(),
            length_scale: gp.kernel().length_scales()[0],
            noise_variance: gp.noise_variance(),
        }),
        Err(_) => Ok(current),
    }
}

/// The record of a decision, with the metrics of the map `mean` on the estimation grid (NaN
/// without one).
fn record(
    world: &World,
    state: &MissionState,
    mean: Option<&[f64]>,
) -> Result<DecisionRecord, SimError> {
    let grid = world.grid();
    let scorer = world.scorer();
    let metrics = match mean {
        None => pmcts_eval::Metrics {
            rmse: f64::NAN,
            mae: f64::NAN,
            hotspot_rmse: f64::NAN,
            hotspot_mae: f64::NAN,
            hotspot_fraction: f64::NAN,
        },
        Some(mean) => {
            let cells: Vec<usize> = state
                .samples
                .iter()
                .map(|sample| grid.cell_of(sample.x, sample.y))
                .collect();
            if cells.is_empty() {
                scorer.metrics_with_fraction(mean, 0.0)
            } else {
                scorer.metrics(mean, &cells)
            }?
        }
    };
    Ok(DecisionRecord {
        decision: state.decision - 1,
        samples: state.samples.len(),
        rmse: metrics.rmse,
        mae: metrics.mae,
        hotspot_rmse: metrics.hotspot_rmse,
        hotspot_mae: metrics.hotspot_mae,
        hotspot_fraction: metrics.hotspot_fraction,
        x: state.position[0],
        y: state.position[1],
        theta: state.position[2],
    })
}

/// Appends the driven path, every half sampling interval, to the mission path (without
/// repeating its start, which ends the previous path).
fn append_path(
    path: &DubinsPath,
    interval: f64,
    scratch: &mut Vec<Pose2>,
    out: &mut Vec<[f64; 3]>,
) {
    scratch.clear();
    if path.sample_every(0.5 * interval, scratch).is_ok() {
        out.extend(
            scratch
                .iter()
                .skip(1)
                .map(|pose| [pose.x, pose.y, wrap_angle(pose.theta)]),
        );
    }
}

/// The angle in `(-pi, pi]`.
fn wrap_angle(theta: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = theta.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// A stable fingerprint of everything that determines a mission's outcome.
fn fingerprint(config: &MissionConfig, planner: &PlannerConfig, world: &World, seed: u64) -> u64 {
    let mut hash = Fnv1a::new();
    let text = serde_json::to_string(&(config, planner)).unwrap_or_default();
    hash.write(text.as_bytes());
    hash.write(&seed.to_le_bytes());
    for grid in [world.grid(), world.planning_grid()] {
        for value in [grid.x_min, grid.x_max, grid.y_min, grid.y_max] {
            hash.write(&value.to_bits().to_le_bytes());
        }
        hash.write(&(grid.rows as u64).to_le_bytes());
        hash.write(&(grid.cols as u64).to_le_bytes());
    }
    for value in world.ground_truth() {
        hash.write(&value.to_bits().to_le_bytes());
    }
    hash.finish()
}

/// Decodes `bytes` as a mission checkpoint file, as a resumed mission would (the fuzz target of
/// `cargo xtask fuzz checkpoint`). With `sealed`, the bytes are taken as the checkpoint's body
/// and given their valid checksum first, so that the decoder behind the checksum is reached.
#[doc(hidden)]
pub fn fuzz_checkpoint(bytes: &[u8], sealed: bool) -> Result<(), SimError> {
    let path = Path::new("<fuzz input>");
    let bytes = if sealed {
        checkpoint::seal(bytes.to_vec())
    } else {
        bytes.to_vec()
    };
    checkpoint::decode::<MissionState>(&bytes, path, 0).map(drop)
}
