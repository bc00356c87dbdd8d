//! A team of robots in one world: each plans with its own [`OnlinePlanner`], and they share
//! samples and plans over a link that delays and loses messages.
//!
//! # The loop
//!
//! `K` robots start at their own poses and split the mission's sample budget evenly (the first
//! `budget % K` robots take one sample more), so a mission's time falls as `1 / K`. Time is
//! arc length driven (the robots move at one speed). The robot with the least time driven
//! decides next (ties: the lower index), so decisions interleave as they would in the field,
//! and no robot waits for another's search. At its decision a robot:
//!
//! 1. takes the messages that have reached it (see *Communication*);
//! 2. plans from its pose ([`OnlinePlanner::plan`]), its information objective conditioned
//!    on the samples it has and on the plans it holds ([`crate::online`]'s team part);
//! 3. announces the plan (with plans shared), drives it, samples the field along it, and sends
//!    the samples when it arrives (time of the end of the drive);
//! 4. refits its model when due ([`OnlinePlanner::update_model`]).
//!
//! A robot stops when its share is spent, or when no motion from its pose stays on water
//! ([`MissionEnd::Stuck`]); the others go on.
//!
//! # Communication
//!
//! [`Sharing`] says what is sent: plans and samples, samples only, or nothing (independent
//! robots). A message sent at time `t` reaches a robot at its `d + 1`-th decision that starts
//! at or after `t` (`d` = [`CommunicationConfig::delay`]; with `d = 0`, its next one), and is
//! lost on the way to each robot with probability [`CommunicationConfig::loss`], drawn from
//! the trial seed (ChaCha8 stream 5), so the same seed gives the same deliveries.
//!
//! # The team's map
//!
//! The robots' maps are their beliefs. The team's map, the one scored, is the GP a base
//! station fits to every sample of every robot (as when the data are pooled after a mission):
//! the mission's exact GP, its hyperparameters refitted by the mission's own rule
//! ([`crate::online::refit`]) on the pooled samples at every metric point. A sample is taken
//! at the arc length its robot has driven when it reaches it; the metric points are every
//! `mission.metrics_every` samples of the team in that order (every fiftieth of the budget when
//! it is 0), and the last, so the records give the
//! map against the team's samples and against mission time alike. Every team size and sharing
//! is scored the same way, whatever each robot believed.
//!
//! **Seeds.** Robot 0 draws its search, sensor, refits and inducing points from the trial seed
//! itself and robot `r > 0` from [`robot_seed`]`(seed, r)`: a team of one robot drives the
//! single-robot mission ([`crate::run_mission`]) sample for sample.
//!
//! Robots are assumed not to collide (they run at different depths or altitudes): paths may
//! cross, unless [`TeamConfig::min_separation`] asks each robot to keep apart.

use pmcts_env::Sensor;
use pmcts_eval::SampleTally;
use pmcts_motion::Pose2;
use rand_chacha::ChaCha8Rng;
use rand_core::RngCore;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::config::{MissionConfig, StartPose, ValidMission, ValidPlanner};
use crate::online::{
    Announcement, Hyperparameters, OnlinePlanner, REFIT_STREAM, TeamSettings, exact_gp, refit,
    stream,
};
use crate::record::{DecisionRecord, MissionEnd, Sample};
use crate::world::World;

/// The random stream of message losses.
const LINK_STREAM: u64 = 5;
/// The sensor's stream, as in [`crate::mission`].
const SENSOR_STREAM: u64 = 2;

/// What robots send each other.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sharing {
    /// Their samples and their announced plans.
    #[default]
    PlansAndSamples,
    /// Their samples only.
    Samples,
    /// Nothing: independent robots.
    None,
}

/// The link between robots.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommunicationConfig {
    /// What is sent.
    pub share: Sharing,
    /// Decisions of the receiver a message waits after its first chance to arrive.
    pub delay: usize,
    /// Probability in `[0, 1]` that a message is lost on the way to a robot.
    pub loss: f64,
}

impl Default for CommunicationConfig {
    fn default() -> Self {
        CommunicationConfig {
            share: Sharing::PlansAndSamples,
            delay: 0,
            loss: 0.0,
        }
    }
}

/// One robot of a team.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamRobot {
    /// Its identity, unique in the team.
    pub id: u32,
    /// Where it starts.
    pub start: StartPose,
}

/// A team: its robots, their link and how they plan with each other's plans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeamConfig {
    /// The robots (at least one).
    pub robots: Vec<TeamRobot>,
    /// The link.
    pub communication: CommunicationConfig,
    /// Plan lifetime and what plans do to the hotspot objective ([`TeamSettings`]).
    pub planning: TeamSettings,
    /// A minimum separation (metres) every robot keeps from its teammates' announced plans
    /// and last known positions, an optional admissibility check
    /// ([`OnlinePlanner::set_min_separation`]); `None` (the default): robots are assumed not
    /// to collide.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_separation: Option<f64>,
}

impl Default for TeamConfig {
    fn default() -> Self {
        TeamConfig {
            robots: vec![TeamRobot {
                id: 0,
                start: StartPose::default(),
            }],
            communication: CommunicationConfig::default(),
            planning: TeamSettings::default(),
            min_separation: None,
        }
    }
}

impl TeamConfig {
    /// Checks the team against `world`: keys under `team.`.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the key: no robot (`team.robots`), two robots with one
    /// identity or a start outside the world or on a masked cell (`team.robots[i].id`,
    /// `team.robots[i].start`), a loss outside `[0, 1]` (`team.communication.loss`), a plan
    /// lifetime of 0 (`team.planning.plan_lifetime`).
    pub fn validate(&self, world: &World) -> Result<(), SimError> {
        if self.robots.is_empty() {
            return Err(SimError::config(
                "team.robots",
                "must hold at least one robot, got none",
            ));
        }
        let grid = world.grid();
        for (index, robot) in self.robots.iter().enumerate() {
            if let Some(first) = self.robots[..index].iter().position(|r| r.id == robot.id) {
                return Err(SimError::config(
                    format!("team.robots[{index}].id"),
                    format!("{} is robot {first}'s identity too", robot.id),
                ));
            }
            let start = robot.start;
            let key = format!("team.robots[{index}].start");
            if !(start.x.is_finite() && start.y.is_finite() && start.theta.is_finite()) {
                return Err(SimError::config(key, "must be finite"));
            }
            if !((grid.x_min..=grid.x_max).contains(&start.x)
                && (grid.y_min..=grid.y_max).contains(&start.y))
            {
                return Err(SimError::config(
                    key,
                    format!(
                        "({}, {}) lies outside the world [{}, {}] x [{}, {}]",
                        start.x, start.y, grid.x_min, grid.x_max, grid.y_min, grid.y_max
                    ),
                ));
            }
            if !world.is_observable(start.x, start.y) {
                return Err(SimError::config(
                    key,
                    format!(
                        "({}, {}) lies on a masked cell of the field (land, or no data there)",
                        start.x, start.y
                    ),
                ));
            }
        }
        let loss = self.communication.loss;
        if !(0.0..=1.0).contains(&loss) {
            return Err(SimError::config(
                "team.communication.loss",
                format!("must be a probability in [0, 1], got {loss}"),
            ));
        }
        if let Some(separation) = self.min_separation
            && !(separation.is_finite() && separation > 0.0)
        {
            return Err(SimError::config(
                "team.min_separation",
                format!("must be positive and finite, got {separation}"),
            ));
        }
        if self.planning.plan_lifetime == 0 {
            return Err(SimError::config(
                "team.planning.plan_lifetime",
                "must be at least 1 decision, got 0",
            ));
        }
        Ok(())
    }
}

/// Robot `r`'s seed in a trial of seed `seed`: the seed itself for robot 0, a SplitMix64 step
/// of `seed + r` for the others.
pub fn robot_seed(seed: u64, robot: usize) -> u64 {
    if robot == 0 {
        return seed;
    }
    let mut z = seed.wrapping_add((robot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What one robot of a team did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotOutcome {
    /// Its identity.
    pub id: u32,
    /// Its samples, in order.
    pub samples: Vec<Sample>,
    /// The path it drove, `[x, y, theta]` every half sampling interval.
    pub path: Vec<[f64; 3]>,
    /// Arc length driven (metres): its mission time at unit speed.
    pub distance: f64,
    /// Decisions made.
    pub decisions: usize,
    /// How it ended.
    pub end: MissionEnd,
    /// Messages that reached it, and that were lost on the way to it.
    pub received: usize,
    /// See `received`.
    pub lost: usize,
    /// Fraction of its samples in a planning cell that a teammate also sampled.
    pub overlap: f64,
}

/// The team's map scored at one metric point: the map of the samples taken by `time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeamRecord {
    /// When the record's last sample was taken (arc length its robot had driven, metres).
    pub time: f64,
    /// The metrics of the team's map: `samples` is the team's total so far, `decision` the
    /// record's index, and the position the last sample's (heading 0).
    pub metrics: DecisionRecord,
}

/// A finished team mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeamOutcome {
    /// Per robot, in the configuration's order.
    pub robots: Vec<RobotOutcome>,
    /// The team's map at every metric point and at the end.
    pub records: Vec<TeamRecord>,
}

impl TeamOutcome {
    /// The last record (the final map).
    pub fn last(&self) -> Option<&TeamRecord> {
        self.records.last()
    }
}

/// A message on its way to one robot.
#[derive(Clone, Debug)]
struct InFlight {
    /// When it was sent.
    sent: f64,
    /// Decisions of the receiver still to wait once it may arrive.
    wait: usize,
    message: Message,
}

#[derive(Clone, Debug)]
enum Message {
    Plan(Announcement),
    Samples {
        robot: u32,
        decision: usize,
        points: Vec<[f64; 2]>,
        values: Vec<f64>,
    },
}

/// One robot under way.
struct Member {
    id: u32,
    share: usize,
    online: OnlinePlanner,
    sensor_rng: ChaCha8Rng,
    pose: Pose2,
    distance: f64,
    samples: Vec<Sample>,
    /// When each sample was taken (arc length driven).
    times: Vec<f64>,
    path: Vec<[f64; 3]>,
    inbox: Vec<InFlight>,
    end: Option<MissionEnd>,
    received: usize,
    lost: usize,
}

/// Runs a team mission of `planner` (every robot plans with it) in `world`, with the robots,
/// link and settings of `team` and the robot, GP, search and total sample budget of `mission`
/// (its `start` is unused: each robot has its own). See the [module docs](self).
///
/// # Errors
/// [`SimError::InvalidConfig`] for a team that [`TeamConfig::validate`] refuses;
/// [`SimError::Model`] when a GP cannot be factorised even with the largest jitter.
pub fn run_team_mission(
    mission: &ValidMission,
    team: &TeamConfig,
    planner: &ValidPlanner,
    world: &World,
    seed: u64,
) -> Result<TeamOutcome, SimError> {
    team.validate(world)?;
    let sensor = Sensor::new(mission.sensor.noise_std)
        .map_err(|error| SimError::config("mission.sensor.noise_std", error.to_string()))?;
    let mut members = start_members(mission, team, planner, world, seed)?;
    let mut link = stream(seed, LINK_STREAM);
    let mut scorer = TeamScorer::new(mission, world, seed);
    let metrics_every = if mission.metrics_every > 0 {
        mission.metrics_every
    } else {
        (mission.sample_budget / 50).max(1)
    };
    while let Some(next) = next_member(&members) {
        let member = &mut members[next];
        let now = member.distance;
        let delivered = deliver(member, now)?;
        member.received += delivered;
        if member.samples.len() >= member.share {
            member.end = Some(MissionEnd::BudgetSpent);
            continue;
        }
        if member.online.state().decisions() >= member.share.saturating_mul(10) {
            member.end = Some(MissionEnd::DecisionCap);
            continue;
        }
        let plan = match member.online.plan(member.pose) {
            Ok(plan) => plan,
            Err(SimError::Stuck { reason, .. }) => {
                member.end = Some(MissionEnd::Stuck {
                    decision: member.online.state().decisions(),
                    pose: [member.pose.x, member.pose.y, member.pose.theta],
                    reason,
                });
                continue;
            }
            Err(error) => return Err(error),
        };
        let announcement = member.online.announce(&plan)?;
        let (points, values) = member.drive(plan, world, &sensor)?;
        member.online.update_model()?;
        let arrived = member.distance;
        let samples = Message::Samples {
            robot: member.id,
            decision: announcement.decision,
            points,
            values,
        };
        let share = team.communication.share;
        if share == Sharing::PlansAndSamples {
            send(
                &mut members,
                next,
                now,
                &Message::Plan(announcement),
                team,
                &mut link,
            );
        }
        if share != Sharing::None {
            send(&mut members, next, arrived, &samples, team, &mut link);
        }
    }
    let records = team_records(&members, world, &mut scorer, metrics_every)?;
    Ok(finish(members, world, records))
}

/// The team's map after every `metrics_every` samples of the team in the order they were
/// taken (by time, then robot), and after the last: see the [module docs](self).
fn team_records(
    members: &[Member],
    world: &World,
    scorer: &mut TeamScorer,
    metrics_every: usize,
) -> Result<Vec<TeamRecord>, SimError> {
    let mut taken: Vec<(f64, usize, Sample)> = members
        .iter()
        .enumerate()
        .flat_map(|(robot, m)| {
            m.times
                .iter()
                .zip(&m.samples)
                .map(move |(&time, &sample)| (time, robot, sample))
        })
        .collect();
    // Stable: a robot's own samples keep their order.
    taken.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let pooled: Vec<Sample> = taken.iter().map(|&(_, _, sample)| sample).collect();
    let mut records = Vec::new();
    for count in (1..=pooled.len()).filter(|&n| n % metrics_every == 0 || n == pooled.len()) {
        let (time, _, last) = taken[count - 1];
        let metrics = scorer.score(world, &pooled[..count], records.len(), last)?;
        records.push(TeamRecord { time, metrics });
    }
    Ok(records)
}

/// The robots at their starts, with their shares, seeds and planners.
fn start_members(
    mission: &ValidMission,
    team: &TeamConfig,
    planner: &ValidPlanner,
    world: &World,
    seed: u64,
) -> Result<Vec<Member>, SimError> {
    let k = team.robots.len();
    let budget = mission.sample_budget;
    team.robots
        .iter()
        .enumerate()
        .map(|(index, robot)| {
            let share = budget / k + usize::from(index < budget % k);
            let mut config: MissionConfig = (**mission).clone();
            config.sample_budget = share.max(1);
            config.start = robot.start;
            let config = config.validate()?;
            let seed = robot_seed(seed, index);
            let mut online =
                OnlinePlanner::in_surroundings(&config, planner, world.surroundings(), seed)?;
            online.join_team(robot.id, team.planning)?;
            online.set_min_separation(team.min_separation)?;
            let start = robot.start;
            let theta = crate::mission::wrap_angle(start.theta);
            Ok(Member {
                id: robot.id,
                share,
                online,
                sensor_rng: stream(seed, SENSOR_STREAM),
                pose: Pose2::new(start.x, start.y, theta),
                distance: 0.0,
                samples: Vec::with_capacity(share),
                times: Vec::with_capacity(share),
                path: vec![[start.x, start.y, theta]],
                inbox: Vec::new(),
                end: None,
                received: 0,
                lost: 0,
            })
        })
        .collect()
}

/// The robot to decide next: the one with the least time driven among those still going.
fn next_member(members: &[Member]) -> Option<usize> {
    members
        .iter()
        .enumerate()
        .filter(|(_, m)| m.end.is_none())
        .min_by(|(i, a), (j, b)| a.distance.total_cmp(&b.distance).then(i.cmp(j)))
        .map(|(index, _)| index)
}

/// Gives `member` the messages due at its decision at time `now`; returns how many.
fn deliver(member: &mut Member, now: f64) -> Result<usize, SimError> {
    let mut delivered = 0;
    let mut kept = Vec::with_capacity(member.inbox.len());
    for mut flight in std::mem::take(&mut member.inbox) {
        if flight.sent > now {
            kept.push(flight);
            continue;
        }
        if flight.wait > 0 {
            flight.wait -= 1;
            kept.push(flight);
            continue;
        }
        match flight.message {
            Message::Plan(plan) => {
                member.online.teammate_plan(&plan)?;
            }
            Message::Samples {
                robot,
                decision,
                points,
                values,
            } => member
                .online
                .observe_teammate(robot, decision, &points, &values)?,
        }
        delivered += 1;
    }
    member.inbox = kept;
    Ok(delivered)
}

/// Puts `message`, sent by `members[from]` at time `sent`, on its way to every other robot
/// still going, each copy lost with the link's probability.
fn send(
    members: &mut [Member],
    from: usize,
    sent: f64,
    message: &Message,
    team: &TeamConfig,
    link: &mut ChaCha8Rng,
) {
    for (index, member) in members.iter_mut().enumerate() {
        if index == from {
            continue;
        }
        let draw = (link.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        if draw < team.communication.loss {
            member.lost += 1;
            continue;
        }
        if member.end.is_some() {
            continue;
        }
        member.inbox.push(InFlight {
            sent,
            wait: team.communication.delay,
            message: message.clone(),
        });
    }
}

impl Member {
    /// Drives `plan` (cut at the robot's share), samples the field along it and observes the
    /// readings; returns them for the teammates.
    fn drive(
        &mut self,
        plan: crate::online::Plan,
        world: &World,
        sensor: &Sensor,
    ) -> Result<(Vec<[f64; 2]>, Vec<f64>), SimError> {
        let interval = self
            .online
            .primitives()
            .library()
            .robot()
            .sampling_interval();
        let remaining = self.share.saturating_sub(self.samples.len());
        let (poses, driven) = crate::mission::cut_at_budget(plan, remaining, interval);
        let mut readings = Vec::with_capacity(poses.len());
        for (index, at) in poses.iter().enumerate() {
            let value = sensor.measure(world.field(), at.x, at.y, &mut self.sensor_rng);
            if value.is_finite() {
                readings.push(Sample {
                    x: at.x,
                    y: at.y,
                    value,
                });
                self.times
                    .push(self.distance + (index + 1) as f64 * interval);
            }
        }
        self.online.observe_samples(&readings)?;
        self.samples.extend_from_slice(&readings);
        self.distance += driven.length();
        let mut scratch = Vec::new();
        crate::mission::append_path(&driven, interval, &mut scratch, &mut self.path);
        let end = driven.end();
        self.pose = Pose2::new(end.x, end.y, crate::mission::wrap_angle(end.theta));
        Ok((
            readings.iter().map(|s| [s.x, s.y]).collect(),
            readings.iter().map(|s| s.value).collect(),
        ))
    }
}

/// The base station's map of the pooled samples (see the [module docs](self)).
struct TeamScorer {
    mission: MissionConfig,
    hyperparameters: Hyperparameters,
    refit_rng: ChaCha8Rng,
    map: crate::map::EstimationMap,
    grid_points: Vec<f64>,
}

impl TeamScorer {
    fn new(mission: &MissionConfig, world: &World, seed: u64) -> TeamScorer {
        let gp = &mission.gp;
        TeamScorer {
            mission: mission.clone(),
            hyperparameters: Hyperparameters {
                signal_variance: gp.signal_variance,
                length_scale: gp.length_scale,
                noise_variance: gp.noise_variance,
            },
            // Its own stream of the trial seed, apart from every robot's.
            refit_rng: stream(seed ^ 0x7465_616D, REFIT_STREAM),
            map: crate::map::EstimationMap::new(world),
            grid_points: world.planning_grid().centres(),
        }
    }

    /// Refits on `samples` and scores the map against the world's ground truth, as record
    /// `index` at the point of the last sample.
    fn score(
        &mut self,
        world: &World,
        samples: &[Sample],
        index: usize,
        last: Sample,
    ) -> Result<DecisionRecord, SimError> {
        let gp = &self.mission.gp;
        if samples.len() >= gp.refit_min_samples.max(2)
            && let Ok(fitted) = refit(gp, self.hyperparameters, samples, &mut self.refit_rng)?
        {
            self.hyperparameters = fitted;
        }
        let model = exact_gp(gp, self.hyperparameters, samples)?;
        let posterior = pmcts_gp::GridPosterior::new(&model, &self.grid_points)?;
        self.map.update(&posterior)?;
        let mut tally = SampleTally::default();
        crate::mission::record(
            world,
            index,
            samples,
            &mut tally,
            [last.x, last.y, 0.0],
            Some(self.map.mean()),
        )
    }
}

/// The outcomes of the robots, with their overlaps.
fn finish(members: Vec<Member>, world: &World, records: Vec<TeamRecord>) -> TeamOutcome {
    let grid = world.planning_grid();
    let cells: Vec<Vec<usize>> = members
        .iter()
        .map(|m| {
            let mut cells: Vec<usize> = m.samples.iter().map(|s| grid.cell_of(s.x, s.y)).collect();
            cells.sort_unstable();
            cells.dedup();
            cells
        })
        .collect();
    let robots = members
        .into_iter()
        .enumerate()
        .map(|(index, m)| {
            let shared =
                m.samples
                    .iter()
                    .filter(|s| {
                        let cell = grid.cell_of(s.x, s.y);
                        cells.iter().enumerate().any(|(other, list)| {
                            other != index && list.binary_search(&cell).is_ok()
                        })
                    })
                    .count();
            RobotOutcome {
                id: m.id,
                overlap: if m.samples.is_empty() {
                    0.0
                } else {
                    shared as f64 / m.samples.len() as f64
                },
                decisions: m.online.state().decisions(),
                end: m.end.unwrap_or(MissionEnd::BudgetSpent),
                samples: m.samples,
                path: m.path,
                distance: m.distance,
                received: m.received,
                lost: m.lost,
            }
        })
        .collect();
    TeamOutcome { robots, records }
}
