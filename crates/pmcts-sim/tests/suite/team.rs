//! A team of robots: the team loop against the single-robot mission, coordination through
//! announced plans, the link's delays and losses, a robot that drops out, and bad input.

use pmcts_motion::Pose2;
use pmcts_sim::config::{MissionConfig, StartPose, WorldConfig};
use pmcts_sim::online::{Announcement, OnlinePlanner, TeamSettings};
use pmcts_sim::team::{
    CommunicationConfig, Sharing, TeamConfig, TeamOutcome, TeamRobot, run_team_mission,
};
use pmcts_sim::{GridSpec, SimError, World};

use crate::common;
use crate::common::pareto;

fn mission(budget: usize) -> MissionConfig {
    let mut mission = common::quick_mission(80, 8);
    mission.sample_budget = budget;
    mission
}

fn world() -> World {
    World::build(&WorldConfig::default().validate().unwrap(), 3).unwrap()
}

fn start(x: f64, y: f64, theta: f64) -> StartPose {
    StartPose { x, y, theta }
}

fn team(starts: &[StartPose], share: Sharing) -> TeamConfig {
    TeamConfig {
        robots: starts
            .iter()
            .enumerate()
            .map(|(index, &start)| TeamRobot {
                id: index as u32 + 10,
                start,
            })
            .collect(),
        communication: CommunicationConfig {
            share,
            ..CommunicationConfig::default()
        },
        planning: TeamSettings::default(),
        min_separation: None,
    }
}

fn run(mission: &MissionConfig, team: &TeamConfig, world: &World, seed: u64) -> TeamOutcome {
    run_team_mission(
        &mission.validate().unwrap(),
        team,
        &pareto().validate().unwrap(),
        world,
        seed,
    )
    .unwrap()
}

fn area() -> GridSpec {
    GridSpec::over(30, 30, 10_000.0, 10_000.0)
}

fn planner(seed: u64, robot: u32) -> OnlinePlanner {
    let mut online = OnlinePlanner::new(
        &mission(200).validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        None,
        seed,
    )
    .unwrap();
    online.join_team(robot, TeamSettings::default()).unwrap();
    online
}

#[test]
fn a_team_of_one_drives_the_single_robot_mission() {
    let world = world();
    let mission = mission(60);
    let single = common::run_valid(&mission, &pareto(), &world, 21);
    let team = team(&[mission.start], Sharing::PlansAndSamples);
    let outcome = run(&mission, &team, &world, 21);
    let robot = &outcome.robots[0];
    assert_eq!(robot.samples, single.samples);
    assert_eq!(robot.path, single.path);
    assert_eq!(robot.distance.to_bits(), single.distance.to_bits());
    assert_eq!(robot.overlap, 0.0);
    let last = outcome.last().unwrap();
    assert_eq!(last.metrics.samples, 60);
    assert!(last.metrics.rmse.is_finite() && last.metrics.rmse > 0.0);
}

#[test]
fn a_teammates_plan_moves_a_robot_off_the_same_place() {
    let pose = Pose2::new(5_000.0, 5_000.0, 0.3);
    // Two robots with the same seed at the same pose make the same choice alone.
    let (mut a, mut b) = (planner(4, 0), planner(4, 1));
    let first = a.plan(pose).unwrap();
    let alone = b.plan(pose).unwrap();
    assert_eq!(first.waypoints, alone.waypoints);
    // Told of robot 0's plan, robot 1 goes elsewhere.
    let mut c = planner(4, 1);
    assert!(c.teammate_plan(&a.announce(&first).unwrap()).unwrap());
    let told = c.plan(pose).unwrap();
    assert_ne!(told.primitive, first.primitive);
    // Robot 0's samples of that decision retire the plan.
    let points: Vec<[f64; 2]> = first.waypoints.iter().map(|p| [p.x, p.y]).collect();
    let values = vec![0.1; points.len()];
    c.observe_teammate(0, 0, &points, &values).unwrap();
    assert_eq!(c.teammate_plans().count(), 0);
    assert_eq!(c.own_samples(), 0);
    assert_eq!(c.samples().len(), points.len());
    // A plan of a decision whose samples arrived is stale.
    assert!(!c.teammate_plan(&a.announce(&first).unwrap()).unwrap());
}

#[test]
fn a_plan_lapses_after_its_lifetime_when_its_samples_never_come() {
    let mut a = planner(5, 0);
    let mut b = planner(6, 1);
    let mut pose_a = Pose2::new(3_000.0, 3_000.0, 0.0);
    let plan = a.plan(pose_a).unwrap();
    b.teammate_plan(&a.announce(&plan).unwrap()).unwrap();
    // Robot 0 drops out: nothing more from it. Robot 1 plans on, and lets the plan go after
    // `plan_lifetime` of its own decisions.
    let lifetime = TeamSettings::default().plan_lifetime;
    let mut pose_b = Pose2::new(7_000.0, 7_000.0, 3.0);
    for decision in 0..lifetime + 1 {
        assert_eq!(b.teammate_plans().count(), usize::from(decision < lifetime));
        let next = b.plan(pose_b).unwrap();
        let points: Vec<[f64; 2]> = next.waypoints.iter().map(|p| [p.x, p.y]).collect();
        b.observe(&points, &vec![0.0; points.len()]).unwrap();
        pose_b = next.path.end();
    }
    assert_eq!(b.teammate_plans().count(), 0);
    assert_eq!(b.own_samples(), b.samples().len());
    pose_a = plan.path.end();
    assert!(a.plan(pose_a).is_ok());
}

#[test]
fn malformed_messages_are_refused_and_change_nothing() {
    let pose = Pose2::new(5_000.0, 5_000.0, 0.3);
    let mut a = planner(8, 0);
    let plan = a.plan(pose).unwrap();
    let good = a.announce(&plan).unwrap();
    let mut b = planner(8, 1);
    let twin = planner(8, 1);
    let mut bad = Vec::new();
    bad.push(Announcement {
        robot: 1,
        ..good.clone()
    });
    let mut nan = good.clone();
    nan.points[0][0] = f64::NAN;
    bad.push(nan);
    let mut outside = good.clone();
    outside.points[1][1] = 1e9;
    bad.push(outside);
    for message in &bad {
        let error = b.teammate_plan(message).unwrap_err();
        assert!(
            matches!(&error, SimError::InvalidConfig { key, .. } if key == "teammate_plan"),
            "{error}"
        );
    }
    assert!(matches!(
        b.observe_teammate(1, 0, &[[1.0, 1.0]], &[0.0]),
        Err(SimError::InvalidConfig { key, .. }) if key == "teammate"
    ));
    assert!(
        b.observe_teammate(0, 0, &[[f64::NAN, 1.0]], &[0.0])
            .is_err()
    );
    assert_eq!(b.teammate_plans().count(), 0);
    assert_eq!(b.samples(), twin.samples());
    let mut twin = twin;
    let (mine, theirs) = (b.plan(pose).unwrap(), twin.plan(pose).unwrap());
    assert_eq!(
        (mine.primitive, mine.waypoints),
        (theirs.primitive, theirs.waypoints)
    );
    // Only a robot of a team takes teammates' messages, and joins once.
    let mut lone = OnlinePlanner::new(
        &mission(200).validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        None,
        1,
    )
    .unwrap();
    assert!(lone.teammate_plan(&good).is_err());
    assert!(lone.announce(&plan).is_err());
    assert!(b.join_team(3, TeamSettings::default()).is_err());
    let settings = TeamSettings {
        plan_lifetime: 0,
        ..TeamSettings::default()
    };
    assert!(lone.join_team(3, settings).is_err());
}

#[test]
fn shared_plans_keep_two_robots_from_sampling_the_same_cells() {
    let world = world();
    let mission = mission(120);
    let starts = [start(4_000.0, 5_000.0, 0.0), start(4_000.0, 5_300.0, 0.0)];
    let mut together = 0.0;
    let mut apart = 0.0;
    for seed in 0..3 {
        let plans = run(
            &mission,
            &team(&starts, Sharing::PlansAndSamples),
            &world,
            seed,
        );
        let none = run(&mission, &team(&starts, Sharing::None), &world, seed);
        for outcome in [&plans, &none] {
            assert_eq!(
                outcome
                    .robots
                    .iter()
                    .map(|r| r.samples.len())
                    .sum::<usize>(),
                120
            );
        }
        assert!(none.robots.iter().all(|r| r.received == 0));
        together += plans.robots.iter().map(|r| r.overlap).sum::<f64>();
        apart += none.robots.iter().map(|r| r.overlap).sum::<f64>();
    }
    assert!(
        together < apart,
        "overlap with plans {together}, without {apart}"
    );
}

#[test]
fn the_link_delays_and_loses_messages_as_the_seed_says() {
    let world = world();
    let mission = mission(90);
    let starts = [
        start(2_000.0, 2_000.0, 0.0),
        start(8_000.0, 2_000.0, 3.0),
        start(5_000.0, 8_000.0, -1.5),
    ];
    let mut lossy = team(&starts, Sharing::PlansAndSamples);
    lossy.communication.loss = 0.3;
    lossy.communication.delay = 2;
    let first = run(&mission, &lossy, &world, 9);
    let again = run(&mission, &lossy, &world, 9);
    assert_eq!(first, again);
    let lost: usize = first.robots.iter().map(|r| r.lost).sum();
    let received: usize = first.robots.iter().map(|r| r.received).sum();
    assert!(
        lost > 0 && received > lost,
        "lost {lost}, received {received}"
    );
    // Every message lost: the robots still spend their shares, none waits for another.
    lossy.communication.loss = 1.0;
    let deaf = run(&mission, &lossy, &world, 9);
    assert!(
        deaf.robots
            .iter()
            .all(|r| r.received == 0 && r.samples.len() == 30)
    );
    let times: Vec<f64> = first.records.iter().map(|r| r.time).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let totals: Vec<usize> = first.records.iter().map(|r| r.metrics.samples).collect();
    assert!(totals.windows(2).all(|w| w[0] < w[1]) && *totals.last().unwrap() == 90);
}

#[test]
fn bad_teams_are_errors_naming_the_key() {
    let world = world();
    let mission = mission(60).validate().unwrap();
    let planner = pareto().validate().unwrap();
    let check = |team: &TeamConfig, key: &str| {
        let error = run_team_mission(&mission, team, &planner, &world, 1).unwrap_err();
        assert!(
            matches!(&error, SimError::InvalidConfig { key: k, .. } if k == key),
            "{key}: {error}"
        );
    };
    let good = team(
        &[start(1_000.0, 1_000.0, 0.0), start(9_000.0, 1_000.0, 0.0)],
        Sharing::Samples,
    );
    check(
        &TeamConfig {
            robots: Vec::new(),
            ..good.clone()
        },
        "team.robots",
    );
    let mut twins = good.clone();
    twins.robots[1].id = twins.robots[0].id;
    check(&twins, "team.robots[1].id");
    let mut outside = good.clone();
    outside.robots[1].start.x = -5.0;
    check(&outside, "team.robots[1].start");
    for loss in [-0.1, 1.5, f64::NAN] {
        let mut lossy = good.clone();
        lossy.communication.loss = loss;
        check(&lossy, "team.communication.loss");
    }
    let mut lapsing = good.clone();
    lapsing.planning.plan_lifetime = 0;
    check(&lapsing, "team.planning.plan_lifetime");
    for separation in [0.0, -3.0, f64::NAN] {
        let mut apart = good.clone();
        apart.min_separation = Some(separation);
        check(&apart, "team.min_separation");
    }
}

#[test]
fn a_start_on_land_is_an_error_naming_the_robot() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let field: pmcts_sim::config::FieldConfig = toml::from_str(&format!(
        "kind = \"grid\"\npath = {:?}\narray = \"tos\"\ncrop = {{ row = 216, col = 189, rows = 30, cols = 30 }}\nnormalise = true\n",
        data.join("nemo_sst_2015_01.nc")
    ))
    .unwrap();
    let config = WorldConfig {
        field,
        ..WorldConfig::default()
    };
    let world = World::build(&config.validate().unwrap(), 0).unwrap();
    let grid = world.grid();
    let land = (0..grid.len())
        .map(|cell| grid.centre(cell))
        .find(|&(x, y)| !world.is_observable(x, y))
        .expect("the crop has land");
    let robots = vec![
        TeamRobot {
            id: 0,
            start: start(3_000.0, 3_500.0, 0.0),
        },
        TeamRobot {
            id: 1,
            start: start(land.0, land.1, 0.0),
        },
    ];
    let team = TeamConfig {
        robots,
        ..TeamConfig::default()
    };
    let error = run_team_mission(
        &mission(40).validate().unwrap(),
        &team,
        &pareto().validate().unwrap(),
        &world,
        1,
    )
    .unwrap_err();
    assert!(matches!(&error, SimError::InvalidConfig { key, .. } if key == "team.robots[1].start"));
}

#[test]
fn a_minimum_separation_keeps_plans_off_a_teammates_plan_and_position() {
    let pose = Pose2::new(5_000.0, 5_000.0, 0.0);
    let mut a = planner(4, 0);
    let plan = a.plan(pose).unwrap();
    let announced = a.announce(&plan).unwrap();
    // Robot 1, 700 m north-west of robot 0 and heading east, with robot 0's plan (to the
    // south-east) and the last sample of robot 2, taken where robot 0 is.
    let near = Pose2::new(4_400.0, 5_400.0, 0.0);
    let separation = 350.0;
    let mut b = planner(5, 1);
    let mut free = planner(5, 1);
    for robot in [&mut b, &mut free] {
        robot.teammate_plan(&announced).unwrap();
        robot
            .observe_teammate(2, 0, &[[5_000.0, 5_000.0]], &[0.2])
            .unwrap();
        assert_eq!(robot.teammate_plans().count(), 1);
    }
    b.set_min_separation(Some(separation)).unwrap();
    let kept = b.plan(near).unwrap();
    let mut keep_out = announced.points.clone();
    keep_out.push([5_000.0, 5_000.0]);
    let distance = |p: &Pose2| {
        keep_out
            .iter()
            .map(|q| (q[0] - p.x).hypot(q[1] - p.y))
            .fold(f64::INFINITY, f64::min)
    };
    let nearest: Vec<f64> = kept.waypoints.iter().map(distance).collect();
    assert!(
        nearest.iter().all(|&d| d >= separation),
        "{:?} {nearest:?}",
        kept.motion
    );
    // Not vacuous: some primitives from that pose pass nearer, and the planner without the
    // check may take them.
    let admissible = |robot: &OnlinePlanner| {
        (0..robot.primitives().len())
            .filter(|&i| robot.safe_area().is_admissible(near, i))
            .count()
    };
    free.plan(near).unwrap();
    assert!(
        admissible(&b) < admissible(&free),
        "{} {}",
        admissible(&b),
        admissible(&free)
    );
    assert!(b.set_min_separation(Some(-1.0)).is_err());
    let mut lone = OnlinePlanner::new(
        &mission(200).validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        None,
        1,
    )
    .unwrap();
    assert!(lone.set_min_separation(Some(100.0)).is_err());
}

#[test]
fn a_team_keeping_apart_still_spends_its_budget() {
    let world = world();
    let mission = mission(60);
    let mut apart = team(
        &[start(3_000.0, 5_000.0, 0.0), start(7_000.0, 5_000.0, 3.1)],
        Sharing::PlansAndSamples,
    );
    apart.min_separation = Some(400.0);
    let outcome = run(&mission, &apart, &world, 2);
    assert!(outcome.robots.iter().all(|r| r.samples.len() == 30));
}
