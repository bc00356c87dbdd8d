//! Configuration of worlds, missions and planners: serde structs read from TOML, validated once.
//!
//! Every struct rejects unknown keys (`#[serde(deny_unknown_fields)]`) and fills missing keys with
//! defaults. Few of them are the paper's: it states a 10 km x 10 km world with three Gaussian
//! sources of random placement and parameters and 15 Dubins primitives per pose (Section V-A),
//! a 30 x 30 grid for its real-data run and the most informative choice for the first 400
//! samples (Section V-B), and the Pareto UCB bound of Eq. 3 (exploration constant 1). Every
//! other default is this project's choice, and its field says so and why. Validation returns
//! [`SimError::InvalidConfig`] naming the dotted key as it appears in an experiment file, e.g.
//! `mission.sample_budget must be > 0, got 0`. The prefixes assume the experiment file puts the
//! three parts under `[world]`, `[mission]` and `[[planners]]`; the `*_at` variants of the
//! validators take another prefix. A configuration that passes comes back as its valid type
//! ([`ValidWorld`], [`ValidMission`], [`ValidPlanner`]), which is what a world, a mission and a
//! planner are built from: nothing downstream checks again.
//!
//! ```
//! use pmcts_sim::config::{MissionConfig, PlannerConfig, WorldConfig};
//!
//! let mission: MissionConfig = toml::from_str("sample_budget = 200\n[search]\niterations = 300").unwrap();
//! mission.validate().unwrap();
//! assert_eq!(mission.sample_budget, 200);
//! assert_eq!(mission.robot.primitives.count(), 15);
//!
//! let planner: PlannerConfig = toml::from_str("kind = \"pareto_mcts\"\nchooser = { most_informative_first = 400 }").unwrap();
//! assert_eq!(planner.label(), "pareto_mcts");
//!
//! let error = toml::from_str::<WorldConfig>("width = 1.0\nheigth = 2.0").unwrap_err();
//! assert!(error.to_string().contains("unknown field `heigth`"));
//! ```

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::SimError;

/// Parses a NetCDF selection as the command line spells it (`time=3`); see
/// [`GridConfig::select`].
pub use pmcts_env::parse_selection;

mod valid;
mod world;

pub use valid::{ValidMission, ValidPlanner, ValidWorld};
pub use world::{
    BackgroundConfig, CropConfig, CropSize, CropSource, EstimationGrid, EvaluationPoints,
    FieldConfig, GridConfig, GridCropsConfig, MAX_ESTIMATION_CELLS, SourceShapeKind,
    SyntheticConfig, WaterDisc, WorldConfig,
};

// ---------------------------------------------------------------------------------------------
// Mission
// ---------------------------------------------------------------------------------------------

/// One mission: the robot, its sensor and model, the planning budget shared by every planner,
/// and when to stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionConfig {
    /// The mission ends once the robot has taken this many samples (the last primitive is cut
    /// short at the budget). Project's choice (600): the paper gives no budget, and its
    /// synthetic error curves are discussed up to about 300 samples and its real-data run past
    /// 400.
    pub sample_budget: usize,
    /// The robot's pose at the start. Project's choice: 1 km in from the south-west corner,
    /// heading north-east.
    pub start: StartPose,
    /// Kinematics, primitives and sampling.
    pub robot: RobotConfig,
    /// The measurement noise.
    pub sensor: SensorConfig,
    /// The Gaussian-process model and its refitting schedule.
    pub gp: GpConfig,
    /// The search budget and parameters, the same for every planner.
    pub search: SearchSettings,
    /// Write a checkpoint every this many decisions (when a checkpoint path is given).
    /// Project's choice.
    pub checkpoint_every: usize,
    /// Compute the map and the metrics on the estimation grid after the decision at which the
    /// sample count reaches each multiple of this many samples, and after the last decision
    /// (other decision records then hold NaN metrics). 0 (default): after every decision when
    /// the estimation grid is the planning grid (the mean is then at hand), else every
    /// `sample_budget / 50` samples (at least 1), since a map over a large estimation grid
    /// costs `O(n)` (exact) or `O(M)` (sparse) per cell.
    pub metrics_every: usize,
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            sample_budget: 600,
            start: StartPose::default(),
            robot: RobotConfig::default(),
            sensor: SensorConfig::default(),
            gp: GpConfig::default(),
            search: SearchSettings::default(),
            checkpoint_every: 10,
            metrics_every: 0,
        }
    }
}

/// A pose in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// x (metres).
    pub x: f64,
    /// y (metres).
    pub y: f64,
    /// Heading (radians, counter-clockwise from +x).
    pub theta: f64,
}

impl Default for StartPose {
    fn default() -> Self {
        StartPose {
            x: 1_000.0,
            y: 1_000.0,
            theta: PI / 4.0,
        }
    }
}

/// The robot: a Dubins car that samples at a fixed arc-length interval.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Minimum turning radius (metres). Project's choice (250 m, an autonomous surface vessel's
    /// scale in a 10 km world); the paper gives none.
    pub turning_radius: f64,
    /// Arc length (metres) between two samples along the executed path. Project's choice
    /// (200 m); the paper gives none.
    pub sampling_interval: f64,
    /// The motion-primitive library.
    pub primitives: PrimitiveConfig,
    /// Where a primitive must leave a safe continuation (a loiter circle of its end pose that
    /// passes the admissibility check; see [`crate::safety`]): `"always"` (default) or
    /// `"masked"` (only on a world with a mask, this project's rule before). Without the
    /// lookahead a robot can end a primitive at the workspace's edge facing out, where no
    /// primitive, loiter circle or escape path is admissible, and the mission ends stuck: on
    /// compact-source worlds with a zero prior mean, half of Pareto MCTS's missions did.
    pub lookahead: Lookahead,
}

/// Where primitives need the dead-end lookahead (see [`RobotConfig::lookahead`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lookahead {
    /// On every world.
    #[default]
    Always,
    /// Only on a world with a mask.
    Masked,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            turning_radius: 250.0,
            sampling_interval: 200.0,
            primitives: PrimitiveConfig::default(),
            lookahead: Lookahead::Always,
        }
    }
}

/// Dubins primitives laid out on a fan (`pmcts_motion::PrimitiveSet::Fan`): for each of
/// `n_headings` heading changes `delta` spread evenly over `[-max_heading_change,
/// max_heading_change]` and each of `lengths`, the shortest Dubins path to the pose at distance
/// `length` in direction `delta` with heading `delta` (both relative to the robot). The paper
/// states 15 Dubins primitives per pose; their layout (5 heading changes within 60 degrees x 3
/// lengths of 600, 1000 and 1400 m) is this project's choice: the paper only illustrates a fan
/// of primitive paths, without numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrimitiveConfig {
    /// Number of heading changes (odd keeps "straight ahead").
    pub n_headings: usize,
    /// Largest heading change (radians), in `[0, pi]`.
    pub max_heading_change: f64,
    /// Distances (metres) from the start to the end of the primitives.
    pub lengths: Vec<f64>,
}

impl Default for PrimitiveConfig {
    fn default() -> Self {
        PrimitiveConfig {
            n_headings: 5,
            max_heading_change: PI / 3.0,
            lengths: vec![600.0, 1_000.0, 1_400.0],
        }
    }
}

impl PrimitiveConfig {
    /// Number of primitives in the library (before workspace filtering).
    pub fn count(&self) -> usize {
        self.n_headings * self.lengths.len()
    }
}

/// The sensor: the field value plus independent Gaussian noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation of the measurement noise (field units). Project's choice (0.05, 5%
    /// of the largest source amplitude); the paper gives none.
    pub noise_std: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig { noise_std: 0.05 }
    }
}

/// Covariance function of the GP: pmcts-gp's kernel shapes, spelt `"rbf"`, `"matern12"`,
/// `"matern32"` and `"matern52"` in a configuration.
pub use pmcts_gp::KernelKind;

/// The GP model: initial hyperparameters and the refitting schedule. The paper gives none of
/// these numbers; every default is this project's choice (an RBF kernel with a length scale of
/// the sources' size, refitted by marginal likelihood every few decisions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpConfig {
    /// Covariance function.
    ///
    /// The default, the RBF, models a smooth field. For a rough one, such as terrain, `Matern12`
    /// gave a lower RMSE on each of four terrain maps (by 0.9 to 3.7 grey levels, as good as
    /// PyPolo's attentive kernel) in the comparison with PyPolo and SGP-Tools (`docs/peers.md`).
    pub kernel: KernelKind,
    /// Initial signal variance.
    pub signal_variance: f64,
    /// Initial length scale (metres).
    pub length_scale: f64,
    /// Initial noise variance.
    pub noise_variance: f64,
    /// Standardise the samples (subtract their mean, divide by their standard deviation) each
    /// time the model is rebuilt, so that the prior mean is the sample mean; the
    /// hyperparameters then refer to standardised values. Default: false (raw units, the prior
    /// mean of `prior_mean`). With `true`, `prior_mean` must be `"sample_mean"` (the
    /// standardisation's own offset) or `"zero"` (read as the same).
    pub normalize_output: bool,
    /// The GP's prior mean, what the map shows far from every sample: `"sample_mean"`
    /// (default), `"zero"`, or `{ constant = c }` in the field's units. Default: the sample
    /// mean, because it assumes nothing about the field: a zero prior predicts the synthetic
    /// sources' flat zero background for free (a planner that never samples the background
    /// loses nothing by it) and makes unvisited cells of a grid normalised to `[0, 1]` look
    /// like its minimum. A user who knows the background says so with `"zero"` or a constant.
    pub prior_mean: PriorMeanConfig,
    /// Refit the hyperparameters by marginal likelihood every this many decisions (0: never).
    pub refit_every: usize,
    /// Do not refit before the model holds this many samples.
    pub refit_min_samples: usize,
    /// Iteration cap of one refit (bounded optimisation).
    pub refit_max_iterations: usize,
    /// Random restarts of one refit, drawn from the mission seed, besides the current values.
    pub refit_restarts: usize,
    /// Bounds `[min, max]` of the length scale (metres) during refitting.
    pub length_scale_bounds: [f64; 2],
    /// Bounds of the signal variance during refitting.
    pub signal_variance_bounds: [f64; 2],
    /// Bounds of the noise variance during refitting.
    pub noise_variance_bounds: [f64; 2],
    /// Which GP the mission keeps: `"exact"`, `"sparse"` or `"auto"` (default). See
    /// [`GpModelKind`].
    pub model: GpModelKind,
    /// Inducing points `M` of the sparse model, chosen by k-means++ from the samples (seeded
    /// from the trial) at the switch to the sparse model, then kept or chosen afresh at every
    /// refit as `long_refit` says. Default 1000: the sparse map of a
    /// 2,000-sample mission is within a few percent of the exact one (docs/experiments.md,
    /// "Large missions"). Must not exceed `mission.sample_budget`.
    pub inducing_points: usize,
    /// With `model = "auto"`: the exact GP up to this many samples, the sparse one above.
    /// Default 2000: an exact update then costs at most about 10 ms (docs/performance.md).
    pub sparse_above: usize,
    /// The hyperparameter search of a refit uses at most this many samples, evenly spaced over
    /// the mission (all of them below), so that a refit costs `O(refit_max_samples^3)` however
    /// long the mission. Default 1000.
    pub refit_max_samples: usize,
    /// Once the model holds more than `refit_max_samples` samples, a refit (every
    /// `refit_every` decisions) waits until the samples have grown by this factor since the
    /// last rebuild, so that rebuilding from all `n` samples (`O(n M^2)` sparse, `O(n^3)`
    /// exact) costs a bounded amount per sample. Default 1.1; must be >= 1.
    pub refit_growth: f64,
    /// How a refit treats a model over more than `refit_max_samples` samples: `"afresh"`
    /// (default) or `"warm"`. See [`LongRefit`].
    pub long_refit: LongRefit,
    /// With `long_refit = "warm"`: at most this fraction of the inducing points move at a
    /// refit (rounded up; 0 keeps them all). Default 0.05, "a few": 50 of 1,000 points, so
    /// that over the ten refits from 2,000 to 5,000 samples up to half of them can follow the
    /// robot.
    pub inducing_moves: f64,
    /// With `long_refit = "warm"`: the iteration cap of a refit past `refit_max_samples`
    /// samples (in place of `refit_max_iterations`). Default 5: the search starts at the
    /// previous optimum and the samples grew by `refit_growth` since, so a few steps follow the
    /// optimum from refit to refit, while each step of the sparse model's bound costs
    /// `O(n M^2)` (about a second at n = 10,000 and M = 1,000, docs/performance.md).
    pub long_refit_iterations: usize,
    /// With `long_refit = "warm"`: what a sparse model's refit past `refit_max_samples`
    /// samples maximises, `"subset"` (default) or `"bound"`. See [`RefitObjective`]. Left out
    /// of the serialised configuration when it is the default, so that configurations written
    /// before it existed keep their hash.
    #[serde(skip_serializing_if = "RefitObjective::is_default")]
    pub long_refit_objective: RefitObjective,
}

/// How a mission refits a model over more than `refit_max_samples` samples (see
/// [`GpConfig::long_refit`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LongRefit {
    /// A refit changes the map where the data say so and nowhere else. The hyperparameter
    /// search starts from the current values only (no random restarts, which could jump to
    /// another optimum) and takes at most `long_refit_iterations` steps, on the exact
    /// likelihood of `refit_max_samples` evenly spaced samples (`O(n^3)` on all of them would
    /// not stay bounded; along a track 200 m apart with length scales of hundreds of metres or
    /// more the subset keeps most of the information), or, for the sparse model with
    /// `long_refit_objective = "bound"`, on its own evidence bound over all samples
    /// ([`RefitObjective`]). The inducing points persist: the
    /// k-means++ choice at the switch to the sparse model, then at every refit at most
    /// `inducing_moves` of them move onto the samples taken since the last one, each only where
    /// it explains more prior variance than it leaves and more than the noise variance
    /// (`pmcts_gp::update_inducing_points`).
    ///
    /// Refits about twice as fast as [`LongRefit::Afresh`] on the POAM protocol, but its maps
    /// were no better: with the subset objective they ended level with afresh on two maps and
    /// 5.4% worse on the third, and rose above their running minimum in 11 of 30 missions
    /// against afresh's 7; with the bound, 11% to 54% worse (docs/experiments.md, "Warm refits
    /// on a subset").
    Warm,
    /// The default: the search on `refit_max_samples` evenly spaced samples with the exact
    /// likelihood and `refit_restarts` random restarts, and inducing points chosen afresh by
    /// k-means++ from all samples at every rebuild. The map can move at every refit, but on the
    /// POAM protocol (5,000 samples on SRTM terrain, 500 inducing points) it matched the exact
    /// GP's within its interval, and the registered comparison with the warm rule
    /// (`experiments/poam-refits.toml`) kept it the default.
    #[default]
    Afresh,
}

/// What a warm refit of the sparse model past `refit_max_samples` samples maximises (see
/// [`GpConfig::long_refit_objective`]). Both start from the current values alone and take at
/// most `long_refit_iterations` steps; the exact model's long refits always use the subset.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefitObjective {
    /// The exact log marginal likelihood of `refit_max_samples` samples evenly spaced over the
    /// mission, `O(refit_max_samples^3)` per evaluation however long the mission. The sparse
    /// model's bound is a biased objective when its inducing points are too few for the
    /// field: its trace term `tr(K - Q) / (2 noise)` falls as the noise or the length scale
    /// grows, so the search explains the field as noise (Bauer, van der Wilk & Rasmussen,
    /// NeurIPS 2016). On SRTM terrain with 500 inducing points it drove the noise variance to
    /// its upper bound and the length scale to 7.5-8.6 units where the subset gave 1.3-3.4, and
    /// the map stopped improving. The subset has its own weakness: along a long track its
    /// samples thin out, and on the `large` world (10,000 samples, 1,000 inducing points) its
    /// maps stopped improving where the bound's did not (docs/experiments.md, "Warm refits on a
    /// subset" and the `large` stability runs).
    #[default]
    Subset,
    /// The sparse model's own evidence bound (VFE, Titsias 2009) over all samples with its
    /// current inducing points, `O(n M^2)` per evaluation with its gradient
    /// (`pmcts_gp::SparseGp::fit_hyperparameters`): every sample counts, at the cost of the
    /// bias above when `M` is small for the field.
    Bound,
}

impl RefitObjective {
    /// Whether this is the default ([`RefitObjective::Subset`]).
    #[must_use]
    pub fn is_default(&self) -> bool {
        *self == RefitObjective::Subset
    }
}

/// The GP's prior mean (see [`GpConfig::prior_mean`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PriorMeanConfig {
    /// The mean of the samples the model holds (it follows every new sample).
    #[default]
    SampleMean,
    /// Zero.
    Zero,
    /// A constant, in the field's units.
    Constant(f64),
}

/// Which GP a mission keeps (see [`GpConfig::model`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GpModelKind {
    /// The exact GP throughout: `O(n^2)` per sample and `O(n^3)` per refit.
    Exact,
    /// The sparse VFE GP with `inducing_points` inducing points once the mission holds more
    /// samples than that (below, VFE with every sample as an inducing point is the exact GP, so
    /// the exact GP is kept): `O(M^2)` per sample.
    Sparse,
    /// The exact GP up to `sparse_above` samples, then the sparse one (default).
    #[default]
    Auto,
}

impl GpConfig {
    /// Whether a model over `n` samples is the sparse one.
    pub fn is_sparse_at(&self, n: usize) -> bool {
        match self.model {
            GpModelKind::Exact => false,
            GpModelKind::Sparse => n > self.inducing_points,
            GpModelKind::Auto => n > self.sparse_above.max(self.inducing_points),
        }
    }
}

impl Default for GpConfig {
    fn default() -> Self {
        GpConfig {
            kernel: KernelKind::Rbf,
            signal_variance: 0.1,
            length_scale: 1_000.0,
            noise_variance: 0.0025,
            normalize_output: false,
            prior_mean: PriorMeanConfig::SampleMean,
            refit_every: 10,
            refit_min_samples: 30,
            refit_max_iterations: 50,
            refit_restarts: 1,
            length_scale_bounds: [200.0, 5_000.0],
            signal_variance_bounds: [1e-3, 10.0],
            noise_variance_bounds: [1e-5, 0.1],
            model: GpModelKind::Auto,
            inducing_points: 1000,
            sparse_above: 2000,
            refit_max_samples: 1000,
            refit_growth: 1.1,
            long_refit: LongRefit::Afresh,
            inducing_moves: 0.05,
            long_refit_iterations: 5,
            long_refit_objective: RefitObjective::Subset,
        }
    }
}

/// Search budget and parameters (the same for every planner of an experiment).
///
/// The paper gives none of these numbers; each default is this project's choice, with its
/// reason on the field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchSettings {
    /// Iterations per decision. Project's choice (500): the root's 15 children each get tens of
    /// visits, and a decision stays in the tens of milliseconds.
    pub iterations: usize,
    /// Maximum depth of the tree (primitives below the root). Project's choice (3).
    pub max_depth: usize,
    /// Random primitives appended to the tree path in the simulation step, with
    /// `horizon = "tree_plus_rollout"` only. Project's choice (1).
    pub rollout_depth: usize,
    /// How long a simulated trajectory is: `{ primitives = N }` (every trajectory N
    /// primitives, the rollout filling up what the tree path leaves), `{ samples = N }` (every
    /// trajectory N samples, its last primitive cut short), or `"tree_plus_rollout"` (the tree
    /// path plus `rollout_depth` primitives, so that trajectories through a deeper subtree are
    /// longer). Default: `{ samples = 20 }`, four primitives of the mean length: the mission's
    /// budget is counted in samples and both objectives are sums over samples, so trajectories
    /// of equal sample counts compare fairly, and with 4 primitives the search rewarded long
    /// primitives for their length alone (docs/experiments.md, "Planning horizon", has the
    /// measurement and the rule fixed before it).
    pub horizon: PlanningHorizon,
    /// What a trajectory backs up: `"total"` (the sum over its samples) or `"per_sample"` (that
    /// sum divided by its number of samples). Default: total; with a horizon counted in samples
    /// the two order trajectories alike, since every trajectory holds the same number of samples
    /// (docs/experiments.md, "Planning horizon").
    pub returns: ReturnsKind,
    /// Exploration constant of the bandit bound (1.0 = the paper's Pareto UCB, Eq. 3).
    pub exploration: f64,
    /// Normalise returns by their min/max within the search before the bandit bound. Project's
    /// choice: the bound of Eq. 3 assumes rewards in `[0, 1]`, which raw variance reductions and
    /// sums of means are not.
    pub normalization: bool,
    /// The smallest range the min/max normalisation divides each objective by, in the
    /// objective's own units: `{ information = a, value = b }`, `a` for the variance-reduction
    /// objective (Information and Pareto MCTS), `b` for the objectives in field units (Pareto
    /// MCTS's hotspot value, UCB MCTS's `mu + sqrt(beta) sigma`), both summed over a
    /// trajectory. Default 0 and 0 (the plain stretch, as in the paper): no value suits every
    /// field, since both objectives scale with the field's amplitude and the horizon.
    pub normalization_floor: NormalizationFloor,
    /// The tree grows below a node only while its path holds fewer than this many samples
    /// (besides `max_depth` in primitives); the rollout fills up the rest of the horizon.
    /// Default: none (the tree is bounded by `max_depth` alone), so the random tail of a
    /// 20-sample horizon is 0 to 11 samples depending on the primitives on the path.
    pub max_tree_samples: Option<usize>,
    /// Which root child the most-informative phase of Pareto MCTS takes (`chooser = {
    /// most_informative_first = N }`): `"most_visited"` (default: the most visited member of
    /// the root's Pareto set, the standard "robust child" of MCTS, whose mean return rests on
    /// the most trajectories) or `"largest_mean"` (the member with the largest mean variance
    /// reduction, which a child visited once with a lucky rollout can win; this project's rule
    /// before).
    pub informative_root: InformativeRoot,
    /// Which planning cells the information objective and UCB MCTS's `beta_t` count:
    /// `"observable"` (default: cells the robot may enter, the unmasked ones, so land of an
    /// ocean grid neither adds variance reduction nor widens `beta_t`) or `"all"` (every cell
    /// of the planning grid, this project's rule before). The same on a world without a mask.
    pub information_cells: InformationCells,
    /// Keep the chosen subtree as the next root. Its statistics were computed on the model of
    /// the previous decision, so the default is false.
    pub reuse_tree: bool,
}

/// How long a simulated trajectory is (see [`SearchSettings::horizon`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PlanningHorizon {
    /// The tree path plus `rollout_depth` primitives (variable length).
    TreePlusRollout,
    /// Exactly this many primitives per trajectory (fewer only at the mission's end or where
    /// no primitive is admissible).
    Primitives(usize),
    /// Exactly this many samples per trajectory (fewer only at the mission's end or where no
    /// primitive is admissible); the primitive that crosses the count is cut short.
    Samples(usize),
}

/// The normalisation floors of [`SearchSettings::normalization_floor`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NormalizationFloor {
    /// Floor of the variance-reduction objective (GP units squared, summed over a trajectory).
    pub information: f64,
    /// Floor of the objectives in field units (summed over a trajectory).
    pub value: f64,
}

/// The root rule of the most-informative phase (see [`SearchSettings::informative_root`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InformativeRoot {
    /// The most visited member of the root's Pareto set.
    #[default]
    MostVisited,
    /// The member of the root's Pareto set with the largest mean variance reduction.
    LargestMean,
}

/// The cells of the information objective (see [`SearchSettings::information_cells`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InformationCells {
    /// The cells the robot may enter.
    #[default]
    Observable,
    /// Every cell of the planning grid.
    All,
}

/// What a trajectory backs up (see [`SearchSettings::returns`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReturnsKind {
    /// The sum of the rewards of the trajectory's samples.
    #[default]
    Total,
    /// That sum divided by the trajectory's number of samples.
    PerSample,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            iterations: 500,
            max_depth: 3,
            rollout_depth: 1,
            horizon: PlanningHorizon::Samples(20),
            returns: ReturnsKind::Total,
            exploration: 1.0,
            normalization: true,
            normalization_floor: NormalizationFloor::default(),
            max_tree_samples: None,
            informative_root: InformativeRoot::MostVisited,
            information_cells: InformationCells::Observable,
            reuse_tree: false,
        }
    }
}

impl MissionConfig {
    /// Checks every value; keys are reported under `prefix.` (see [`MissionConfig::validate`]).
    fn check_at(&self, prefix: &str) -> Result<(), SimError> {
        at_least(prefix, "sample_budget", self.sample_budget, 1)?;
        at_least(prefix, "checkpoint_every", self.checkpoint_every, 1)?;
        let start = format!("{prefix}.start");
        finite(&start, "x", self.start.x)?;
        finite(&start, "y", self.start.y)?;
        finite(&start, "theta", self.start.theta)?;

        let robot = format!("{prefix}.robot");
        positive(&robot, "turning_radius", self.robot.turning_radius)?;
        positive(&robot, "sampling_interval", self.robot.sampling_interval)?;
        let primitives = format!("{robot}.primitives");
        let library = &self.robot.primitives;
        at_least(&primitives, "n_headings", library.n_headings, 1)?;
        if !(library.max_heading_change.is_finite()
            && (0.0..=PI).contains(&library.max_heading_change))
        {
            return Err(SimError::config(
                format!("{primitives}.max_heading_change"),
                format!("must be in [0, pi], got {}", library.max_heading_change),
            ));
        }
        if library.n_headings > 1 && library.max_heading_change == 0.0 {
            return Err(SimError::config(
                format!("{primitives}.max_heading_change"),
                format!(
                    "must be > 0 when n_headings > 1 (got n_headings = {})",
                    library.n_headings
                ),
            ));
        }
        if library.lengths.is_empty() {
            return Err(SimError::config(
                format!("{primitives}.lengths"),
                "must hold at least one length, got []",
            ));
        }
        for (index, &length) in library.lengths.iter().enumerate() {
            if !(length.is_finite() && length > 0.0) {
                return Err(SimError::config(
                    format!("{primitives}.lengths[{index}]"),
                    format!("must be > 0, got {length}"),
                ));
            }
        }

        let shortest = library
            .lengths
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if shortest < self.robot.sampling_interval {
            return Err(SimError::config(
                format!("{primitives}.lengths"),
                format!(
                    "must all be >= {robot}.sampling_interval ({}) so that every primitive takes a \
                     sample, got {shortest}",
                    self.robot.sampling_interval
                ),
            ));
        }

        let sensor = format!("{prefix}.sensor");
        non_negative(&sensor, "noise_std", self.sensor.noise_std)?;

        self.validate_gp(prefix)?;
        self.validate_search(prefix)
    }

    /// The GP's keys, under `prefix.gp`.
    fn validate_gp(&self, prefix: &str) -> Result<(), SimError> {
        let gp = format!("{prefix}.gp");
        positive(&gp, "signal_variance", self.gp.signal_variance)?;
        positive(&gp, "length_scale", self.gp.length_scale)?;
        positive(&gp, "noise_variance", self.gp.noise_variance)?;
        range(
            &gp,
            "length_scale_bounds",
            self.gp.length_scale_bounds,
            true,
        )?;
        range(
            &gp,
            "signal_variance_bounds",
            self.gp.signal_variance_bounds,
            true,
        )?;
        range(
            &gp,
            "noise_variance_bounds",
            self.gp.noise_variance_bounds,
            true,
        )?;
        if self.gp.refit_every > 0 {
            at_least(&gp, "refit_max_iterations", self.gp.refit_max_iterations, 1)?;
        }
        at_least(&gp, "inducing_points", self.gp.inducing_points, 1)?;
        at_least(&gp, "refit_max_samples", self.gp.refit_max_samples, 2)?;
        if !(self.gp.refit_growth.is_finite() && self.gp.refit_growth >= 1.0) {
            return Err(SimError::config(
                format!("{gp}.refit_growth"),
                format!("must be finite and >= 1, got {}", self.gp.refit_growth),
            ));
        }
        at_least(
            &gp,
            "long_refit_iterations",
            self.gp.long_refit_iterations,
            1,
        )?;
        if !(0.0..=1.0).contains(&self.gp.inducing_moves) {
            return Err(SimError::config(
                format!("{gp}.inducing_moves"),
                format!("must be in [0, 1], got {}", self.gp.inducing_moves),
            ));
        }
        match self.gp.prior_mean {
            PriorMeanConfig::Constant(value) if !value.is_finite() => {
                return Err(SimError::config(
                    format!("{gp}.prior_mean"),
                    format!("a constant prior mean must be finite, got {value}"),
                ));
            }
            PriorMeanConfig::Constant(value) if self.gp.normalize_output => {
                return Err(SimError::config(
                    format!("{gp}.prior_mean"),
                    format!(
                        "a constant prior mean ({value}) cannot be combined with \
                         {gp}.normalize_output = true, whose prior mean is the sample mean"
                    ),
                ));
            }
            _ => {}
        }
        if self.gp.model == GpModelKind::Sparse && self.gp.inducing_points > self.sample_budget {
            return Err(SimError::config(
                format!("{gp}.inducing_points"),
                format!(
                    "must be <= {prefix}.sample_budget ({}) with model = \"sparse\" (more \
                     inducing points than the mission has samples), got {}",
                    self.sample_budget, self.gp.inducing_points
                ),
            ));
        }
        Ok(())
    }

    /// The search's keys, under `prefix.search`.
    fn validate_search(&self, prefix: &str) -> Result<(), SimError> {
        let search = format!("{prefix}.search");
        at_least(&search, "iterations", self.search.iterations, 1)?;
        at_least(&search, "max_depth", self.search.max_depth, 1)?;
        match self.search.horizon {
            PlanningHorizon::Primitives(0) | PlanningHorizon::Samples(0) => {
                return Err(SimError::config(
                    format!("{search}.horizon"),
                    "must be at least 1 primitive or sample, got 0",
                ));
            }
            PlanningHorizon::Primitives(n) | PlanningHorizon::Samples(n) if n > 10_000 => {
                return Err(SimError::config(
                    format!("{search}.horizon"),
                    format!("must be at most 10000, got {n}"),
                ));
            }
            _ => {}
        }
        if !(self.search.exploration.is_finite() && self.search.exploration >= 0.0) {
            return Err(SimError::config(
                format!("{search}.exploration"),
                format!("must be finite and >= 0, got {}", self.search.exploration),
            ));
        }
        let floor = format!("{search}.normalization_floor");
        non_negative(
            &floor,
            "information",
            self.search.normalization_floor.information,
        )?;
        non_negative(&floor, "value", self.search.normalization_floor.value)?;
        if let Some(samples) = self.search.max_tree_samples {
            at_least(&search, "max_tree_samples", samples, 1)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Planners
// ---------------------------------------------------------------------------------------------

/// A planner. All MCTS planners run on the same engine with the mission's search budget; they
/// differ in the reward vector and the child chooser.
///
/// In TOML: `kind = "information_mcts"`, `kind = "ucb_mcts"` (optional `delta`, `beta_scale`),
/// `kind = "pareto_mcts"` (optional `chooser = "uniform"` or
/// `chooser = { most_informative_first = 400 }`), `kind = "weighted_sum_mcts"` (`weights`),
/// `kind = "lawnmower"` (optional `spacing`); each with an optional `name` (the label in the
/// outputs; default: the kind).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlannerConfig {
    /// Information MCTS: D = 1, the exact variance reduction over the planning grid.
    InformationMcts {
        /// Label in the outputs (default `information_mcts`).
        #[serde(default)]
        name: Option<String>,
    },
    /// UCB MCTS: D = 1, `sum over samples of mu(x) + sqrt(beta_t) sigma(x)` with the GP-UCB
    /// schedule `beta_t = 2 ln(|G| t^2 pi^2 / (6 delta))` (Srinivas et al. 2010), `|G|` the
    /// planning-grid size and `t` the decision number from 1, times `beta_scale`.
    UcbMcts {
        /// Label in the outputs (default `ucb_mcts`).
        #[serde(default)]
        name: Option<String>,
        /// Confidence parameter `delta` in (0, 1). Default 0.1.
        #[serde(default = "default_ucb_delta")]
        delta: f64,
        /// Factor on `beta_t` (1.0 = the theoretical schedule). Default 1.0.
        #[serde(default = "default_one")]
        beta_scale: f64,
    },
    /// Pareto MCTS: D = 2 (variance reduction, sum of predicted means).
    ParetoMcts {
        /// Label in the outputs (default `pareto_mcts`).
        #[serde(default)]
        name: Option<String>,
        /// How to pick among the Pareto-optimal children.
        #[serde(default)]
        chooser: ParetoChooser,
    },
    /// Weighted-sum MCTS baseline: D = 1, `w_0 * info / info_scale + w_1 * hotspot / hotspot_scale`,
    /// each objective divided by a per-decision scale (its largest one-primitive value at the
    /// root) so that the weights are comparable.
    WeightedSumMcts {
        /// Label in the outputs (default `weighted_sum_mcts`).
        #[serde(default)]
        name: Option<String>,
        /// Weights of (variance reduction, hotspot value); non-negative, not both zero.
        #[serde(default = "default_weights")]
        weights: [f64; 2],
    },
    /// Lawnmower sweep: back-and-forth straight lanes `spacing` apart, no model in the loop.
    Lawnmower {
        /// Label in the outputs (default `lawnmower`).
        #[serde(default)]
        name: Option<String>,
        /// Distance (metres) between two lanes. Default 1000 m.
        #[serde(default = "default_spacing")]
        spacing: f64,
    },
}

/// How Pareto MCTS picks among the Pareto-optimal children.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ParetoChooser {
    /// Uniformly at random (the paper's Algorithm 1), and the most visited child at the root.
    #[default]
    Uniform,
    /// Prefer the most informative child (objective 0) while the robot holds fewer than this
    /// many samples, then uniform (the paper's CDOM run: 400).
    MostInformativeFirst(usize),
}

fn default_ucb_delta() -> f64 {
    0.1
}
fn default_one() -> f64 {
    1.0
}
fn default_weights() -> [f64; 2] {
    [0.5, 0.5]
}
fn default_spacing() -> f64 {
    1_000.0
}

impl PlannerConfig {
    /// The label used in outputs: `name` if given, else the kind (`information_mcts`, ...).
    pub fn label(&self) -> &str {
        let (name, kind) = match self {
            PlannerConfig::InformationMcts { name } => (name, "information_mcts"),
            PlannerConfig::UcbMcts { name, .. } => (name, "ucb_mcts"),
            PlannerConfig::ParetoMcts { name, .. } => (name, "pareto_mcts"),
            PlannerConfig::WeightedSumMcts { name, .. } => (name, "weighted_sum_mcts"),
            PlannerConfig::Lawnmower { name, .. } => (name, "lawnmower"),
        };
        name.as_deref().unwrap_or(kind)
    }

    /// The three planners of the paper, with default parameters.
    pub fn paper_planners() -> Vec<PlannerConfig> {
        vec![
            PlannerConfig::InformationMcts { name: None },
            PlannerConfig::UcbMcts {
                name: None,
                delta: default_ucb_delta(),
                beta_scale: 1.0,
            },
            PlannerConfig::ParetoMcts {
                name: None,
                chooser: ParetoChooser::Uniform,
            },
        ]
    }

    /// Checks every value; keys are reported under `prefix.` (see [`PlannerConfig::validate`]).
    fn check_at(&self, prefix: &str) -> Result<(), SimError> {
        let name = match self {
            PlannerConfig::InformationMcts { name }
            | PlannerConfig::UcbMcts { name, .. }
            | PlannerConfig::ParetoMcts { name, .. }
            | PlannerConfig::WeightedSumMcts { name, .. }
            | PlannerConfig::Lawnmower { name, .. } => name,
        };
        if let Some(name) = name {
            let valid = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid {
                return Err(SimError::config(
                    format!("{prefix}.name"),
                    format!(
                        "must be non-empty and use only ASCII letters, digits, '_' and '-', got {name:?}"
                    ),
                ));
            }
        }
        match self {
            PlannerConfig::InformationMcts { .. } => {}
            PlannerConfig::UcbMcts {
                delta, beta_scale, ..
            } => {
                if !(delta.is_finite() && *delta > 0.0 && *delta < 1.0) {
                    return Err(SimError::config(
                        format!("{prefix}.delta"),
                        format!("must be in (0, 1), got {delta}"),
                    ));
                }
                non_negative(prefix, "beta_scale", *beta_scale)?;
            }
            PlannerConfig::ParetoMcts { chooser, .. } => {
                if let ParetoChooser::MostInformativeFirst(0) = chooser {
                    return Err(SimError::config(
                        format!("{prefix}.chooser.most_informative_first"),
                        "must be > 0 (use chooser = \"uniform\" otherwise), got 0",
                    ));
                }
            }
            PlannerConfig::WeightedSumMcts { weights, .. } => {
                for (index, weight) in weights.iter().enumerate() {
                    if !(weight.is_finite() && *weight >= 0.0) {
                        return Err(SimError::config(
                            format!("{prefix}.weights[{index}]"),
                            format!("must be finite and >= 0, got {weight}"),
                        ));
                    }
                }
                if weights[0] + weights[1] == 0.0 {
                    return Err(SimError::config(
                        format!("{prefix}.weights"),
                        "must not be all zero, got [0, 0]",
                    ));
                }
            }
            PlannerConfig::Lawnmower { spacing, .. } => positive(prefix, "spacing", *spacing)?,
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------

pub(super) fn positive(prefix: &str, key: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::config(
            format!("{prefix}.{key}"),
            format!("must be finite and > 0, got {value}"),
        ))
    }
}

pub(super) fn non_negative(prefix: &str, key: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SimError::config(
            format!("{prefix}.{key}"),
            format!("must be finite and >= 0, got {value}"),
        ))
    }
}

pub(super) fn finite(prefix: &str, key: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimError::config(
            format!("{prefix}.{key}"),
            format!("must be finite, got {value}"),
        ))
    }
}

pub(super) fn at_least(
    prefix: &str,
    key: &str,
    value: usize,
    minimum: usize,
) -> Result<(), SimError> {
    if value >= minimum {
        Ok(())
    } else {
        let bound = if minimum == 1 {
            "> 0".to_owned()
        } else {
            format!(">= {minimum}")
        };
        Err(SimError::config(
            format!("{prefix}.{key}"),
            format!("must be {bound}, got {value}"),
        ))
    }
}

/// `[min, max]` with both finite, `min <= max`, and `min > 0` when `strictly_positive` (else
/// `min >= 0`).
pub(super) fn range(
    prefix: &str,
    key: &str,
    bounds: [f64; 2],
    strictly_positive: bool,
) -> Result<(), SimError> {
    let [low, high] = bounds;
    let low_ok = if strictly_positive {
        low > 0.0
    } else {
        low >= 0.0
    };
    if low.is_finite() && high.is_finite() && low_ok && low <= high {
        Ok(())
    } else {
        let lower = if strictly_positive { "0 < " } else { "0 <= " };
        Err(SimError::config(
            format!("{prefix}.{key}"),
            format!("must be [min, max] with {lower}min <= max, got [{low}, {high}]"),
        ))
    }
}
