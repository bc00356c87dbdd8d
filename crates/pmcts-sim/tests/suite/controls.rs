//! The mission-side controls of the planners' biases: the prior mean, the normalisation floor,
//! the tree's depth in samples, the root rule of the most-informative phase, information over
//! observable cells only, and the count of early-ended trajectories.

use crate::common::{pareto, quick_mission, run_valid};
use pmcts_motion::Pose2;
use pmcts_sim::SimError;
use pmcts_sim::config::{
    InformationCells, InformativeRoot, MissionConfig, ParetoChooser, PlannerConfig, PriorMeanConfig,
};
use pmcts_sim::online::OnlinePlanner;
use pmcts_sim::world::{CellMask, GridSpec};

fn area() -> GridSpec {
    GridSpec::over(30, 30, 10_000.0, 10_000.0)
}

fn key_of(error: &SimError) -> String {
    match error {
        SimError::InvalidConfig { key, .. } => key.clone(),
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn bad_control_values_name_their_key_and_nothing_runs() {
    type Edit = fn(&mut MissionConfig);
    let cases: [(Edit, &str); 5] = [
        (
            |m| m.gp.prior_mean = PriorMeanConfig::Constant(f64::NAN),
            "mission.gp.prior_mean",
        ),
        (
            |m| {
                m.gp.prior_mean = PriorMeanConfig::Constant(0.5);
                m.gp.normalize_output = true;
            },
            "mission.gp.prior_mean",
        ),
        (
            |m| m.search.normalization_floor.value = -1.0,
            "mission.search.normalization_floor.value",
        ),
        (
            |m| m.search.normalization_floor.information = f64::INFINITY,
            "mission.search.normalization_floor.information",
        ),
        (
            |m| m.search.max_tree_samples = Some(0),
            "mission.search.max_tree_samples",
        ),
    ];
    for (edit, key) in cases {
        let mut mission = MissionConfig::default();
        edit(&mut mission);
        assert_eq!(key_of(&mission.validate().unwrap_err()), key);
        // The one way to a planner, validation first, stops there.
        let error = mission
            .validate()
            .and_then(|mission| {
                OnlinePlanner::new(&mission, &pareto().validate()?, area(), None, 1)
            })
            .unwrap_err();
        assert_eq!(key_of(&error), key);
    }
    for (text, expected) in [
        ("[gp]\nprior_mean = \"median\"", "prior_mean"),
        (
            "[search]\ninformative_root = \"luckiest\"",
            "informative_root",
        ),
        (
            "[search]\ninformation_cells = \"land\"",
            "information_cells",
        ),
        (
            "[search]\nnormalization_floor = { hotspot = 1.0 }",
            "hotspot",
        ),
    ] {
        let message = toml::from_str::<MissionConfig>(text)
            .unwrap_err()
            .to_string();
        assert!(message.contains(expected), "{text}: {message}");
    }
    let parsed: MissionConfig = toml::from_str(
        "[gp]\nprior_mean = { constant = 0.25 }\n[search]\nmax_tree_samples = 10\n\
         normalization_floor = { value = 1.0 }",
    )
    .unwrap();
    assert_eq!(parsed.gp.prior_mean, PriorMeanConfig::Constant(0.25));
    assert_eq!(parsed.search.max_tree_samples, Some(10));
    assert_eq!(parsed.search.normalization_floor.value, 1.0);
    assert_eq!(parsed.search.normalization_floor.information, 0.0);
}

#[test]
fn the_prior_mean_is_what_the_map_shows_far_from_the_samples() {
    // Three readings of 0.8 in one corner: far away, the map shows the prior mean.
    let far = |prior| {
        let mut mission = quick_mission(50, 1000);
        mission.gp.prior_mean = prior;
        let mut online = OnlinePlanner::new(
            &mission.validate().unwrap(),
            &pareto().validate().unwrap(),
            area(),
            None,
            2,
        )
        .unwrap();
        online
            .observe(&[[500.0, 500.0], [700.0, 500.0], [500.0, 700.0]], &[0.8; 3])
            .unwrap();
        let mut mean = vec![0.0; 900];
        online.posterior().means(&mut mean);
        mean[899]
    };
    assert!(far(PriorMeanConfig::Zero).abs() < 1e-6);
    assert!((far(PriorMeanConfig::SampleMean) - 0.8).abs() < 1e-6);
    assert!((far(PriorMeanConfig::Constant(0.3)) - 0.3).abs() < 1e-6);
}

/// A Pareto planner in its most-informative phase, and the plan it makes at the world's centre.
fn informative_plan(root: InformativeRoot, seed: u64) -> pmcts_sim::online::Plan {
    let mut mission = quick_mission(150, 1000);
    mission.search.informative_root = root;
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::MostInformativeFirst(1000),
    };
    let mut online = OnlinePlanner::new(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        area(),
        None,
        seed,
    )
    .unwrap();
    online
        .observe(&[[5000.0, 5000.0], [5200.0, 5000.0]], &[0.4, 0.5])
        .unwrap();
    online.plan(Pose2::new(5000.0, 5000.0, 0.3)).unwrap()
}

#[test]
fn the_informative_phase_takes_the_root_rule_it_is_given() {
    let mut differed = false;
    for seed in 0..6 {
        let visited = informative_plan(InformativeRoot::MostVisited, seed);
        let front = &visited.pareto_front;
        let most = front
            .iter()
            .map(|&index| visited.root[index].n_visits)
            .max()
            .unwrap();
        let chosen = visited
            .root
            .iter()
            .find(|child| Some(child.action) == visited.primitive)
            .unwrap();
        assert!(
            front
                .iter()
                .any(|&i| visited.root[i].action == chosen.action)
        );
        assert_eq!(
            chosen.n_visits, most,
            "seed {seed}: not the most visited of the front"
        );

        let largest = informative_plan(InformativeRoot::LargestMean, seed);
        let best = largest
            .pareto_front
            .iter()
            .map(|&index| &largest.root[index])
            .max_by(|a, b| a.mean_return[0].total_cmp(&b.mean_return[0]))
            .unwrap();
        assert_eq!(largest.primitive, Some(best.action), "seed {seed}");
        differed |= largest.primitive != visited.primitive;
    }
    assert!(differed, "the two rules chose alike on every seed");
}

#[test]
fn trajectories_that_end_early_are_counted_near_the_edge() {
    let plan_at = |pose| {
        let mut online = OnlinePlanner::new(
            &quick_mission(200, 1000).validate().unwrap(),
            &pareto().validate().unwrap(),
            area(),
            None,
            4,
        )
        .unwrap();
        online.plan(pose).unwrap()
    };
    // Heading out of the south-west corner, many 20-sample futures run out of room.
    let corner = plan_at(Pose2::new(1500.0, 1500.0, -2.4));
    assert!(corner.early_ends > 0, "{}", corner.early_ends);
    assert!(corner.early_ends <= corner.iterations);
    let centre = plan_at(Pose2::new(5000.0, 5000.0, 0.0));
    assert!(centre.early_ends < corner.early_ends);
}

#[test]
fn information_over_observable_cells_leaves_masked_cells_out() {
    // The western half is land: with information over observable cells only, the root's mean
    // variance reductions are smaller (variance removed on land no longer counts).
    let grid = area();
    let allowed: Vec<bool> = (0..grid.len()).map(|cell| cell % 30 >= 15).collect();
    let mask = CellMask::new(grid, allowed).unwrap();
    let plan = |cells| {
        let mut mission = quick_mission(200, 1000);
        mission.search.information_cells = cells;
        let planner = PlannerConfig::InformationMcts { name: None };
        let mut online = OnlinePlanner::new(
            &mission.validate().unwrap(),
            &planner.validate().unwrap(),
            grid,
            Some(&mask),
            6,
        )
        .unwrap();
        online.plan(Pose2::new(5600.0, 5000.0, 1.5)).unwrap()
    };
    let observable = plan(InformationCells::Observable);
    let all = plan(InformationCells::All);
    let best = |plan: &pmcts_sim::online::Plan| {
        plan.root
            .iter()
            .map(|child| child.mean_return[0])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(
        best(&observable) < best(&all),
        "{} vs {}",
        best(&observable),
        best(&all)
    );
    assert!(best(&observable) > 0.0);
}

#[test]
fn without_a_mask_no_admissible_primitive_ends_where_the_robot_is_stuck() {
    use pmcts_motion::Workspace;
    use pmcts_sim::primitives::PrimitiveTable;
    use pmcts_sim::safety::SafeArea;

    let table = PrimitiveTable::new(&MissionConfig::default()).unwrap();
    let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).unwrap();
    let mut area = SafeArea::new(&table, workspace, None).unwrap();
    // Poses within 1.5 km of the edge, at every heading: count the admissible primitives whose
    // end has no safe loiter circle (a dead end: the next decision has nothing to do).
    let dead_ends = |area: &SafeArea| {
        let (mut admissible, mut dead) = (0, 0);
        for i in 0..60 {
            for j in 0..24 {
                let along = 250.0 + 9_500.0 * f64::from(i) / 59.0;
                let inward = 1_500.0 * f64::from(i % 6) / 5.0 + 30.0;
                let theta = std::f64::consts::TAU * f64::from(j) / 24.0;
                for pose in [
                    Pose2::new(along, inward, theta),
                    Pose2::new(10_000.0 - inward, along, theta),
                ] {
                    for index in 0..table.len() {
                        if area.is_admissible(pose, index) {
                            admissible += 1;
                            let end = table.library().path(pose, index).unwrap().end();
                            dead += usize::from(area.loiter_turn(end).is_none());
                        }
                    }
                }
            }
        }
        (admissible, dead)
    };
    let (admissible, dead) = dead_ends(&area);
    assert!(admissible > 1000, "{admissible}");
    assert_eq!(
        dead, 0,
        "with the lookahead (the default) no primitive ends in a dead end"
    );
    area.set_lookahead(false);
    let (_, dead) = dead_ends(&area);
    assert!(
        dead > 0,
        "the paper's rule (no lookahead without a mask) allows dead ends"
    );
}

#[test]
fn missions_on_compact_worlds_with_a_zero_prior_do_not_end_stuck() {
    // The setting in which half of Pareto MCTS's missions ended stuck at the workspace's edge
    // before the lookahead applied without a mask.
    use pmcts_sim::World;
    use pmcts_sim::config::{FieldConfig, SyntheticConfig, WorldConfig};
    use pmcts_sim::record::MissionEnd;

    let world_config = WorldConfig {
        field: FieldConfig::Synthetic(SyntheticConfig {
            spread: [300.0, 700.0],
            ..SyntheticConfig::default()
        }),
        ..WorldConfig::default()
    };
    let mut mission = MissionConfig {
        sample_budget: 200,
        ..MissionConfig::default()
    };
    mission.gp.prior_mean = PriorMeanConfig::Zero;
    mission.search.iterations = 150;
    // Without it, seed 4 ends stuck at decision 9, heading out of the south-west corner.
    for seed in 0..6 {
        let world = World::build(&world_config.validate().unwrap(), seed).unwrap();
        let outcome = run_valid(&mission, &pareto(), &world, seed);
        assert_eq!(outcome.end, MissionEnd::BudgetSpent, "seed {seed}");
        assert_eq!(outcome.samples.len(), 200, "seed {seed}");
    }
}
