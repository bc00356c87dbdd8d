//! The decision benchmarks' fixture: the paper's synthetic world, a GP on seeded samples and
//! its posterior over the planning grid, shared by `benches/sim.rs` and `benches/limits.rs`.

use std::time::Instant;

use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
use pmcts_motion::Workspace;
use pmcts_sim::World;
use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig, WorldConfig};
use pmcts_sim::primitives::PrimitiveTable;
use pmcts_sim::problem::DecisionInputs;
use pmcts_sim::safety::SafeArea;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// The paper's synthetic world (seed 7), `n` noisy samples at seeded random positions, the GP
/// on them (RBF, the mission's default hyperparameters) and its posterior over the grid.
#[derive(Debug)]
pub struct Fixture {
    /// The world (seed 7, default configuration).
    pub world: World,
    /// The default mission's primitives.
    pub table: PrimitiveTable,
    /// The open-water admissibility rules over the 10 km workspace.
    pub area: SafeArea,
    /// The default mission with 1000 iterations per decision.
    pub mission: MissionConfig,
    /// The GP's posterior over the planning grid.
    pub posterior: GridPosterior,
    /// Its mean per planning cell.
    pub mean: Vec<f64>,
    /// Its standard deviation per planning cell.
    pub std_dev: Vec<f64>,
    /// The samples' positions (x, y pairs).
    pub inputs: Vec<f64>,
    /// The samples' noisy values.
    pub targets: Vec<f64>,
}

/// The three MCTS planners the decision benchmarks time: Pareto MCTS (uniform chooser),
/// Information MCTS and UCB MCTS (`delta` 0.1, `beta_scale` 1).
pub fn mcts_planners() -> [PlannerConfig; 3] {
    [
        PlannerConfig::ParetoMcts {
            name: None,
            chooser: ParetoChooser::Uniform,
        },
        PlannerConfig::InformationMcts { name: None },
        PlannerConfig::UcbMcts {
            name: None,
            delta: 0.1,
            beta_scale: 1.0,
        },
    ]
}

/// A uniform value in [0, 1) from 53 random bits.
pub fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// The fixture with `n_samples` samples in the GP.
pub fn fixture(n_samples: usize) -> Fixture {
    let world =
        World::build(&WorldConfig::default().validate().expect("valid"), 7).expect("default world");
    let mut mission = MissionConfig::default();
    mission.search.iterations = 1000;
    mission.sample_budget = n_samples + 1000;
    let table = PrimitiveTable::new(&mission).expect("default primitives");
    let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).expect("workspace");
    let area = SafeArea::new(&table, workspace, None).expect("area");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut inputs = Vec::with_capacity(2 * n_samples);
    let mut targets = Vec::with_capacity(n_samples);
    for _ in 0..n_samples {
        let (x, y) = (10_000.0 * uniform(&mut rng), 10_000.0 * uniform(&mut rng));
        inputs.extend([x, y]);
        targets.push(world.field().value(x, y) + 0.05 * (uniform(&mut rng) - 0.5));
    }
    let gp_config = &mission.gp;
    let kernel = Kernel::isotropic(
        KernelKind::Rbf,
        gp_config.signal_variance,
        gp_config.length_scale,
    )
    .expect("valid kernel");
    let gp = ExactGp::fit(
        kernel,
        gp_config.noise_variance,
        &inputs,
        2,
        &targets,
        FitOptions::default(),
    )
    .expect("GP fit");
    let posterior =
        GridPosterior::new(&gp, &world.planning_grid().centres()).expect("grid posterior");
    let mut mean = vec![0.0; posterior.n_points()];
    let mut std_dev = vec![0.0; posterior.n_points()];
    posterior.means(&mut mean);
    posterior.std_devs(&mut std_dev);
    Fixture {
        world,
        table,
        area,
        mission,
        posterior,
        mean,
        std_dev,
        inputs,
        targets,
    }
}

impl Fixture {
    /// The inputs of a decision at `n_samples` samples (the decision number a mission taking 7
    /// samples per primitive would be at).
    pub fn inputs(&self, n_samples: usize) -> DecisionInputs<'_> {
        DecisionInputs {
            table: &self.table,
            planning: self.world.planning_grid(),
            area: &self.area,
            loitered: 0.0,
            posterior: &self.posterior,
            mean: &self.mean,
            std_dev: &self.std_dev,
            planned: None,
            samples_taken: n_samples,
            sample_budget: self.mission.sample_budget,
            decision: n_samples / 7,
            // An iteration budget never reads the clock.
            started: Instant::now(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::instruction_set;
    use pmcts_motion::Pose2;
    use pmcts_sim::planner::Decider;
    use pmcts_test_support::Digest;

    /// The digests of the decisions below, `(instruction set, all the bits, the discrete parts
    /// only)`, one line per instruction set they were recorded on. faer and the conditioner pick
    /// their vector kernels at run time, and the width of a reduction can change the last bits
    /// of a gain (docs/architecture.md, "Randomness and determinism"); over 1000 iterations a
    /// last bit can decide a selection, so the visits and choices differ between instruction
    /// sets too, not only the mean returns. AVX-512: as first committed (`0d5270b`). AVX2 + FMA:
    /// recorded with the code of `0d5270b` as well, on an AMD EPYC (Zen 3).
    const EXPECTED: [(&str, u64, u64); 2] = [
        ("AVX-512", 0xbe0f_5678_b344_919d, 0x41ed_b020_a10f_3e38),
        ("AVX2 + FMA", 0xeae3_c65e_ca33_920c, 0x52e6_ffb5_3526_28e7),
    ];

    /// Three decisions of each MCTS planner on the benchmark fixture (1000 samples in the GP,
    /// the default 20-sample horizon, 1000 iterations), their choices folded into two digests:
    /// one of every bit (primitive, iterations, the root children's visits and mean returns,
    /// the Pareto set, the conditioning work) and one of the discrete parts.
    fn decision_digests() -> (u64, u64) {
        let fixture = fixture(1000);
        let planners = mcts_planners();
        let poses = [
            Pose2::new(5_000.0, 5_000.0, 0.4),
            Pose2::new(1_500.0, 8_000.0, -1.2),
            Pose2::new(8_500.0, 2_000.0, 2.9),
        ];
        let (mut bits, mut discrete) = (Digest::new(), Digest::new());
        for planner_config in &planners {
            let mut decider = Decider::new(
                &planner_config.validate().expect("valid"),
                &fixture.mission.validate().expect("valid"),
                fixture.world.grid(),
            )
            .expect("planner");
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            for (index, &pose) in poses.iter().enumerate() {
                let inputs = fixture.inputs(1000 + 7 * index);
                let choice = decider.decide(&inputs, pose, &mut rng).expect("decision");
                for digest in [&mut bits, &mut discrete] {
                    digest.word(choice.primitive.map_or(u64::MAX, |p| p as u64));
                    digest.word(choice.iterations);
                    digest.word(choice.early_ends);
                    digest.word(choice.conditioning.candidates);
                    digest.word(choice.conditioning.row_multiply_adds);
                    for child in &choice.root {
                        digest.word(child.action as u64);
                        digest.word(child.n_visits);
                    }
                    for &member in &choice.pareto_front {
                        digest.word(member as u64);
                    }
                }
                for child in &choice.root {
                    for &value in &child.mean_return {
                        bits.float(value);
                    }
                }
            }
        }
        (bits.value(), discrete.value())
    }

    /// The decisions keep their results: a change of the planner's or the conditioner's code
    /// that is meant to be faster must give the same bits. If results are meant to change,
    /// replace [`EXPECTED`] by the values the failure prints, in the commit that explains why.
    /// On an instruction set with no recorded line, the decisions must at least repeat their
    /// bits from the same seeds.
    #[test]
    fn decisions_keep_their_bits() {
        let (bits, discrete) = decision_digests();
        let here = instruction_set();
        if let Some(&(_, expected_bits, expected_discrete)) =
            EXPECTED.iter().find(|(set, ..)| *set == here)
        {
            assert_eq!(
                (discrete, bits),
                (expected_discrete, expected_bits),
                "the decisions changed on {here}: discrete parts {discrete:#018x}, \
                 bits {bits:#018x}"
            );
        } else {
            eprintln!(
                "notice: no digest recorded for {here}; checked only that the decisions repeat \
                 their bits"
            );
            assert_eq!(
                decision_digests(),
                (bits, discrete),
                "the decisions did not repeat"
            );
        }
    }
}
