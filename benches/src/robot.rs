//! A robot's control loop around [`OnlinePlanner`], for the `deadline` and `soak` binaries:
//! plan from the pose, drive the plan (the pose jumps to its end), observe a field at its
//! waypoints, and update the model between decisions, as a vehicle would while it drives.

use std::time::{Duration, Instant};

use pmcts_motion::Pose2;
use pmcts_sim::config::{MissionConfig, PlannerConfig};
use pmcts_sim::online::{ModelUpdate, OnlinePlanner, Plan};
use pmcts_sim::{GridSpec, SimError};

/// The field the robot measures: two Gaussian bumps over 10 km x 10 km.
pub fn field(x: f64, y: f64) -> f64 {
    let bump = |cx: f64, cy: f64, spread: f64, amplitude: f64| {
        amplitude * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * spread * spread)).exp()
    };
    bump(7_000.0, 7_500.0, 1_500.0, 1.0) + bump(2_500.0, 6_000.0, 1_000.0, 0.6)
}

/// One decision of the loop, as the caller saw it.
#[derive(Debug)]
pub struct Step {
    /// The plan.
    pub plan: Plan,
    /// Wall time of the `plan` call that returned the plan, measured around it.
    pub plan_time: Duration,
    /// Wall time of a `plan` call before it that found the robot stuck, if any.
    pub stuck_time: Option<Duration>,
    /// Wall time of `observe` and `update_model` after it.
    pub between: Duration,
    /// What `update_model` did between this decision and the next.
    pub update: ModelUpdate,
}

/// A robot on a 30 x 30 planning grid over 10 km x 10 km, Pareto MCTS.
#[derive(Debug)]
pub struct Robot {
    online: OnlinePlanner,
    pose: Pose2,
    /// Plans that found the robot stuck (it is put back in the middle of the area).
    pub stuck: u64,
    /// The last of those errors.
    pub last_stuck: Option<String>,
}

impl Robot {
    /// A robot with `mission`, from `seed`.
    ///
    /// # Errors
    /// As [`OnlinePlanner::new`].
    pub fn new(mission: &MissionConfig, seed: u64) -> Result<Robot, SimError> {
        let planner = PlannerConfig::ParetoMcts {
            name: None,
            chooser: Default::default(),
        };
        let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
        Ok(Robot {
            online: OnlinePlanner::new(
                &mission.validate()?,
                &planner.validate()?,
                area,
                None,
                seed,
            )?,
            pose: Pose2::new(1_000.0, 1_000.0, 0.8),
            stuck: 0,
            last_stuck: None,
        })
    }

    /// The planner.
    pub fn planner(&mut self) -> &mut OnlinePlanner {
        &mut self.online
    }

    /// One decision: plan, drive, observe, update the model.
    ///
    /// # Errors
    /// A failed plan (other than the robot being stuck), observation or model update.
    pub fn step(&mut self) -> Result<Step, SimError> {
        let mut started = Instant::now();
        let mut stuck_time = None;
        let plan = match self.online.plan(self.pose) {
            Ok(plan) => plan,
            Err(error @ SimError::Stuck { .. }) => {
                stuck_time = Some(started.elapsed());
                self.stuck += 1;
                self.last_stuck = Some(error.to_string());
                self.pose = Pose2::new(5_000.0, 5_000.0, 0.0);
                started = Instant::now();
                self.online.plan(self.pose)?
            }
            Err(error) => return Err(error),
        };
        let plan_time = started.elapsed();
        let between = Instant::now();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        self.online.observe(&points, &values)?;
        let update = self.online.update_model()?;
        self.pose = plan.path.end();
        Ok(Step {
            plan,
            plan_time,
            stuck_time,
            between: between.elapsed(),
            update,
        })
    }
}

/// The `q`-quantile (0 to 1) of `sorted` values, nearest rank.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// This process's resident memory in bytes (`VmRSS` of `/proc/self/status`), where the
/// operating system reports it.
pub fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|line| line.starts_with("VmRSS:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let values: Vec<f64> = (1..=1000).map(f64::from).collect();
        assert_eq!(quantile(&values, 0.5), 500.0);
        assert_eq!(quantile(&values, 0.99), 990.0);
        assert_eq!(quantile(&values, 0.999), 999.0);
        assert_eq!(quantile(&values, 1.0), 1000.0);
        assert_eq!(quantile(&values, 0.0), 1.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn the_loop_plans_observes_and_measures_memory() {
        let mut mission = MissionConfig::default();
        mission.search.iterations = 20;
        let mut robot = Robot::new(&mission, 1).unwrap();
        let first = robot.step().unwrap();
        let second = robot.step().unwrap();
        assert!(first.plan.primitive.is_some() && second.plan.iterations == 20);
        assert_eq!(
            robot.planner().samples().len(),
            first.plan.waypoints.len() + second.plan.waypoints.len()
        );
        if cfg!(target_os = "linux") {
            assert!(resident_bytes().unwrap() > 1 << 20);
        }
    }
}
