//! Team experiments: teams of robots ([`pmcts_sim::team`]) under several team sizes and kinds
//! of communication, on several worlds, every planner on every seed.
//!
//! A team experiment is a TOML file with `[[worlds]]` and `[[conditions]]` tables (see
//! `experiments/team.toml`): the worlds (each with the start poses of its robots, robot `i`
//! starting at `starts[i]`), the mission (its `sample_budget` is the whole team's), the
//! planners, and the conditions (team size, what is shared, delay, loss, the plans' effect on
//! hotspots, and the condition each is compared against). Its trials are every world x seed x
//! condition x planner; every condition and planner of one world and seed share the world and
//! the trial seed, so they pair.
//!
//! Output layout of `<out>/<name>/`:
//!
//! | file | what |
//! |---|---|
//! | `trials/<world>/<condition>/<planner>-seed<k>.json` | one finished trial: its identity, the configuration hash, each robot's outcome and the team's map at every metric point, behind a checksum |
//! | `summary.csv` | per trial: final RMSE, hotspot RMSE and fraction, mission time, mean overlap, messages received and lost |
//! | `curves.csv` | per trial and metric point: team samples, time, RMSE, hotspot RMSE |
//! | `comparisons.csv` | paired differences of each condition against its baseline, and of the planners, per world |
//! | `figures/*.png` | the paths of the figure seed on the ground truth (one colour per robot), and mean RMSE against samples and against time |
//! | `report.md` | the predictions as registered, the tables and the figures |
//! | `manifest.json` | git revision and dirty flag, configuration and its hash, host, start, wall time (`manifest-shard-<i>-of-<n>.json` for a shard) |
//!
//! A run skips the trials already stored (checked against the configuration hash and their
//! checksums), runs the rest on `jobs` threads, and writes the tables, figures and report once
//! every trial is in; `--shard i/n` runs trials `i, i + n, ...` only (shards share one directory).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use pmcts_sim::config::{MissionConfig, PlannerConfig, StartPose, WorldConfig};
use pmcts_sim::team::{CommunicationConfig, TeamConfig, TeamOutcome, TeamRobot, run_team_mission};
use pmcts_sim::{SimError, World};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::ExperimentError;
use crate::figures::backend::{draw_png, font};
use crate::figures::colours::{field_colour, planner_colour};
use crate::figures::paths::field_chart;
use crate::manifest::{self, Host, MANIFEST_FILE, Manifest, fnv1a64};
use crate::runner::Shard;
use crate::seeding::{trial_seed, world_seed};
use crate::stats::{PairedComparison, Spread};
use crate::trials::write_atomically;

/// Layout version of a team trial file.
const TEAM_TRIAL_FORMAT: u32 = 1;

/// A team experiment file (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamExperimentConfig {
    /// Name, seeds and the rest of the run.
    pub experiment: TeamSettings,
    /// The robot, GP, search and the team's total sample budget.
    #[serde(default)]
    pub mission: MissionConfig,
    /// The worlds.
    pub worlds: Vec<TeamWorld>,
    /// The planners every robot of a team runs (one planner per team).
    pub planners: Vec<PlannerConfig>,
    /// The conditions.
    pub conditions: Vec<TeamCondition>,
    /// What `--quick` changes.
    #[serde(default)]
    pub quick: QuickTeam,
}

/// The `[experiment]` table of a team experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamSettings {
    /// The output directory's name.
    pub name: String,
    /// A sentence or two for the report.
    #[serde(default)]
    pub description: String,
    /// Seeds (indices `0..seeds`).
    pub seeds: u64,
    /// What every world and trial seed derives from.
    pub base_seed: u64,
    /// The seed index whose paths are drawn.
    #[serde(default)]
    pub figure_seed: u64,
    /// The predictions, as registered before any run (copied into the report).
    #[serde(default)]
    pub predictions: String,
}

/// One world of a team experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamWorld {
    /// Its label in file names and tables.
    pub name: String,
    /// The world.
    pub world: WorldConfig,
    /// Robot `i` starts at `starts[i]`; as many as the largest team.
    pub starts: Vec<StartPose>,
}

/// One condition of a team experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamCondition {
    /// Its label in file names and tables.
    pub name: String,
    /// Robots in the team.
    pub robots: usize,
    /// The link.
    #[serde(default)]
    pub communication: CommunicationConfig,
    /// Plan lifetime and the plans' effect on hotspots.
    #[serde(default)]
    pub planning: pmcts_sim::online::TeamSettings,
    /// The conditions this one is compared against, seed by seed.
    #[serde(default)]
    pub baselines: Vec<String>,
    /// The planners it runs (their labels; empty: every planner of the experiment).
    #[serde(default)]
    pub planners: Vec<String>,
}

impl TeamCondition {
    /// Whether it runs the planner labelled `label`.
    fn runs(&self, label: &str) -> bool {
        self.planners.is_empty() || self.planners.iter().any(|p| p == label)
    }
}

/// The `[quick]` table: a smoke run's seeds, total budget and search iterations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuickTeam {
    /// Seeds of a quick run.
    pub seeds: u64,
    /// The team's total sample budget.
    pub sample_budget: usize,
    /// Search iterations per decision.
    pub iterations: usize,
}

impl Default for QuickTeam {
    fn default() -> Self {
        QuickTeam {
            seeds: 2,
            sample_budget: 60,
            iterations: 100,
        }
    }
}

impl TeamExperimentConfig {
    /// Whether `text` is a team experiment (it has `[[worlds]]` and `[[conditions]]`).
    #[must_use]
    pub fn is_team(text: &str) -> bool {
        toml::from_str::<toml::Table>(text)
            .is_ok_and(|table| table.contains_key("worlds") && table.contains_key("conditions"))
    }

    /// Parses and checks a team experiment; `origin` names it in errors. With `quick`, the
    /// `[quick]` table's seeds, budget and iterations replace the file's.
    ///
    /// # Errors
    /// [`ExperimentError::ConfigSyntax`] for bad TOML or unknown keys;
    /// [`ExperimentError::ConfigValue`] naming the key of a value out of range (no world,
    /// planner or condition, a name used twice or unfit for a file name, a team larger than a
    /// world's starts, a baseline that is not a condition), and the simulator's own errors for
    /// a world, mission or planner it refuses.
    pub fn from_toml(text: &str, origin: &str, quick: bool) -> Result<Self, ExperimentError> {
        let mut config: TeamExperimentConfig =
            toml::from_str(text).map_err(|error| ExperimentError::ConfigSyntax {
                origin: origin.to_owned(),
                message: error.to_string(),
            })?;
        if quick {
            config.experiment.seeds = config.quick.seeds;
            config.mission.sample_budget = config.quick.sample_budget;
            config.mission.search.iterations = config.quick.iterations;
        }
        config.check(origin)?;
        Ok(config)
    }

    fn check(&self, origin: &str) -> Result<(), ExperimentError> {
        let value =
            |key: &str, message: String| ExperimentError::config_value(origin, key, message);
        if self.experiment.seeds == 0 {
            return Err(value(
                "experiment.seeds",
                "must be at least 1, got 0".into(),
            ));
        }
        for (key, names) in [
            (
                "worlds",
                self.worlds
                    .iter()
                    .map(|w| w.name.as_str())
                    .collect::<Vec<_>>(),
            ),
            (
                "conditions",
                self.conditions.iter().map(|c| c.name.as_str()).collect(),
            ),
        ] {
            if names.is_empty() {
                return Err(value(key, "must hold at least one entry".into()));
            }
            for (index, name) in names.iter().enumerate() {
                let fits = !name.is_empty()
                    && name
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
                if !fits || names[..index].contains(name) {
                    return Err(value(
                        &format!("{key}[{index}].name"),
                        format!("must be unique and of letters, digits, - and _, got {name:?}"),
                    ));
                }
            }
        }
        if self.planners.is_empty() {
            return Err(value("planners", "must hold at least one planner".into()));
        }
        self.mission.validate_at("mission")?;
        for (index, planner) in self.planners.iter().enumerate() {
            planner.validate_at(&format!("planners[{index}]"))?;
        }
        let largest = self.conditions.iter().map(|c| c.robots).max().unwrap_or(0);
        for (index, world) in self.worlds.iter().enumerate() {
            world.world.validate_at(&format!("worlds[{index}].world"))?;
            if world.starts.len() < largest {
                return Err(value(
                    &format!("worlds[{index}].starts"),
                    format!(
                        "needs a start per robot of the largest team ({largest}), got {}",
                        world.starts.len()
                    ),
                ));
            }
        }
        for (index, condition) in self.conditions.iter().enumerate() {
            self.check_condition(index, condition, origin)?;
        }
        Ok(())
    }

    /// Checks condition number `index` against the rest of the experiment.
    fn check_condition(
        &self,
        index: usize,
        condition: &TeamCondition,
        origin: &str,
    ) -> Result<(), ExperimentError> {
        let value =
            |key: &str, message: String| ExperimentError::config_value(origin, key, message);
        if condition.robots == 0 {
            return Err(value(
                &format!("conditions[{index}].robots"),
                "must be at least 1, got 0".into(),
            ));
        }
        if condition.robots > self.mission.sample_budget {
            return Err(value(
                &format!("conditions[{index}].robots"),
                format!(
                    "{} robots cannot split {} samples",
                    condition.robots, self.mission.sample_budget
                ),
            ));
        }
        if let Some(baseline) = condition
            .baselines
            .iter()
            .find(|b| !self.conditions.iter().any(|c| &c.name == *b))
        {
            return Err(value(
                &format!("conditions[{index}].baselines"),
                format!("names no condition: {baseline:?}"),
            ));
        }
        let labels: Vec<&str> = self.planners.iter().map(PlannerConfig::label).collect();
        if let Some(planner) = condition
            .planners
            .iter()
            .find(|p| !labels.contains(&p.as_str()))
        {
            return Err(value(
                &format!("conditions[{index}].planners"),
                format!("names no planner of the experiment: {planner:?}"),
            ));
        }
        let loss = condition.communication.loss;
        if !(0.0..=1.0).contains(&loss) {
            return Err(value(
                &format!("conditions[{index}].communication.loss"),
                format!("must be a probability in [0, 1], got {loss}"),
            ));
        }
        Ok(())
    }

    /// A hash of everything that determines a trial's result.
    ///
    /// # Errors
    /// [`ExperimentError::Json`] if the configuration cannot be serialised.
    pub fn config_hash(&self) -> Result<String, ExperimentError> {
        let relevant = (
            &self.experiment.base_seed,
            &self.mission,
            &self.worlds,
            &self.planners,
            &self.conditions,
        );
        let text = serde_json::to_string(&relevant).map_err(|source| ExperimentError::Json {
            path: PathBuf::from("<configuration>"),
            source,
        })?;
        Ok(format!("{:016x}", fnv1a64(text.as_bytes())))
    }

    /// Every trial, in trial order.
    #[must_use]
    pub fn trials(&self) -> Vec<TeamTrialSpec> {
        let mut trials = Vec::new();
        for (world, w) in self.worlds.iter().enumerate() {
            for seed_index in 0..self.experiment.seeds {
                let pair = world as u64 * self.experiment.seeds + seed_index;
                for condition in &self.conditions {
                    for planner in self.planners.iter().filter(|p| condition.runs(p.label())) {
                        trials.push(TeamTrialSpec {
                            trial_index: trials.len() as u64,
                            world: w.name.clone(),
                            condition: condition.name.clone(),
                            planner: planner.label().to_owned(),
                            seed_index,
                            world_seed: world_seed(self.experiment.base_seed, seed_index),
                            trial_seed: trial_seed(self.experiment.base_seed, pair),
                        });
                    }
                }
            }
        }
        trials
    }
}

/// One trial of a team experiment.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamTrialSpec {
    /// Its index in trial order.
    pub trial_index: u64,
    /// The world's name.
    pub world: String,
    /// The condition's name.
    pub condition: String,
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// The world's seed (shared by every trial of the world and seed index).
    pub world_seed: u64,
    /// The trial's seed (shared likewise, so that the trials pair).
    pub trial_seed: u64,
}

impl TeamTrialSpec {
    /// Its file under the experiment directory.
    #[must_use]
    pub fn path(&self, dir: &Path) -> PathBuf {
        dir.join("trials")
            .join(&self.world)
            .join(&self.condition)
            .join(format!("{}-seed{}.json", self.planner, self.seed_index))
    }
}

/// A robot's outcome as stored (its path only for the figure seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoredRobot {
    /// Its identity.
    pub id: u32,
    /// Samples it took.
    pub samples: usize,
    /// Arc length driven (metres).
    pub distance: f64,
    /// Decisions it made.
    pub decisions: usize,
    /// How it ended (`budget_spent`, `stuck`, `decision_cap`).
    pub end: String,
    /// Messages it received, and lost on the way to it.
    pub received: usize,
    /// See `received`.
    pub lost: usize,
    /// Fraction of its samples in a planning cell a teammate also sampled.
    pub overlap: f64,
    /// Its path, `[x, y]` every half sampling interval (figure seed only, else empty).
    pub path: Vec<[f64; 2]>,
}

/// The team's map at one metric point, as stored (`None` for an undefined metric).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoredRecord {
    /// Team samples so far.
    pub samples: usize,
    /// When the last of them was taken (metres driven).
    pub time: f64,
    /// RMSE of the team's map.
    pub rmse: Option<f64>,
    /// Its RMSE over the hotspot cells.
    pub hotspot_rmse: Option<f64>,
    /// Fraction of the team's samples in hotspot cells.
    pub hotspot_fraction: Option<f64>,
}

/// A finished team trial as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamTrialRecord {
    /// The layout version of team trial files (1).
    pub format: u32,
    /// The experiment's name.
    pub experiment: String,
    /// The configuration hash.
    pub config_hash: String,
    /// The trial.
    pub spec: TeamTrialSpec,
    /// Per robot.
    pub robots: Vec<StoredRobot>,
    /// The team's map at every metric point.
    pub records: Vec<StoredRecord>,
    /// FNV-1a of the record's JSON without it (empty while computed).
    pub checksum: String,
}

fn finite(value: f64) -> Option<f64> {
    value.is_finite().then_some(value)
}

impl TeamTrialRecord {
    fn new(
        config: &TeamExperimentConfig,
        hash: &str,
        spec: &TeamTrialSpec,
        outcome: &TeamOutcome,
    ) -> TeamTrialRecord {
        let keep_path = spec.seed_index == config.experiment.figure_seed;
        let robots = outcome
            .robots
            .iter()
            .map(|robot| StoredRobot {
                id: robot.id,
                samples: robot.samples.len(),
                distance: robot.distance,
                decisions: robot.decisions,
                end: robot.end.label().to_owned(),
                received: robot.received,
                lost: robot.lost,
                overlap: robot.overlap,
                path: if keep_path {
                    robot.path.iter().map(|p| [p[0], p[1]]).collect()
                } else {
                    Vec::new()
                },
            })
            .collect();
        let records = outcome
            .records
            .iter()
            .map(|record| StoredRecord {
                samples: record.metrics.samples,
                time: record.time,
                rmse: finite(record.metrics.rmse),
                hotspot_rmse: finite(record.metrics.hotspot_rmse),
                hotspot_fraction: finite(record.metrics.hotspot_fraction),
            })
            .collect();
        TeamTrialRecord {
            format: TEAM_TRIAL_FORMAT,
            experiment: config.experiment.name.clone(),
            config_hash: hash.to_owned(),
            spec: spec.clone(),
            robots,
            records,
            checksum: String::new(),
        }
    }

    fn computed_checksum(&self) -> String {
        let mut unsealed = self.clone();
        unsealed.checksum.clear();
        let text = serde_json::to_string(&unsealed).unwrap_or_default();
        format!("{:016x}", fnv1a64(text.as_bytes()))
    }

    fn write(mut self, path: &Path) -> Result<TeamTrialRecord, ExperimentError> {
        self.checksum = self.computed_checksum();
        let mut bytes =
            serde_json::to_vec_pretty(&self).map_err(|source| ExperimentError::Json {
                path: path.to_owned(),
                source,
            })?;
        bytes.push(b'\n');
        write_atomically(path, &bytes)?;
        Ok(self)
    }

    /// Reads a stored trial and checks its format and checksum.
    ///
    /// # Errors
    /// [`ExperimentError::Io`], [`ExperimentError::Json`], [`ExperimentError::TrialFormat`] or
    /// [`ExperimentError::TrialChecksum`], naming the file.
    pub fn read(path: &Path) -> Result<TeamTrialRecord, ExperimentError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ExperimentError::io(path, source))?;
        let record: TeamTrialRecord =
            serde_json::from_str(&text).map_err(|source| ExperimentError::Json {
                path: path.to_owned(),
                source,
            })?;
        if record.format != TEAM_TRIAL_FORMAT {
            return Err(ExperimentError::TrialFormat {
                path: path.to_owned(),
                found: record.format,
                expected: TEAM_TRIAL_FORMAT,
            });
        }
        let computed = record.computed_checksum();
        if computed != record.checksum {
            return Err(ExperimentError::TrialChecksum {
                path: path.to_owned(),
                found: record.checksum.clone(),
                computed,
            });
        }
        Ok(record)
    }

    /// The final record.
    fn last(&self) -> Option<&StoredRecord> {
        self.records.last()
    }

    fn mean_overlap(&self) -> f64 {
        self.robots.iter().map(|r| r.overlap).sum::<f64>() / self.robots.len().max(1) as f64
    }

    /// The mission's time: the longest distance a robot drove.
    fn mission_time(&self) -> f64 {
        self.robots.iter().map(|r| r.distance).fold(0.0, f64::max)
    }
}

/// What a team run did.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamRunSummary {
    /// `<out>/<name>`.
    pub experiment_dir: PathBuf,
    /// Trials run now.
    pub trials_run: usize,
    /// Trials found stored.
    pub trials_skipped: usize,
    /// Tables, figures and report written (none for a shard, or while trials are missing),
    /// and the manifest (a shard's own).
    pub outputs: Vec<PathBuf>,
}

/// Runs a team experiment (see the [module docs](self)) into `out_dir/<name>/` on `jobs`
/// threads (`None`: one per core), only `shard`'s trials if given; relative field paths are
/// taken from `root` (and stay relative in the configuration hash, so results move between
/// machines).
///
/// # Errors
/// A stored trial of another configuration ([`ExperimentError::ConfigMismatch`]) or a damaged
/// one, before any trial runs; failed trials ([`ExperimentError::Trials`], after the others
/// ran and were stored); I/O errors naming the file.
pub fn run_team_experiment(
    config: &TeamExperimentConfig,
    root: &Path,
    out_dir: &Path,
    jobs: Option<usize>,
    shard: Option<Shard>,
) -> Result<TeamRunSummary, ExperimentError> {
    let dir = out_dir.join(&config.experiment.name);
    let hash = config.config_hash()?;
    // Asked before any trial runs: a run can take hours, and the tree can move meanwhile.
    let started = std::time::Instant::now();
    let start = RunStart::now(root);
    let (mut stored, pending) = stored_and_pending(config, &hash, &dir, shard)?;
    std::fs::create_dir_all(&dir).map_err(|source| ExperimentError::io(&dir, source))?;
    let (threads, pool) = thread_pool(jobs)?;
    let results: Vec<Result<TeamTrialRecord, ExperimentError>> = pool.install(|| {
        pending
            .par_iter()
            .map(|spec| run_trial(config, &hash, spec, root, &dir))
            .collect()
    });
    let trials_run = pending.len();
    let mut failures = Vec::new();
    for result in results {
        match result {
            Ok(record) => stored.push(record),
            Err(error) => failures.push(error),
        }
    }
    if !failures.is_empty() {
        return Err(ExperimentError::Trials { failures });
    }
    stored.sort_by_key(|record| record.spec.trial_index);
    let complete = shard.is_none() && stored.len() == config.trials().len();
    let mut outputs = if complete {
        pool.install(|| write_team_outputs(config, root, &dir, &stored))?
    } else {
        Vec::new()
    };
    let manifest = Manifest {
        trials_run,
        trials_skipped: stored.len() - trials_run,
        jobs: threads,
        wall_time_seconds: started.elapsed().as_secs_f64(),
        ..start.manifest(config, &hash, shard, &dir)?
    };
    let path = dir.join(match shard {
        Some(shard) => manifest::shard_manifest_file(shard.index, shard.count),
        None => MANIFEST_FILE.to_owned(),
    });
    write_atomically(&path, &manifest.to_json(&path)?)?;
    outputs.push(path);
    Ok(TeamRunSummary {
        experiment_dir: dir,
        trials_run,
        trials_skipped: stored.len() - trials_run,
        outputs,
    })
}

/// When and from which revision a run started.
struct RunStart {
    started_at: String,
    git_revision: String,
    git_dirty: Option<bool>,
}

impl RunStart {
    fn now(root: &Path) -> RunStart {
        let (git_revision, git_dirty) = manifest::git_revision(root);
        RunStart {
            started_at: manifest::utc_timestamp(manifest::unix_seconds_now()),
            git_revision,
            git_dirty,
        }
    }

    /// The run's manifest, its counts and wall time still 0.
    fn manifest(
        self,
        config: &TeamExperimentConfig,
        hash: &str,
        shard: Option<Shard>,
        dir: &Path,
    ) -> Result<Manifest, ExperimentError> {
        Ok(Manifest {
            format: manifest::MANIFEST_FORMAT,
            experiment: config.experiment.name.clone(),
            crate_version: env!("CARGO_PKG_VERSION").to_owned(),
            git_revision: self.git_revision,
            git_dirty: self.git_dirty,
            config_hash: hash.to_owned(),
            config: serde_json::to_value(config).map_err(|source| ExperimentError::Json {
                path: dir.join(MANIFEST_FILE),
                source,
            })?,
            planners: config
                .planners
                .iter()
                .map(|p| p.label().to_owned())
                .collect(),
            seeds: (0..config.experiment.seeds).collect(),
            summary_samples: Vec::new(),
            figure_seed: config.experiment.figure_seed,
            shard: shard.map(|shard| shard.to_string()),
            merged_from: Vec::new(),
            trials_run: 0,
            trials_skipped: 0,
            jobs: 0,
            host: Host::current(),
            started_at: self.started_at,
            wall_time_seconds: 0.0,
        })
    }
}

/// The trials of `shard` (all without one) already stored under `dir`, checked against the
/// configuration hash and their checksums, and those still to run.
fn stored_and_pending(
    config: &TeamExperimentConfig,
    hash: &str,
    dir: &Path,
    shard: Option<Shard>,
) -> Result<(Vec<TeamTrialRecord>, Vec<TeamTrialSpec>), ExperimentError> {
    let mut stored = Vec::new();
    let mut pending = Vec::new();
    for spec in config.trials() {
        if shard.is_some_and(|shard| !shard.contains(spec.trial_index)) {
            continue;
        }
        let path = spec.path(dir);
        if path.exists() {
            let record = TeamTrialRecord::read(&path)?;
            if record.config_hash != hash {
                return Err(ExperimentError::ConfigMismatch {
                    path,
                    stored: record.config_hash,
                    expected: hash.to_owned(),
                });
            }
            stored.push(record);
        } else {
            pending.push(spec);
        }
    }
    Ok((stored, pending))
}

/// The worker threads of `jobs` (`None`: one per core) and their pool.
fn thread_pool(jobs: Option<usize>) -> Result<(usize, rayon::ThreadPool), ExperimentError> {
    let threads = match jobs {
        Some(0) => {
            return Err(ExperimentError::Option {
                option: "--jobs".into(),
                message: "must be at least 1".into(),
            });
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|error| ExperimentError::ThreadPool {
            message: error.to_string(),
        })?;
    Ok((threads, pool))
}

/// The team of `condition` on `world`: its first `robots` starts, identities `0..robots`.
fn team_of(world: &TeamWorld, condition: &TeamCondition) -> TeamConfig {
    TeamConfig {
        robots: world.starts[..condition.robots]
            .iter()
            .enumerate()
            .map(|(id, &start)| TeamRobot {
                id: id as u32,
                start,
            })
            .collect(),
        communication: condition.communication,
        planning: condition.planning,
        min_separation: None,
    }
}

/// The world `world` of seed `seed`, its field paths taken from `root`.
fn build_world(world: &TeamWorld, root: &Path, seed: u64) -> Result<World, SimError> {
    let mut config = world.world.clone();
    config.field.resolve_paths(root);
    World::build(&config.validate()?, seed)
}

fn run_trial(
    config: &TeamExperimentConfig,
    hash: &str,
    spec: &TeamTrialSpec,
    root: &Path,
    dir: &Path,
) -> Result<TeamTrialRecord, ExperimentError> {
    let fail = |source: SimError| ExperimentError::Mission {
        trial: format!(
            "{}/{}/{}-seed{}",
            spec.world, spec.condition, spec.planner, spec.seed_index
        ),
        source: Box::new(source),
    };
    let world_config = config
        .worlds
        .iter()
        .find(|w| w.name == spec.world)
        .expect("a trial's world is one of the configuration's");
    let condition = config
        .conditions
        .iter()
        .find(|c| c.name == spec.condition)
        .expect("a trial's condition is one of the configuration's");
    let planner = config
        .planners
        .iter()
        .find(|p| p.label() == spec.planner)
        .expect("a trial's planner is one of the configuration's");
    let world = build_world(world_config, root, spec.world_seed).map_err(fail)?;
    let outcome = run_team_mission(
        &config.mission.validate().map_err(fail)?,
        &team_of(world_config, condition),
        &planner.validate().map_err(fail)?,
        &world,
        spec.trial_seed,
    )
    .map_err(fail)?;
    TeamTrialRecord::new(config, hash, spec, &outcome).write(&spec.path(dir))
}

/// One metric of a stored record.
type MetricOf = fn(&StoredRecord) -> Option<f64>;

/// A mean curve: `(x, RMSE)` points.
type Curve = Vec<(f64, f64)>;

/// A trial's final value of `metric` (NaN if undefined).
fn final_value(record: &TeamTrialRecord, metric: MetricOf) -> f64 {
    record.last().and_then(metric).unwrap_or(f64::NAN)
}

fn rmse(record: &StoredRecord) -> Option<f64> {
    record.rmse
}

fn hotspot_rmse(record: &StoredRecord) -> Option<f64> {
    record.hotspot_rmse
}

/// The trials of one world, condition and planner, indexed by seed.
fn cell<'a>(
    records: &'a [TeamTrialRecord],
    world: &str,
    condition: &str,
    planner: &str,
) -> Vec<&'a TeamTrialRecord> {
    let mut cell: Vec<&TeamTrialRecord> = records
        .iter()
        .filter(|r| {
            r.spec.world == world && r.spec.condition == condition && r.spec.planner == planner
        })
        .collect();
    cell.sort_by_key(|r| r.spec.seed_index);
    cell
}

/// Time for a trial's team to reach `target` RMSE, as a fraction of `reference` (the
/// baseline's mission time); infinite if it never does.
fn time_to_reach(record: &TeamTrialRecord, target: f64, reference: f64) -> f64 {
    record
        .records
        .iter()
        .find(|r| r.rmse.is_some_and(|rmse| rmse <= target))
        .map_or(f64::INFINITY, |r| r.time / reference)
}

fn write_team_outputs(
    config: &TeamExperimentConfig,
    root: &Path,
    dir: &Path,
    records: &[TeamTrialRecord],
) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut outputs = Vec::new();
    let mut summary = String::from(
        "world,condition,planner,robots,seed,samples,rmse,hotspot_rmse,hotspot_fraction,mission_time,mean_overlap,received,lost,stuck\n",
    );
    let mut curves = String::from("world,condition,planner,seed,samples,time,rmse,hotspot_rmse\n");
    let show = |v: Option<f64>| v.map_or_else(|| "NaN".to_owned(), |v| format!("{v}"));
    for r in records {
        let last = r.last();
        let _ = writeln!(
            summary,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.spec.world,
            r.spec.condition,
            r.spec.planner,
            r.robots.len(),
            r.spec.seed_index,
            last.map_or(0, |l| l.samples),
            show(last.and_then(|l| l.rmse)),
            show(last.and_then(|l| l.hotspot_rmse)),
            show(last.and_then(|l| l.hotspot_fraction)),
            r.mission_time(),
            r.mean_overlap(),
            r.robots.iter().map(|x| x.received).sum::<usize>(),
            r.robots.iter().map(|x| x.lost).sum::<usize>(),
            r.robots.iter().filter(|x| x.end == "stuck").count(),
        );
        for point in &r.records {
            let _ = writeln!(
                curves,
                "{},{},{},{},{},{},{},{}",
                r.spec.world,
                r.spec.condition,
                r.spec.planner,
                r.spec.seed_index,
                point.samples,
                point.time,
                show(point.rmse),
                show(point.hotspot_rmse)
            );
        }
    }
    for (name, text) in [("summary.csv", &summary), ("curves.csv", &curves)] {
        let path = dir.join(name);
        write_atomically(&path, text.as_bytes())?;
        outputs.push(path);
    }
    let (comparisons, report_tables) = comparison_tables(config, records);
    let path = dir.join("comparisons.csv");
    write_atomically(&path, comparisons.as_bytes())?;
    outputs.push(path);
    let figures = draw_figures(config, root, dir, records)?;
    let report = report(config, records, &report_tables, &figures, dir);
    let path = dir.join("report.md");
    write_atomically(&path, report.as_bytes())?;
    outputs.push(path);
    outputs.extend(figures);
    Ok(outputs)
}

/// `comparisons.csv` and the report's Markdown table of the same comparisons, built row by row.
struct ComparisonTables {
    csv: String,
    md: String,
}

impl ComparisonTables {
    fn new() -> ComparisonTables {
        ComparisonTables {
            csv: String::from(
                "world,planner,comparison,metric,pairs,mean_difference,ci95_low,ci95_high,t_p_value,b_less,b_greater\n",
            ),
            md: String::from(
                "| world | planner | comparison (b - a) | metric | mean difference [95% CI] | paired t p | b lower / pairs |\n|---|---|---|---|---|---|---|\n",
            ),
        }
    }

    /// The rows of `b - a` (trials indexed by seed) for the final RMSE and hotspot RMSE.
    fn compare(
        &mut self,
        world: &str,
        planner: &str,
        what: &str,
        a: &[&TeamTrialRecord],
        b: &[&TeamTrialRecord],
    ) {
        if a.is_empty() || b.is_empty() {
            return;
        }
        let metrics: [(&str, MetricOf); 2] = [("rmse", rmse), ("hotspot_rmse", hotspot_rmse)];
        for (metric, get) in metrics {
            let va: Vec<f64> = a.iter().map(|r| final_value(r, get)).collect();
            let vb: Vec<f64> = b.iter().map(|r| final_value(r, get)).collect();
            let c = PairedComparison::of(&va, &vb);
            let d = c.difference;
            let (low, high) = (d.mean - d.ci95_half_width, d.mean + d.ci95_half_width);
            let _ = writeln!(
                self.csv,
                "{world},{planner},{what},{metric},{},{},{low},{high},{},{},{}",
                c.pairs, d.mean, c.t_p_value, c.b_less, c.b_greater
            );
            let _ = writeln!(
                self.md,
                "| {world} | {planner} | {what} | {metric} | {:+.4} [{low:+.4}, {high:+.4}] | {:.3} | {} / {} |",
                d.mean, c.t_p_value, c.b_less, c.pairs
            );
        }
    }
}

/// `comparisons.csv` and the report's Markdown table of the same comparisons: every condition
/// against each of its baselines, and the planners against each other, per world.
fn comparison_tables(
    config: &TeamExperimentConfig,
    records: &[TeamTrialRecord],
) -> (String, String) {
    let mut tables = ComparisonTables::new();
    let labels: Vec<&str> = config.planners.iter().map(PlannerConfig::label).collect();
    for world in &config.worlds {
        let world = world.name.as_str();
        for condition in &config.conditions {
            for &planner in &labels {
                for baseline in &condition.baselines {
                    tables.compare(
                        world,
                        planner,
                        &format!("{} - {baseline}", condition.name),
                        &cell(records, world, baseline, planner),
                        &cell(records, world, &condition.name, planner),
                    );
                }
            }
            for pair in labels.windows(2) {
                tables.compare(
                    world,
                    "both",
                    &format!("{} - {} in {}", pair[1], pair[0], condition.name),
                    &cell(records, world, &condition.name, pair[0]),
                    &cell(records, world, &condition.name, pair[1]),
                );
            }
        }
    }
    (tables.csv, tables.md)
}

fn report(
    config: &TeamExperimentConfig,
    records: &[TeamTrialRecord],
    comparisons: &str,
    figures: &[PathBuf],
    dir: &Path,
) -> String {
    let mut md = format!(
        "# {}\n\n{}\n\n",
        config.experiment.name, config.experiment.description
    );
    let _ = writeln!(
        md,
        "{} seeds per world, condition and planner; {} samples for the whole team (split evenly); \
         {} search iterations per decision.\n",
        config.experiment.seeds, config.mission.sample_budget, config.mission.search.iterations
    );
    if !config.experiment.predictions.trim().is_empty() {
        let _ = writeln!(
            md,
            "## Predictions, as registered before the run\n\n{}\n",
            config.experiment.predictions.trim()
        );
    }
    md.push_str("## Final metrics of the team's map\n\nMean and 95% interval over seeds. Mission time is the longest distance a robot drove (metres); time to K = 1 is the time the team took to reach the single robot's final RMSE of the same seed, as a fraction of that robot's mission time (median over seeds; `never` when fewer than half reach it).\n\n");
    md.push_str("| world | condition | planner | robots | RMSE | hotspot RMSE | hotspot fraction | mission time | overlap | time to K = 1 | lost / sent | stuck |\n|---|---|---|---:|---|---|---|---:|---:|---:|---:|---:|\n");
    let single = config
        .conditions
        .iter()
        .find(|c| c.robots == 1)
        .map(|c| c.name.as_str());
    for world in &config.worlds {
        for condition in &config.conditions {
            for planner in config.planners.iter().map(PlannerConfig::label) {
                if let Some(row) = final_row(records, &world.name, condition, planner, single) {
                    md.push_str(&row);
                }
            }
        }
    }
    md.push_str("\n## Paired comparisons (final metrics, seed by seed)\n\n");
    md.push_str(comparisons);
    md.push_str("\n## Figures\n\n");
    for figure in figures {
        let name = figure
            .strip_prefix(dir)
            .unwrap_or(figure)
            .display()
            .to_string();
        let _ = writeln!(md, "![{name}]({name})\n");
    }
    md
}

/// The final-metrics row of one world, condition and planner (`None` when it did not run);
/// `single` names the one-robot condition the time to reach is measured against.
fn final_row(
    records: &[TeamTrialRecord],
    world: &str,
    condition: &TeamCondition,
    planner: &str,
    single: Option<&str>,
) -> Option<String> {
    let trials = cell(records, world, &condition.name, planner);
    if trials.is_empty() {
        return None;
    }
    let spread = |get: fn(&StoredRecord) -> Option<f64>| {
        let values: Vec<f64> = trials.iter().map(|r| final_value(r, get)).collect();
        let s = Spread::of(&values);
        format!("{:.4} ± {:.4}", s.mean, s.ci95_half_width)
    };
    let fraction = spread(|r| r.hotspot_fraction);
    let time = Spread::of(&trials.iter().map(|r| r.mission_time()).collect::<Vec<_>>()).mean;
    let overlap = Spread::of(&trials.iter().map(|r| r.mean_overlap()).collect::<Vec<_>>()).mean;
    let reach = single.map_or_else(String::new, |single| {
        let base = cell(records, world, single, planner);
        let mut ratios: Vec<f64> = trials
            .iter()
            .zip(&base)
            .map(|(r, b)| time_to_reach(r, final_value(b, rmse), b.mission_time()))
            .collect();
        ratios.sort_by(f64::total_cmp);
        match ratios.get(ratios.len() / 2) {
            Some(median) if median.is_finite() => format!("{median:.2}"),
            _ => "never".to_owned(),
        }
    });
    let lost: usize = trials.iter().flat_map(|r| &r.robots).map(|r| r.lost).sum();
    let received: usize = trials
        .iter()
        .flat_map(|r| &r.robots)
        .map(|r| r.received)
        .sum();
    let stuck = trials
        .iter()
        .flat_map(|r| &r.robots)
        .filter(|r| r.end == "stuck")
        .count();
    Some(format!(
        "| {} | {} | {planner} | {} | {} | {} | {fraction} | {time:.0} | {overlap:.3} | {reach} | {lost} / {} | {stuck} |\n",
        world,
        condition.name,
        condition.robots,
        spread(rmse),
        spread(hotspot_rmse),
        lost + received,
    ))
}

fn draw_figures(
    config: &TeamExperimentConfig,
    root: &Path,
    dir: &Path,
    records: &[TeamTrialRecord],
) -> Result<Vec<PathBuf>, ExperimentError> {
    crate::figures::backend::register_font()?;
    let figures_dir = dir.join("figures");
    std::fs::create_dir_all(&figures_dir)
        .map_err(|source| ExperimentError::io(&figures_dir, source))?;
    let mut outputs = Vec::new();
    let seed = config.experiment.figure_seed;
    let figure_error = |path: &Path, error: Box<dyn std::error::Error>| ExperimentError::Figure {
        path: path.to_owned(),
        message: error.to_string(),
    };
    for world in &config.worlds {
        let built = build_world(world, root, world_seed(config.experiment.base_seed, seed))?;
        for condition in config.conditions.iter().filter(|c| c.robots > 1) {
            for planner in config.planners.iter().map(PlannerConfig::label) {
                let Some(trial) = records.iter().find(|r| {
                    r.spec.world == world.name
                        && r.spec.condition == condition.name
                        && r.spec.planner == planner
                        && r.spec.seed_index == seed
                }) else {
                    continue;
                };
                let path = figures_dir.join(format!(
                    "paths_{}_{}_{planner}.png",
                    world.name, condition.name
                ));
                draw_team_paths(&path, &built, trial).map_err(|e| figure_error(&path, e))?;
                outputs.push(path);
            }
        }
        let path = figures_dir.join(format!("curves_{}.png", world.name));
        draw_team_curves(&path, config, &world.name, records)
            .map_err(|e| figure_error(&path, e))?;
        outputs.push(path);
    }
    Ok(outputs)
}

/// The ground truth's cells on the field scale over `[low, high]` (km coordinates).
fn truth_cells(
    grid: pmcts_sim::GridSpec,
    truth: &[f64],
    low: f64,
    high: f64,
) -> impl Iterator<Item = Rectangle<(f64, f64)>> + '_ {
    let w = (grid.x_max - grid.x_min) / grid.cols as f64 / 1000.0;
    let h = (grid.y_max - grid.y_min) / grid.rows as f64 / 1000.0;
    (0..grid.len()).map(move |cell| {
        let (row, col) = (cell / grid.cols, cell % grid.cols);
        let corner = (
            grid.x_min / 1000.0 + col as f64 * w,
            grid.y_min / 1000.0 + row as f64 * h,
        );
        Rectangle::new(
            [corner, (corner.0 + w, corner.1 + h)],
            field_colour(truth[cell], low, high).filled(),
        )
    })
}

/// The figure seed's paths on the ground truth, one colour per robot.
fn draw_team_paths(
    path: &Path,
    world: &World,
    trial: &TeamTrialRecord,
) -> crate::figures::backend::DrawResult {
    let grid = world.grid();
    let truth = world.ground_truth();
    let (low, high) = truth
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    draw_png(path, (640, 640), |root| {
        root.fill(&WHITE)?;
        let title = format!(
            "{}, {}, {} (seed {}): {} robots",
            trial.spec.world,
            trial.spec.condition,
            trial.spec.planner,
            trial.spec.seed_index,
            trial.robots.len()
        );
        let mut chart = field_chart(root, grid, &title)?;
        chart.draw_series(truth_cells(grid, truth, low, high))?;
        for (index, robot) in trial.robots.iter().enumerate() {
            let colour = planner_colour(index);
            let track: Vec<(f64, f64)> = robot
                .path
                .iter()
                .map(|p| (p[0] / 1000.0, p[1] / 1000.0))
                .collect();
            chart
                .draw_series(LineSeries::new(
                    track.iter().copied(),
                    colour.stroke_width(3),
                ))?
                .label(format!("robot {} ({} samples)", robot.id, robot.samples))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
                });
            if let Some(&start) = track.first() {
                chart.draw_series(std::iter::once(Circle::new(start, 6, colour.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(font(14))
            .draw()?;
        Ok(())
    })
}

/// Per condition and planner of `world`: its label, and the mean team RMSE over seeds at
/// each metric point against team samples and against time (km).
fn mean_curves(
    config: &TeamExperimentConfig,
    world: &str,
    records: &[TeamTrialRecord],
) -> Vec<(String, Curve, Curve)> {
    let mut lines: Vec<(String, Curve, Curve)> = Vec::new();
    for condition in &config.conditions {
        for planner in config.planners.iter().map(PlannerConfig::label) {
            let trials = cell(records, world, &condition.name, planner);
            let Some(first) = trials.first() else {
                continue;
            };
            let points = first.records.len();
            let mean = |f: &dyn Fn(&StoredRecord) -> f64, i: usize| {
                let values: Vec<f64> = trials
                    .iter()
                    .filter_map(|t| t.records.get(i))
                    .map(f)
                    .collect();
                Spread::of(&values).mean
            };
            let by_samples = (0..points)
                .map(|i| {
                    (
                        first.records[i].samples as f64,
                        mean(&|r| r.rmse.unwrap_or(f64::NAN), i),
                    )
                })
                .filter(|p| p.1.is_finite())
                .collect();
            let by_time = (0..points)
                .map(|i| {
                    (
                        mean(&|r| r.time / 1000.0, i),
                        mean(&|r| r.rmse.unwrap_or(f64::NAN), i),
                    )
                })
                .filter(|p| p.1.is_finite())
                .collect();
            lines.push((format!("{} {planner}", condition.name), by_samples, by_time));
        }
    }
    lines
}

/// Mean team RMSE against team samples (left) and against mission time (right), one line per
/// condition and planner.
fn draw_team_curves(
    path: &Path,
    config: &TeamExperimentConfig,
    world: &str,
    records: &[TeamTrialRecord],
) -> crate::figures::backend::DrawResult {
    let lines = mean_curves(config, world, records);
    let top = lines
        .iter()
        .flat_map(|(_, a, b)| a.iter().chain(b))
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .max(1e-9);
    let right_samples = lines
        .iter()
        .flat_map(|(_, a, _)| a)
        .map(|p| p.0)
        .fold(1.0, f64::max);
    let right_time = lines
        .iter()
        .flat_map(|(_, _, b)| b)
        .map(|p| p.0)
        .fold(1.0, f64::max);
    draw_png(path, (1400, 620), |root| {
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!("{world}: RMSE of the team's map (mean over seeds)"),
            font(21),
        )?;
        let (left, right) = root.split_horizontally(700);
        for (area, x_max, x_desc, by_time) in [
            (&left, right_samples, "team samples", false),
            (&right, right_time, "mission time (km driven)", true),
        ] {
            let mut chart = ChartBuilder::on(area)
                .margin(14)
                .x_label_area_size(42)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..x_max, 0.0..top * 1.05)?;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc("RMSE")
                .label_style(font(14))
                .axis_desc_style(font(16))
                .draw()?;
            for (index, (label, a, b)) in lines.iter().enumerate() {
                let colour = planner_colour(index);
                let points = if by_time { b } else { a };
                chart
                    .draw_series(LineSeries::new(
                        points.iter().copied(),
                        colour.stroke_width(2),
                    ))?
                    .label(label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(font(12))
                .draw()?;
        }
        Ok(())
    })
}
