//! An [`OnlinePlanner`] as one robot of a team: its teammates' samples and announced plans.
//!
//! Each robot plans with its own search (decentralised: no robot waits for another). What it
//! knows of its teammates reaches it as messages:
//!
//! - **samples** ([`OnlinePlanner::observe_teammate`]): a teammate's readings, which enter the
//!   model like the robot's own (they do not count against its own sample budget);
//! - **plans** ([`OnlinePlanner::teammate_plan`]): the sample points of the primitive a
//!   teammate chose ([`OnlinePlanner::announce`]), which the robot has not measured and whose
//!   values it does not know. It conditions its information objective on them as observations
//!   of unknown value: the variance of the GP depends only on where it was observed, so this
//!   is exact for the variance and leaves the mean alone
//!   ([`pmcts_gp::GridPosterior::condition_covariance`]). Two robots then do not plan to
//!   measure the same place.
//!
//! A plan is held until the teammate's samples of that decision arrive, or for
//! [`TeamSettings::plan_lifetime`] of the robot's own decisions, whichever comes first: a
//! teammate whose samples were lost, or who dropped out, stops shaping the robot's plans
//! instead of fencing off its last announced place for ever.
//!
//! **Hotspots where a teammate will be** ([`TeammateHotspots`]): by default a hotspot is worth
//! the same to a robot whether or not a teammate will also sample it (the objective is the
//! robot's own samples' value). With [`TeammateHotspots::Discounted`] the hotspot value of a
//! cell shrinks towards the grid's lowest mean in proportion to how much of its uncertainty the
//! teammates' plans remove: `mu' = mu_min + rho (mu - mu_min)` with `rho = sigma' / sigma`, the
//! standard deviation given the held plans over the one without them; a cell no plan touches
//! keeps its value, one a teammate will sample is worth about the worst cell.
//!
//! ```
//! use pmcts_motion::Pose2;
//! use pmcts_sim::config::{MissionConfig, PlannerConfig};
//! use pmcts_sim::online::{OnlinePlanner, TeamSettings};
//! use pmcts_sim::GridSpec;
//!
//! let mut mission = MissionConfig::default();
//! mission.search.iterations = 100;
//! let planner = PlannerConfig::ParetoMcts { name: None, chooser: Default::default() };
//! let (mission, planner) = (mission.validate()?, planner.validate()?);
//! let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
//! let mut a = OnlinePlanner::new(&mission, &planner, area, None, 1)?;
//! let mut b = OnlinePlanner::new(&mission, &planner, area, None, 2)?;
//! a.join_team(0, TeamSettings::default())?;
//! b.join_team(1, TeamSettings::default())?;
//! let pose = Pose2::new(5_000.0, 5_000.0, 0.0);
//! let plan = a.plan(pose)?;
//! // Robot 0 tells robot 1 where it is going; robot 1, beside it, plans around it.
//! b.teammate_plan(&a.announce(&plan)?)?;
//! assert_eq!(b.teammate_plans().count(), 1);
//! let other = b.plan(pose)?;
//! assert_ne!(other.primitive, plan.primitive);
//! // Robot 0's samples of that decision reach robot 1 and take the plan's place.
//! let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
//! b.observe_teammate(0, 0, &points, &vec![0.2; points.len()])?;
//! assert_eq!((b.teammate_plans().count(), b.own_samples()), (0, 0));
//! # Ok::<(), pmcts_sim::SimError>(())
//! ```

use serde::{Deserialize, Serialize};

use super::{OnlinePlanner, Plan};
use crate::SimError;

/// How a robot of a team plans with its teammates' plans (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeamSettings {
    /// A teammate's plan is held for at most this many of the robot's own decisions after it
    /// arrived (at least 1), and less when the teammate's samples of that decision arrive
    /// sooner. Default 4: a plan's samples follow it after one decision of the teammate, so 4
    /// leaves room for a delay of a few decisions before a plan whose samples were lost lapses.
    pub plan_lifetime: usize,
    /// Whether a teammate's plan lowers the hotspot value of the cells it will sample.
    pub teammate_hotspots: TeammateHotspots,
}

impl Default for TeamSettings {
    fn default() -> Self {
        TeamSettings {
            plan_lifetime: 4,
            teammate_hotspots: TeammateHotspots::Kept,
        }
    }
}

/// What a teammate's plan does to the hotspot objective (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TeammateHotspots {
    /// Unchanged: a hotspot is worth the same whoever else samples it.
    #[default]
    Kept,
    /// Shrunk towards the grid's lowest mean where the teammates' plans remove uncertainty.
    Discounted,
}

/// A robot's announced plan: the sample points of the primitive it chose at its decision
/// `decision` (0-based), which it will measure as it drives.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Announcement {
    /// The announcing robot.
    pub robot: u32,
    /// Its decision that chose the plan.
    pub decision: usize,
    /// Where it will sample, `[x, y]` metres.
    pub points: Vec<[f64; 2]>,
}

/// A teammate's plan as a robot holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct HeldPlan {
    plan: Announcement,
    /// The holder's decision count when it arrived.
    since: usize,
}

/// The team part of a [`super::PlannerState`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct TeamState {
    robot: u32,
    settings: TeamSettings,
    /// Samples the robot itself took (the others came from teammates).
    own_samples: usize,
    held: Vec<HeldPlan>,
    /// Per teammate, the latest decision whose samples arrived.
    heard: Vec<(u32, usize)>,
    /// Per teammate, where its latest sample that arrived was taken.
    last_seen: Vec<(u32, [f64; 2])>,
    /// The minimum separation from teammates, if kept ([`OnlinePlanner::set_min_separation`]).
    min_separation: Option<f64>,
}

impl TeamState {
    fn heard_up_to(&self, robot: u32) -> Option<usize> {
        self.heard
            .iter()
            .find(|(who, _)| *who == robot)
            .map(|&(_, decision)| decision)
    }
}

impl OnlinePlanner {
    /// Makes this planner robot `robot` of a team, planning with its teammates' plans under
    /// `settings`. Samples observed before count as its own.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `team`) when it is already a robot of a team, or for a
    /// `plan_lifetime` of 0.
    pub fn join_team(&mut self, robot: u32, settings: TeamSettings) -> Result<(), SimError> {
        if let Some(team) = &self.state.team {
            return Err(SimError::config(
                "team",
                format!("this planner is already robot {}", team.robot),
            ));
        }
        if settings.plan_lifetime == 0 {
            return Err(SimError::config(
                "team.plan_lifetime",
                "must be at least 1 decision, got 0",
            ));
        }
        self.state.team = Some(TeamState {
            robot,
            settings,
            own_samples: self.state.samples.len(),
            held: Vec::new(),
            heard: Vec::new(),
            last_seen: Vec::new(),
            min_separation: None,
        });
        Ok(())
    }

    /// Keeps every motion's check points (its start aside) at least `separation` metres from
    /// the teammates' held plans' points and from where each teammate's latest sample that
    /// arrived was taken (`None`: no such check, the default). An optional admissibility check
    /// ([`crate::safety::SafeArea::set_keep_out`]): where it leaves no motion, the plan is a
    /// loiter, an escape or [`SimError::Stuck`], as near a coast. Robots are otherwise assumed
    /// not to collide (different depths or altitudes).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `team.min_separation`) for a planner not in a team or
    /// a separation that is not positive and finite.
    pub fn set_min_separation(&mut self, separation: Option<f64>) -> Result<(), SimError> {
        if let Some(value) = separation
            && !(value.is_finite() && value > 0.0)
        {
            return Err(SimError::config(
                "team.min_separation",
                format!("must be positive and finite, got {value}"),
            ));
        }
        let team = self.state.team.as_mut().ok_or_else(|| {
            SimError::config(
                "team.min_separation",
                "this planner is not a robot of a team",
            )
        })?;
        team.min_separation = separation;
        Ok(())
    }

    /// The robot's identity in its team (`None` for a lone planner).
    pub fn robot(&self) -> Option<u32> {
        self.state.team.as_ref().map(|team| team.robot)
    }

    /// Samples the robot took itself: all of them for a lone planner.
    pub fn own_samples(&self) -> usize {
        self.state
            .team
            .as_ref()
            .map_or(self.state.samples.len(), |team| team.own_samples)
    }

    /// The message announcing `plan`, the plan of this planner's latest decision, to the
    /// teammates: its sample points.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `team`) for a planner that is not in a team or has not
    /// planned yet.
    pub fn announce(&self, plan: &Plan) -> Result<Announcement, SimError> {
        let robot = self
            .robot()
            .ok_or_else(|| SimError::config("team", "only a robot of a team announces plans"))?;
        let decision = self
            .state
            .decision
            .checked_sub(1)
            .ok_or_else(|| SimError::config("team", "nothing to announce before a plan"))?;
        Ok(Announcement {
            robot,
            decision,
            points: plan.waypoints.iter().map(|p| [p.x, p.y]).collect(),
        })
    }

    /// Holds a teammate's announced plan (see the [module docs](self)): the next plans score
    /// their information given its points too. A plan of a decision whose samples have already
    /// arrived is stale and ignored (returns `false`); one that repeats a held plan replaces it.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `teammate_plan`), with nothing changed, for a planner
    /// that is not in a team, a plan from this robot itself, or a point that is not finite or
    /// lies outside the area.
    pub fn teammate_plan(&mut self, plan: &Announcement) -> Result<bool, SimError> {
        self.check_teammate(plan.robot, "teammate_plan")?;
        let values = vec![0.0; plan.points.len()];
        self.check_samples(&plan.points, &values)
            .map_err(|error| rekey(error, "teammate_plan"))?;
        let decision = self.state.decision;
        let team = self.state.team.as_mut().expect("checked: in a team");
        if team
            .heard_up_to(plan.robot)
            .is_some_and(|heard| heard >= plan.decision)
        {
            return Ok(false);
        }
        team.held
            .retain(|held| (held.plan.robot, held.plan.decision) != (plan.robot, plan.decision));
        team.held.push(HeldPlan {
            plan: plan.clone(),
            since: decision,
        });
        Ok(true)
    }

    /// Adds a teammate's samples, those of its decision `decision` (all or nothing, as
    /// [`OnlinePlanner::observe`]), and lets go of its plans up to that decision.
    ///
    /// # Errors
    /// As [`OnlinePlanner::observe`] (key `observe`), and [`SimError::InvalidConfig`] (key
    /// `teammate`) for a planner that is not in a team or samples from this robot itself;
    /// nothing changes.
    pub fn observe_teammate(
        &mut self,
        robot: u32,
        decision: usize,
        points: &[[f64; 2]],
        values: &[f64],
    ) -> Result<(), SimError> {
        self.check_teammate(robot, "teammate")?;
        let own = self.own_samples();
        self.observe(points, values)?;
        let team = self.state.team.as_mut().expect("checked: in a team");
        team.own_samples = own;
        team.held
            .retain(|held| held.plan.robot != robot || held.plan.decision > decision);
        match team.heard.iter_mut().find(|(who, _)| *who == robot) {
            Some((_, heard)) => *heard = (*heard).max(decision),
            None => team.heard.push((robot, decision)),
        }
        if let Some(&last) = points.last() {
            match team.last_seen.iter_mut().find(|(who, _)| *who == robot) {
                Some((_, seen)) => *seen = last,
                None => team.last_seen.push((robot, last)),
            }
        }
        Ok(())
    }

    /// The teammates' plans the next plan conditions on: those held, less any whose lifetime
    /// has run out (see the [module docs](self)).
    pub fn teammate_plans(&self) -> impl Iterator<Item = &Announcement> {
        let decision = self.state.decision;
        self.state.team.iter().flat_map(move |team| {
            team.held
                .iter()
                .filter(move |held| {
                    decision.saturating_sub(held.since) < team.settings.plan_lifetime
                })
                .map(|held| &held.plan)
        })
    }

    /// An error unless this planner is in a team and `robot` is another robot.
    fn check_teammate(&self, robot: u32, key: &str) -> Result<(), SimError> {
        match self.robot() {
            None => Err(SimError::config(
                key,
                "this planner is not a robot of a team (join_team first)",
            )),
            Some(own) if own == robot => Err(SimError::config(
                key,
                format!("the message comes from robot {robot}, this robot itself"),
            )),
            Some(_) => Ok(()),
        }
    }

    /// Counts `count` samples the robot took itself.
    pub(crate) fn count_own_samples(&mut self, count: usize) {
        if let Some(team) = &mut self.state.team {
            team.own_samples += count;
        }
    }

    /// Lets plans held for their lifetime lapse, then writes the planning grid's cells of the
    /// held plans' points into `cells` (empty for a lone planner or none held).
    pub(crate) fn held_cells(&mut self, cells: &mut Vec<usize>) {
        cells.clear();
        let decision = self.state.decision;
        let Some(team) = &mut self.state.team else {
            return;
        };
        let lifetime = team.settings.plan_lifetime;
        team.held
            .retain(|held| decision.saturating_sub(held.since) < lifetime);
        for held in &team.held {
            for point in &held.plan.points {
                cells.push(self.planning.cell_of(point[0], point[1]));
            }
        }
    }

    /// Sets the safe area's keep-out points for the next plan from the held plans and the
    /// teammates' last known positions, when a minimum separation is kept (call after
    /// [`OnlinePlanner::held_cells`] has let lapsed plans go).
    pub(crate) fn keep_apart(&mut self) {
        let Some(team) = &self.state.team else {
            return;
        };
        let Some(separation) = team.min_separation else {
            return;
        };
        let mut points: Vec<[f64; 2]> = team
            .held
            .iter()
            .flat_map(|held| held.plan.points.iter().copied())
            .collect();
        points.extend(team.last_seen.iter().map(|&(_, point)| point));
        self.area.set_keep_out(&points, separation);
    }

    /// Whether held plans discount the hotspot objective.
    pub(crate) fn discounts_hotspots(&self) -> bool {
        self.state
            .team
            .as_ref()
            .is_some_and(|team| team.settings.teammate_hotspots == TeammateHotspots::Discounted)
    }
}

/// `error` under `key` when it is a configuration error.
fn rekey(error: SimError, key: &str) -> SimError {
    match error {
        SimError::InvalidConfig { reason, .. } => SimError::InvalidConfig {
            key: key.to_owned(),
            reason,
        },
        other => other,
    }
}
