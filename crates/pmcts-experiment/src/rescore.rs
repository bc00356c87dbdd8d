//! Re-scoring under common hyperparameters: every planner's maps rebuilt from its own samples
//! with one set of GP hyperparameters per world, so that "planner A maps better" says where A
//! sampled, not what A's own hyperparameter fit learned from its samples.
//!
//! Each mission refits its GP hyperparameters on its own samples (`mission.gp.refit_every`), so
//! the planners' final errors mix two things. Here, for every seed (world) of an experiment:
//!
//! 1. **The common fit.** The union of all planners' final samples of that seed, ordered by
//!    planner label and then in the order each planner took them (so the fit does not depend on
//!    the planners' order in the configuration), is given to the mission's own refit,
//!    [`pmcts_sim::online::refit`], starting from the mission's initial hyperparameters
//!    (`mission.gp.signal_variance`, `length_scale`, `noise_variance`) with a ChaCha8 stream
//!    seeded by `world_seed ^` [`RESCORE_SEED_SALT`]. The refit keeps the mission's rule of
//!    searching on at most `mission.gp.refit_max_samples` samples, evenly spaced over its input:
//!    for three planners of 600 samples and the default 1000, a subset of the union. When the
//!    search fails, the failure is recorded (the `fit` column of
//!    `common_hyperparameters.csv`, and the report) and the initial hyperparameters are used.
//! 2. **The maps.** For each planner and each metric point of its trial (each decision whose
//!    `rmse` is finite), the exact GP ([`pmcts_sim::online::exact_gp`]) on the planner's first
//!    `samples` samples with the common hyperparameters predicts the mean at the cell centres
//!    of the trial's estimation grid, which is scored against the trial's ground truth like the
//!    mission scores its own map ([`pmcts_eval::GroundTruth::metrics`], all eight metrics).
//!
//! The exact GP costs `O(n^3)` per metric point, so a trial with more than
//! [`MAX_RESCORED_SAMPLES`] samples (the default exact/sparse threshold, `gp.sparse_above`) is
//! not re-scored: it is listed as skipped, with the reason, and has no rows. A trial whose maps
//! cannot be built (a factorisation that fails) is skipped the same way.
//!
//! Outputs, in the experiment directory, deterministic (the same trials give the same bytes at
//! any thread count):
//!
//! | file | columns |
//! |---|---|
//! | `rescored.csv` | [`RESCORED_HEADER`]: one row per planner, seed and metric point |
//! | `common_hyperparameters.csv` | [`COMMON_HYPERPARAMETERS_HEADER`]: one row per seed; `fit` is `ok` or the failure |

use crate::error::ExperimentError;
use crate::tables::{RESCORED_HEADER, write_metric_row};
use crate::trials::{TrialRecord, write_atomically};
use pmcts_eval::{GroundTruth, Metric, Metrics};
use pmcts_sim::SimError;
use pmcts_sim::config::{GpConfig, MissionConfig};
use pmcts_sim::online::{Hyperparameters, exact_gp, refit};
use pmcts_sim::record::{MissionOutcome, Sample};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The file of re-scored metrics in an experiment directory.
pub const RESCORED_FILE: &str = "rescored.csv";

/// The file of the common hyperparameters, one row per seed, in an experiment directory.
pub const COMMON_HYPERPARAMETERS_FILE: &str = "common_hyperparameters.csv";

/// The header of `common_hyperparameters.csv`.
pub const COMMON_HYPERPARAMETERS_HEADER: &str =
    "seed,signal_variance,length_scale,noise_variance,fit";

/// Trials with more samples than this are not re-scored (an exact GP per metric point costs
/// `O(n^3)`); it is the default exact/sparse threshold of a mission (`gp.sparse_above`).
pub const MAX_RESCORED_SAMPLES: usize = 2000;

/// Mixed into the world seed to seed the common fit's random restarts:
/// `ChaCha8Rng::seed_from_u64(world_seed ^ RESCORE_SEED_SALT)`. It is the FNV-1a hash of
/// `"rescore"`, so the stream is none of a mission's.
pub const RESCORE_SEED_SALT: u64 = 0x2bf4_6b93_f502_1f62;

/// The hyperparameters one seed's planners are re-scored with.
#[derive(Clone, Debug, PartialEq)]
pub struct CommonFit {
    /// The seed index.
    pub seed_index: u64,
    /// The hyperparameters used: the fit's, or the initial ones when it failed.
    pub hyperparameters: Hyperparameters,
    /// Why the fit failed (`None`: it succeeded).
    pub failure: Option<String>,
    /// Samples in the union the fit was given (the refit searches on at most
    /// `refit_max_samples` of them).
    pub union_samples: usize,
}

/// The re-scored metrics of one metric point of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct RescoredPoint {
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// Samples the map was built from (the decision's sample count).
    pub samples: usize,
    /// The map's metrics.
    pub metrics: Metrics,
}

/// A trial that was not re-scored, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedTrial {
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// Why.
    pub reason: String,
}

/// The re-scoring of an experiment's trials.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rescoring {
    /// One fit per seed, by seed index.
    pub fits: Vec<CommonFit>,
    /// The metric points, ordered by planner (as the trials were given), seed index and samples.
    pub points: Vec<RescoredPoint>,
    /// Trials not re-scored, in the same order.
    pub skipped: Vec<SkippedTrial>,
}

impl Rescoring {
    /// The re-scored `metric` of the last metric point of `planner` on `seed_index`.
    #[must_use]
    pub fn final_value(&self, planner: &str, seed_index: u64, metric: Metric) -> Option<f64> {
        final_value(&self.points, planner, seed_index, metric)
    }

    /// `rescored.csv`.
    #[must_use]
    pub fn rescored_csv(&self) -> String {
        let mut text = String::with_capacity(128 * (self.points.len() + 1));
        text.push_str(RESCORED_HEADER);
        text.push('\n');
        for point in &self.points {
            write_metric_row(
                &mut text,
                &point.planner,
                point.seed_index,
                point.samples,
                Metric::ALL.map(|metric| point.metrics.get(metric)),
            );
        }
        text
    }

    /// `common_hyperparameters.csv`; a failure message is quoted as a CSV field.
    #[must_use]
    pub fn hyperparameters_csv(&self) -> String {
        let mut text = String::from(COMMON_HYPERPARAMETERS_HEADER);
        text.push('\n');
        for fit in &self.fits {
            let status = fit.failure.as_deref().map_or_else(
                || "ok".to_owned(),
                |failure| format!("\"{}\"", failure.replace('"', "\"\"")),
            );
            let h = fit.hyperparameters;
            let _ = writeln!(
                text,
                "{},{},{},{},{status}",
                fit.seed_index, h.signal_variance, h.length_scale, h.noise_variance
            );
        }
        text
    }

    /// Writes `rescored.csv` and `common_hyperparameters.csv` into `experiment_dir`.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] naming the file.
    pub fn write(&self, experiment_dir: &Path) -> Result<Vec<PathBuf>, ExperimentError> {
        let mut written = Vec::with_capacity(2);
        for (name, text) in [
            (RESCORED_FILE, self.rescored_csv()),
            (COMMON_HYPERPARAMETERS_FILE, self.hyperparameters_csv()),
        ] {
            let path = experiment_dir.join(name);
            write_atomically(&path, text.as_bytes())?;
            written.push(path);
        }
        Ok(written)
    }
}

/// The re-scored `metric` of the last of `points` (in metric-point order) of `planner` on
/// `seed_index`: the final map's.
#[must_use]
pub fn final_value(
    points: &[RescoredPoint],
    planner: &str,
    seed_index: u64,
    metric: Metric,
) -> Option<f64> {
    points
        .iter()
        .rfind(|point| point.planner == planner && point.seed_index == seed_index)
        .map(|point| point.metrics.get(metric))
}

/// Reads the metric points of a `rescored.csv` written by [`Rescoring::write`].
///
/// # Errors
/// [`ExperimentError::MissingResults`] naming the file when it is missing (the experiment was
/// run without `rescore = true`, or before it existed), has another header or a malformed row.
pub fn read_points(path: &Path) -> Result<Vec<RescoredPoint>, ExperimentError> {
    let missing = |message: String| ExperimentError::MissingResults {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|error| {
        missing(format!(
            "cannot be read ({error}): run the experiment with `rescore = true` (a study always \
             re-scores; finished trials are not run again)"
        ))
    })?;
    let mut lines = text.lines();
    if lines.next() != Some(RESCORED_HEADER) {
        return Err(missing(format!(
            "does not start with the header `{RESCORED_HEADER}`"
        )));
    }
    lines
        .enumerate()
        .map(|(index, line)| {
            parse_point(line)
                .ok_or_else(|| missing(format!("line {} is malformed: {line}", index + 2)))
        })
        .collect()
}

/// One row of `rescored.csv`.
fn parse_point(line: &str) -> Option<RescoredPoint> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != 3 + Metric::ALL.len() {
        return None;
    }
    let mut values = [0.0; Metric::ALL.len()];
    for (value, field) in values.iter_mut().zip(&fields[3..]) {
        *value = field.parse().ok()?;
    }
    Some(RescoredPoint {
        planner: fields[0].to_owned(),
        seed_index: fields[1].parse().ok()?,
        samples: fields[2].parse().ok()?,
        metrics: Metrics {
            rmse: values[0],
            mae: values[1],
            hotspot_rmse: values[2],
            hotspot_mae: values[3],
            hotspot_fraction: values[4],
            peak_rmse: values[5],
            peak_mae: values[6],
            peak_fraction: values[7],
        },
    })
}

/// The GP configuration to re-score with, when the resolved experiment configuration `config`
/// (as the manifest stores it) asks for re-scoring (`experiment.rescore = true`); `None`
/// otherwise, also for a configuration written before the key existed.
///
/// # Errors
/// [`ExperimentError::Json`] if its `mission` table cannot be read as a mission configuration.
pub fn requested(config: &serde_json::Value) -> Result<Option<GpConfig>, ExperimentError> {
    let asked = config
        .get("experiment")
        .and_then(|experiment| experiment.get("rescore"))
        .and_then(serde_json::Value::as_bool)
        .unwrap_or(false);
    if !asked {
        return Ok(None);
    }
    let mission = config
        .get("mission")
        .cloned()
        .unwrap_or_else(|| serde_json::json!({}));
    let mission: MissionConfig =
        serde_json::from_value(mission).map_err(|source| ExperimentError::Json {
            path: PathBuf::from("<the manifest's mission configuration>"),
            source,
        })?;
    Ok(Some(mission.gp))
}

/// The mission's initial hyperparameters.
#[must_use]
pub fn initial_hyperparameters(config: &GpConfig) -> Hyperparameters {
    Hyperparameters {
        signal_variance: config.signal_variance,
        length_scale: config.length_scale,
        noise_variance: config.noise_variance,
    }
}

/// The common fit of one seed from its trials (every planner's, in any order; see the module
/// documentation).
#[must_use]
pub fn common_fit(
    config: &GpConfig,
    seed_index: u64,
    world_seed: u64,
    trials: &[&TrialRecord],
) -> CommonFit {
    let mut ordered: Vec<&TrialRecord> = trials.to_vec();
    ordered.sort_by(|a, b| a.spec.planner.cmp(&b.spec.planner));
    let union: Vec<Sample> = ordered
        .iter()
        .flat_map(|trial| trial.outcome.samples.iter().copied())
        .collect();
    let initial = initial_hyperparameters(config);
    let mut rng = ChaCha8Rng::seed_from_u64(world_seed ^ RESCORE_SEED_SALT);
    let (hyperparameters, failure) = match refit(config, initial, &union, &mut rng) {
        Ok(Ok(fitted)) => (fitted, None),
        Ok(Err(message)) => (initial, Some(message)),
        Err(error) => (
            initial,
            Some(format!("the model at the initial values failed: {error}")),
        ),
    };
    CommonFit {
        seed_index,
        hyperparameters,
        failure,
        union_samples: union.len(),
    }
}

/// The decisions of `outcome` that hold metrics (its metric points).
fn metric_points(outcome: &MissionOutcome) -> impl Iterator<Item = usize> + '_ {
    outcome
        .decisions
        .iter()
        .filter(|record| record.rmse.is_finite())
        .map(|record| record.samples)
}

/// The metrics of the map of the exact GP with `hyperparameters` on the first `samples` of
/// `outcome`'s samples, on its estimation grid.
///
/// # Errors
/// [`SimError::Model`] if the GP cannot be built or predict, [`SimError::Metrics`] if the map
/// cannot be scored (a non-finite estimate), each as [`ExperimentError::Sim`].
pub fn rescore_point(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    outcome: &MissionOutcome,
    truth: &GroundTruth,
    samples: usize,
) -> Result<Metrics, ExperimentError> {
    let taken = &outcome.samples[..samples.min(outcome.samples.len())];
    let gp = exact_gp(config, hyperparameters, taken)?;
    let grid = outcome.grid;
    let mut mean = vec![0.0; grid.len()];
    gp.predict_mean(&grid.centres(), &mut mean)
        .map_err(SimError::Model)?;
    let cells: Vec<usize> = taken
        .iter()
        .map(|sample| grid.cell_of(sample.x, sample.y))
        .collect();
    let metrics = if cells.is_empty() {
        truth.metrics_with_fractions(&mean, 0.0, 0.0)
    } else {
        truth.metrics(&mean, &cells)
    };
    Ok(metrics.map_err(SimError::Metrics)?)
}

/// Every metric point of `outcome` re-scored with `hyperparameters`: `(samples, metrics)` in
/// mission order (sequential; [`rescore`] spreads the points of many trials over threads).
///
/// # Errors
/// [`SimError::Metrics`] (as [`ExperimentError::Sim`]) for a ground truth that cannot be
/// scored, else as [`rescore_point`].
pub fn rescore_trial(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    outcome: &MissionOutcome,
) -> Result<Vec<(usize, Metrics)>, ExperimentError> {
    let truth = GroundTruth::new(&outcome.ground_truth).map_err(SimError::Metrics)?;
    metric_points(outcome)
        .map(|samples| {
            rescore_point(config, hyperparameters, outcome, &truth, samples)
                .map(|metrics| (samples, metrics))
        })
        .collect()
}

/// The common fit of every seed of `records`, in seed order (in parallel on the current rayon
/// pool).
fn fit_every_seed(config: &GpConfig, records: &[TrialRecord]) -> Vec<CommonFit> {
    let mut seeds: Vec<(u64, u64)> = records
        .iter()
        .map(|record| (record.spec.seed_index, record.spec.world_seed))
        .collect();
    seeds.sort_unstable();
    seeds.dedup();
    seeds
        .par_iter()
        .map(|&(seed_index, world_seed)| {
            let trials: Vec<&TrialRecord> = records
                .iter()
                .filter(|record| record.spec.seed_index == seed_index)
                .collect();
            common_fit(config, seed_index, world_seed, &trials)
        })
        .collect()
}

/// The ground truth `record` is scored against, or why it is not re-scored at all.
fn scoring_truth(record: &TrialRecord) -> Result<GroundTruth, String> {
    let samples = record.outcome.samples.len();
    if samples > MAX_RESCORED_SAMPLES {
        return Err(format!(
            "{samples} samples, over the {MAX_RESCORED_SAMPLES} up to which an exact GP per \
             metric point is re-scored"
        ));
    }
    GroundTruth::new(&record.outcome.ground_truth)
        .map_err(|error| format!("its ground truth cannot be scored: {error}"))
}

/// Re-scores `records` (an experiment's trials, in the order the rows should appear) under
/// common hyperparameters per seed; see the module documentation. The fits, and the maps (one
/// task per metric point, so that a few long trials do not leave threads idle), run in
/// parallel on the current rayon pool; the result does not depend on the thread count.
#[must_use]
pub fn rescore(config: &GpConfig, records: &[TrialRecord]) -> Rescoring {
    let fits = fit_every_seed(config, records);
    let hyperparameters_of = |seed_index: u64| {
        fits.iter()
            .find(|fit| fit.seed_index == seed_index)
            .map_or_else(
                || initial_hyperparameters(config),
                |fit| fit.hyperparameters,
            )
    };
    let truths: Vec<Result<GroundTruth, String>> = records.iter().map(scoring_truth).collect();
    let tasks: Vec<(usize, usize)> = (0..records.len())
        .filter(|&index| truths[index].is_ok())
        .flat_map(|index| metric_points(&records[index].outcome).map(move |n| (index, n)))
        .collect();
    let scored: Vec<Result<Metrics, ExperimentError>> = tasks
        .par_iter()
        .map(|&(index, samples)| {
            let (record, truth) = (&records[index], &truths[index]);
            let truth = truth
                .as_ref()
                .expect("tasks are made for scorable trials only");
            let hyperparameters = hyperparameters_of(record.spec.seed_index);
            rescore_point(config, hyperparameters, &record.outcome, truth, samples)
        })
        .collect();
    // A trial with a map that cannot be built is skipped whole, with its first failure.
    let mut reasons: Vec<Option<String>> = truths.into_iter().map(Result::err).collect();
    for (&(index, samples), result) in tasks.iter().zip(&scored) {
        if let (Err(error), None) = (result, &reasons[index]) {
            reasons[index] = Some(format!("the map at {samples} samples failed: {error}"));
        }
    }
    let points = tasks
        .iter()
        .zip(scored)
        .filter(|((index, _), _)| reasons[*index].is_none())
        .filter_map(|(&(index, samples), result)| {
            Some(RescoredPoint {
                planner: records[index].spec.planner.clone(),
                seed_index: records[index].spec.seed_index,
                samples,
                metrics: result.ok()?,
            })
        })
        .collect();
    let skipped = reasons
        .into_iter()
        .zip(records)
        .filter_map(|(reason, record)| {
            Some(SkippedTrial {
                planner: record.spec.planner.clone(),
                seed_index: record.spec.seed_index,
                reason: reason?,
            })
        })
        .collect();
    Rescoring {
        fits,
        points,
        skipped,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::fnv1a64;
    use crate::test_support::{synthetic_outcome, temporary_dir};
    use crate::trials::TrialSpec;
    use pmcts_sim::config::{PlannerConfig, WorldConfig};
    use pmcts_sim::{World, run_mission};

    fn trial(
        planner: &str,
        planner_index: usize,
        seed_index: u64,
        outcome: MissionOutcome,
    ) -> TrialRecord {
        TrialRecord {
            experiment: "rescore".to_owned(),
            config_hash: "h".to_owned(),
            spec: TrialSpec {
                trial_index: seed_index * 3 + planner_index as u64,
                planner_index,
                planner: planner.to_owned(),
                seed_index,
                world_seed: 1000 + seed_index,
                trial_seed: 7,
            },
            outcome,
        }
    }

    /// Three planners on two seeds of synthetic outcomes (40 samples each on a 6 x 6 grid).
    fn synthetic_trials() -> Vec<TrialRecord> {
        let mut trials = Vec::new();
        for (planner_index, planner) in ["information_mcts", "ucb_mcts", "pareto_mcts"]
            .iter()
            .enumerate()
        {
            for seed_index in 0..2 {
                let outcome = synthetic_outcome(planner, seed_index, 40, 10, 6);
                trials.push(trial(planner, planner_index, seed_index, outcome));
            }
        }
        trials
    }

    /// A quick refit: few restarts and iterations, and a search subset smaller than a union.
    fn quick_gp() -> GpConfig {
        GpConfig {
            length_scale: 2_000.0,
            refit_restarts: 1,
            refit_max_iterations: 15,
            refit_max_samples: 50,
            ..GpConfig::default()
        }
    }

    #[test]
    fn the_seed_salt_is_the_hash_of_its_name() {
        assert_eq!(RESCORE_SEED_SALT, fnv1a64(b"rescore"));
    }

    /// A mission that never refits keeps its initial hyperparameters, so its maps rebuilt
    /// with them from its own samples are its own maps: every metric of every metric point.
    #[test]
    fn a_mission_without_refits_is_rescored_to_its_own_metrics() {
        let mut mission = MissionConfig {
            sample_budget: 60,
            ..MissionConfig::default()
        };
        mission.search.iterations = 30;
        mission.gp.refit_every = 0;
        let world = World::build(&WorldConfig::default().validate().unwrap(), 3).unwrap();
        let planner = &PlannerConfig::paper_planners()[2];
        let outcome = run_mission(
            &mission.validate().unwrap(),
            &planner.validate().unwrap(),
            &world,
            11,
            None,
        )
        .unwrap();
        let own: Vec<&pmcts_sim::record::DecisionRecord> = outcome
            .decisions
            .iter()
            .filter(|record| record.rmse.is_finite())
            .collect();
        assert!(own.len() >= 3, "{} metric points", own.len());
        let rescored =
            rescore_trial(&mission.gp, initial_hyperparameters(&mission.gp), &outcome).unwrap();
        assert_eq!(rescored.len(), own.len());
        for ((samples, metrics), record) in rescored.iter().zip(&own) {
            assert_eq!(*samples, record.samples);
            for metric in Metric::ALL {
                let (found, expected) = (metrics.get(metric), record.metric(metric));
                assert!(
                    (found - expected).abs() <= 1e-9 * expected.abs().max(1e-3),
                    "{metric} at {samples} samples: re-scored {found}, own {expected}"
                );
            }
        }
        // Other hyperparameters give other maps: the comparison above can fail.
        let other = Hyperparameters {
            length_scale: 0.5 * mission.gp.length_scale,
            ..initial_hyperparameters(&mission.gp)
        };
        let shifted = rescore_trial(&mission.gp, other, &outcome).unwrap();
        let last = own.last().unwrap();
        assert!((shifted.last().unwrap().1.rmse - last.rmse).abs() > 1e-6);
    }

    #[test]
    fn the_union_fit_does_not_depend_on_the_planner_order() {
        let trials = synthetic_trials();
        let seed: Vec<&TrialRecord> = trials.iter().filter(|t| t.spec.seed_index == 1).collect();
        let gp = quick_gp();
        let forward = common_fit(&gp, 1, 1001, &seed);
        let backward = common_fit(&gp, 1, 1001, &[seed[2], seed[0], seed[1]]);
        assert_eq!(forward, backward);
        assert_eq!(forward.failure, None);
        assert_eq!(forward.union_samples, 120);
        // The refit itself does depend on the order of its samples (its search subset is
        // evenly spaced over them), so the fit above must order them itself.
        let reversed: Vec<Sample> = seed
            .iter()
            .rev()
            .flat_map(|t| t.outcome.samples.iter().copied())
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(1001 ^ RESCORE_SEED_SALT);
        let naive = refit(&gp, initial_hyperparameters(&gp), &reversed, &mut rng)
            .unwrap()
            .unwrap();
        assert_ne!(naive, forward.hyperparameters);
    }

    #[test]
    fn the_outputs_are_the_same_bytes_at_any_thread_count() {
        let trials = synthetic_trials();
        let gp = quick_gp();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let rescoring = pool.install(|| rescore(&gp, &trials));
            (rescoring.rescored_csv(), rescoring.hyperparameters_csv())
        };
        let (rescored, fits) = run(1);
        assert_eq!(run(4), (rescored.clone(), fits.clone()));
        let lines: Vec<&str> = rescored.lines().collect();
        assert_eq!(lines[0], RESCORED_HEADER);
        // 6 trials of 4 decisions, all metric points.
        assert_eq!(lines.len(), 1 + 6 * 4);
        assert!(
            lines[1].starts_with("information_mcts,0,10,"),
            "{}",
            lines[1]
        );
        assert_eq!(fits.lines().count(), 1 + 2);
        assert!(
            fits.lines().skip(1).all(|line| line.ends_with(",ok")),
            "{fits}"
        );
    }

    #[test]
    fn a_failed_fit_is_reported_and_the_initial_values_are_used() {
        let trials = synthetic_trials();
        // A search of no iterations fails; the maps are still built, at the initial values.
        let gp = GpConfig {
            refit_max_iterations: 0,
            ..quick_gp()
        };
        let rescoring = rescore(&gp, &trials);
        for fit in &rescoring.fits {
            assert_eq!(fit.hyperparameters, initial_hyperparameters(&gp));
            let failure = fit.failure.as_deref().unwrap();
            assert!(failure.contains("search failed"), "{failure}");
        }
        assert_eq!(rescoring.points.len(), 6 * 4);
        let csv = rescoring.hyperparameters_csv();
        let row = csv.lines().nth(1).unwrap();
        assert!(
            row.starts_with("0,0.1,2000,0.0025,\"the hyperparameter search failed"),
            "{row}"
        );
        assert!(!csv.contains(",ok"), "{csv}");

        // Initial values no model accepts: the fit fails, and so does every map, each named.
        let gp = GpConfig {
            signal_variance: -1.0,
            ..quick_gp()
        };
        let rescoring = rescore(&gp, &trials);
        assert!(rescoring.fits.iter().all(|fit| {
            fit.failure
                .as_deref()
                .is_some_and(|f| f.contains("initial values"))
        }));
        assert!(rescoring.points.is_empty());
        assert_eq!(rescoring.skipped.len(), 6);
        assert!(
            rescoring.skipped[0].reason.contains("at 10 samples"),
            "{:?}",
            rescoring.skipped[0]
        );
    }

    #[test]
    fn long_missions_are_skipped_with_the_reason() {
        let mut trials = synthetic_trials();
        trials.truncate(2);
        let long = synthetic_outcome("pareto_mcts", 0, MAX_RESCORED_SAMPLES + 1, 500, 6);
        trials.push(trial("pareto_mcts", 2, 0, long));
        let rescoring = rescore(&quick_gp(), &trials);
        assert_eq!(rescoring.skipped.len(), 1);
        let skipped = &rescoring.skipped[0];
        assert_eq!(
            (skipped.planner.as_str(), skipped.seed_index),
            ("pareto_mcts", 0)
        );
        assert!(
            skipped.reason.contains("2500 samples"),
            "{}",
            skipped.reason
        );
        assert!(
            rescoring
                .points
                .iter()
                .all(|point| point.planner != "pareto_mcts")
        );
        assert_eq!(rescoring.points.len(), 2 * 4);
    }

    #[test]
    fn rescored_csv_reads_back_to_the_same_points() {
        let trials = synthetic_trials();
        let mut rescoring = rescore(&quick_gp(), &trials);
        rescoring.points[1].metrics.peak_rmse = f64::NAN;
        let dir = temporary_dir("rescored-read");
        let written = rescoring.write(&dir).unwrap();
        assert_eq!(
            written,
            [
                dir.join(RESCORED_FILE),
                dir.join(COMMON_HYPERPARAMETERS_FILE)
            ]
        );
        let read = read_points(&dir.join(RESCORED_FILE)).unwrap();
        assert_eq!(read.len(), rescoring.points.len());
        assert!(read[1].metrics.peak_rmse.is_nan());
        assert_eq!(read[2], rescoring.points[2]);
        let last = rescoring.points.last().unwrap();
        assert_eq!(
            final_value(&read, &last.planner, last.seed_index, Metric::PeakFraction),
            Some(last.metrics.peak_fraction)
        );
        std::fs::write(dir.join(RESCORED_FILE), "planner,seed\n").unwrap();
        let error = read_points(&dir.join(RESCORED_FILE)).unwrap_err();
        assert!(error.to_string().contains("header"), "{error}");
        let error = read_points(&dir.join("missing.csv")).unwrap_err();
        assert!(error.to_string().contains("rescore = true"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn only_a_configuration_that_asks_is_rescored() {
        let asked = serde_json::json!({
            "experiment": { "rescore": true },
            "mission": { "gp": { "length_scale": 750.0 } }
        });
        assert_eq!(requested(&asked).unwrap().unwrap().length_scale, 750.0);
        for config in [
            serde_json::json!({ "experiment": { "rescore": false } }),
            serde_json::json!({ "experiment": {} }),
            serde_json::Value::Null,
        ] {
            assert_eq!(requested(&config).unwrap(), None);
        }
        let bad = serde_json::json!({ "experiment": { "rescore": true }, "mission": { "gp": 3 } });
        assert!(requested(&bad).is_err());
    }
}
