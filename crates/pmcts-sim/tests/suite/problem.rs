//! `InformativePlanning`: rewards against independent computations, admissible actions, budget.

use std::time::Instant;

use pmcts_core::search::Problem;
use pmcts_env::{Extent, GaussianSource, GaussianSources};
use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
use pmcts_motion::{Pose2, Workspace};
use pmcts_sim::World;
use pmcts_sim::config::MissionConfig;
use pmcts_sim::primitives::PrimitiveTable;
use pmcts_sim::problem::{DecisionInputs, InformativePlanning, PlanningState, RewardKind};
use pmcts_sim::safety::SafeArea;
use proptest::prelude::*;

const SIDE: f64 = 10_000.0;

fn world() -> World {
    let extent = Extent::new(0.0, SIDE, 0.0, SIDE).unwrap();
    let sources = GaussianSources::new(
        extent,
        vec![
            GaussianSource::isotropic(3_000.0, 7_000.0, 1.0, 1_200.0),
            GaussianSource::isotropic(7_500.0, 2_500.0, 0.7, 900.0),
        ],
    )
    .unwrap();
    World::from_sources(sources, 30, 30).unwrap()
}

/// A GP with a few samples of the world, and its posterior over the world's grid.
fn posterior(world: &World) -> GridPosterior {
    let kernel = Kernel::isotropic(KernelKind::Rbf, 0.1, 1_000.0).unwrap();
    let points = [
        (2_000.0, 2_000.0),
        (3_000.0, 6_500.0),
        (5_000.0, 5_000.0),
        (8_000.0, 3_000.0),
    ];
    let inputs: Vec<f64> = points.iter().flat_map(|&(x, y)| [x, y]).collect();
    let targets: Vec<f64> = points
        .iter()
        .map(|&(x, y)| world.field().value(x, y))
        .collect();
    let gp = ExactGp::fit(kernel, 0.0025, &inputs, 2, &targets, FitOptions::default()).unwrap();
    GridPosterior::new(&gp, &world.planning_grid().centres()).unwrap()
}

fn workspace() -> Workspace {
    Workspace::new(0.0, SIDE, 0.0, SIDE).unwrap()
}

struct Fixture {
    world: World,
    table: PrimitiveTable,
    area: SafeArea,
    posterior: GridPosterior,
    mean: Vec<f64>,
    std_dev: Vec<f64>,
}

fn fixture() -> Fixture {
    let world = world();
    let table = PrimitiveTable::new(&MissionConfig::default()).unwrap();
    let area = SafeArea::new(&table, workspace(), world.surroundings().mask).unwrap();
    let posterior = posterior(&world);
    let mut mean = vec![0.0; world.planning_grid().len()];
    let mut std_dev = vec![0.0; world.planning_grid().len()];
    posterior.means(&mut mean);
    posterior.std_devs(&mut std_dev);
    Fixture {
        world,
        table,
        area,
        posterior,
        mean,
        std_dev,
    }
}

impl Fixture {
    fn problem(&self, reward: RewardKind, remaining: usize) -> InformativePlanning<'_> {
        let inputs = DecisionInputs {
            table: &self.table,
            planning: self.world.planning_grid(),
            area: &self.area,
            loitered: 0.0,
            posterior: &self.posterior,
            mean: &self.mean,
            std_dev: &self.std_dev,
            planned: None,
            samples_taken: 0,
            sample_budget: remaining,
            decision: 0,
            started: Instant::now(),
        };
        InformativePlanning::new(&inputs, reward, remaining)
    }

    /// The world sample points of `actions` from `pose`, as the robot would drive them.
    fn sample_cells(&self, pose: Pose2, actions: &[usize], remaining: usize) -> Vec<usize> {
        let robot = *self.table.library().robot();
        let grid = self.world.planning_grid();
        let mut pose = pose;
        let mut cells = Vec::new();
        for &action in actions {
            let path = self.table.library().path(pose, action).unwrap();
            let mut samples = Vec::new();
            robot.sample_along(&path, &mut samples);
            for sample in samples {
                if cells.len() < remaining {
                    cells.push(grid.cell_of(sample.x, sample.y));
                }
            }
            pose = path.end();
        }
        cells
    }
}

/// Runs a trajectory through the problem; returns per-step rewards and the final state.
fn roll(
    problem: &mut InformativePlanning<'_>,
    root: PlanningState,
    actions: &[usize],
) -> (Vec<Vec<f64>>, PlanningState) {
    problem.begin_trajectory(&root);
    let mut state = root;
    let mut rewards = Vec::new();
    for action in actions {
        let mut reward = vec![0.0; problem.n_objectives()];
        state = problem.step(&state, action, &mut reward);
        rewards.push(reward);
    }
    (rewards, state)
}

#[test]
fn variance_reduction_increments_sum_to_the_exact_reduction_of_the_trajectory() {
    let fixture = fixture();
    let root_pose = Pose2::new(4_000.0, 4_000.0, 0.3);
    let actions = [7, 2, 12, 7];
    let mut problem = fixture.problem(RewardKind::Pareto, 1_000);
    let (rewards, _) = roll(&mut problem, PlanningState::root(root_pose), &actions);
    let information: f64 = rewards.iter().map(|r| r[0]).sum();
    let hotspot: f64 = rewards.iter().map(|r| r[1]).sum();

    // Independent check: condition a copy of the grid posterior on the same cells with the
    // same noise, and compare the drop in total variance.
    let cells = fixture.sample_cells(root_pose, &actions, usize::MAX);
    assert!(cells.len() >= 12, "the trajectory takes samples");
    let mut conditioned = fixture.posterior.clone();
    let before = conditioned.total_variance();
    for &cell in &cells {
        conditioned.observe_grid(cell, 0.0).unwrap();
    }
    let exact = before - conditioned.total_variance();
    assert!(exact > 0.0);
    assert!(
        (information - exact).abs() <= 1e-9 * exact.max(1.0),
        "sum of increments {information} vs exact reduction {exact}"
    );
    let expected_hotspot: f64 = cells.iter().map(|&cell| fixture.mean[cell]).sum();
    assert!((hotspot - expected_hotspot).abs() < 1e-9);

    // Every increment is non-negative and the later steps of a trajectory that revisits a
    // place gain less than the first visit.
    assert!(rewards.iter().all(|r| r[0] >= 0.0));
    assert!(rewards[3][0] < rewards[0][0] || rewards[3][0] == 0.0);

    // begin_trajectory resets the scratch: the same trajectory again gives the same rewards.
    let (again, _) = roll(&mut problem, PlanningState::root(root_pose), &actions);
    assert_eq!(again, rewards);
}

#[test]
fn every_reward_kind_matches_its_definition() {
    let fixture = fixture();
    let root = PlanningState::root(Pose2::new(6_000.0, 5_000.0, 2.0));
    let actions = [3, 10];
    let cells = fixture.sample_cells(root.pose, &actions, usize::MAX);
    let mut pareto = fixture.problem(RewardKind::Pareto, 1_000);
    let (pareto_rewards, _) = roll(&mut pareto, root, &actions);
    let information: f64 = pareto_rewards.iter().map(|r| r[0]).sum();
    let hotspot: f64 = pareto_rewards.iter().map(|r| r[1]).sum();

    let cases: Vec<(RewardKind, f64)> = vec![
        (RewardKind::Information, information),
        (
            RewardKind::Ucb { beta_sqrt: 2.5 },
            cells
                .iter()
                .map(|&c| fixture.mean[c] + 2.5 * fixture.std_dev[c])
                .sum(),
        ),
        (
            RewardKind::WeightedSum {
                weights: [0.25, 2.0],
                scales: [3.0, 0.5],
            },
            0.25 * information / 3.0 + 2.0 * hotspot / 0.5,
        ),
    ];
    for (kind, expected) in cases {
        let mut problem = fixture.problem(kind, 1_000);
        assert_eq!(problem.n_objectives(), 1);
        let (rewards, _) = roll(&mut problem, root, &actions);
        let total: f64 = rewards.iter().map(|r| r[0]).sum();
        assert!(
            (total - expected).abs() <= 1e-9 * expected.abs().max(1.0),
            "{kind:?}: {total} vs {expected}"
        );
    }
    assert_eq!(pareto.n_objectives(), 2);
}

#[test]
fn trajectories_stop_at_the_remaining_budget() {
    let fixture = fixture();
    let root = PlanningState::root(Pose2::new(5_000.0, 5_000.0, 0.0));
    let remaining = 9;
    let mut problem = fixture.problem(RewardKind::Pareto, remaining);
    assert!(!problem.is_terminal(&root));
    // The longest primitives take 7 samples each: the second one is cut at 9.
    let long = 2;
    let (rewards, state) = roll(&mut problem, root, &[long, long]);
    assert_eq!(state.samples, 9);
    assert_eq!(state.depth, 2);
    assert!(problem.is_terminal(&state));
    let cells = fixture.sample_cells(root.pose, &[long, long], remaining);
    assert_eq!(cells.len(), 9);
    let hotspot: f64 = rewards.iter().map(|r| r[1]).sum();
    let expected: f64 = cells.iter().map(|&c| fixture.mean[c]).sum();
    assert!((hotspot - expected).abs() < 1e-9);
    // The end pose follows the primitives even when sampling stopped.
    let path = fixture.table.library().path(root.pose, long).unwrap();
    let second = fixture.table.library().path(path.end(), long).unwrap();
    assert!(state.pose.distance(second.end()) < 1e-6);
}

#[test]
fn actions_are_the_primitives_that_stay_in_the_workspace() {
    let fixture = fixture();
    let problem = fixture.problem(RewardKind::Information, 100);
    let library = fixture.table.library();
    let cases = [
        (Pose2::new(5_000.0, 5_000.0, 0.7), 15),
        (Pose2::new(9_700.0, 5_000.0, 0.0), 0),
        (Pose2::new(9_300.0, 5_000.0, 0.0), 1),
        (Pose2::new(200.0, 200.0, std::f64::consts::PI), 0),
    ];
    for (pose, at_most) in cases {
        let mut actions = Vec::new();
        problem.actions(&PlanningState::root(pose), &mut actions);
        let mut reference = Vec::new();
        library.primitives_from(pose, &workspace(), &mut reference);
        // The paper's rule (samples in the workspace), less the primitives that end where no
        // loiter circle fits: the lookahead, on unmasked worlds too.
        let reference: Vec<usize> = reference
            .iter()
            .map(|p| p.index)
            .filter(|&index| {
                let end = library.path(pose, index).unwrap().end();
                fixture.area.loiter_turn(end).is_some()
            })
            .collect();
        assert_eq!(actions, reference, "pose {pose:?}");
        if at_most == 15 {
            assert_eq!(actions.len(), 15);
        } else {
            assert!(actions.len() < 15, "pose {pose:?} offers {}", actions.len());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn reduction_is_non_negative_and_bounded_by_the_total_variance(
        x in 1_500.0..8_500.0f64,
        y in 1_500.0..8_500.0f64,
        theta in -3.2..3.2f64,
        actions in proptest::collection::vec(0usize..15, 1..6),
    ) {
        let fixture = fixture();
        let mut problem = fixture.problem(RewardKind::Pareto, 1_000);
        let (rewards, state) = roll(&mut problem, PlanningState::root(Pose2::new(x, y, theta)), &actions);
        let total: f64 = rewards.iter().map(|r| r[0]).sum();
        prop_assert!(rewards.iter().all(|r| r[0] >= -1e-12));
        prop_assert!(total <= fixture.posterior.total_variance() + 1e-9);
        prop_assert_eq!(state.depth as usize, actions.len());
        let expected_samples = fixture.sample_cells(Pose2::new(x, y, theta), &actions, usize::MAX).len();
        prop_assert_eq!(state.samples as usize, expected_samples);
    }
}
