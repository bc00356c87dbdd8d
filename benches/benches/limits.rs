//! The two decisions against the lower bounds their work implies on this machine, measured in
//! one run (`cargo bench -p pmcts-benches --bench limits`, or `cargo xtask bench limits`):
//!
//! - **the core search** on the fixed-map hotspot problem (1000 iterations, as
//!   `benches/core.rs`, open loop and closed loop, which keeps the tree nodes' poses and steps
//!   fewer primitives): every point of a trajectory needs the heading and position of the point
//!   before, so the search takes at least (points stepped) x (the latency of one step of that
//!   recurrence, measured here alone: a rotation and an addition on a turning primitive, the
//!   addition alone on a straight one, which skips the identity rotation);
//! - **the informative decision** (Pareto MCTS, the default 20-sample horizon, 1000
//!   iterations, 1000 samples in the GP, 30 x 30 planning grid, as `benches/sim.rs`): the row
//!   updates of its sequential conditioning do `sum_j j m` fused multiply-adds, then `m`
//!   multiplies (the scaling by `1 / pivot`) and `m` multiply-adds (the squares of the gain)
//!   per candidate, each taking an FMA unit's slot, and must read
//!   the earlier rows of each step's candidates at least once per step (a step's cells are
//!   added together, and the rows among them can stay in registers: `shared_row_reads` of
//!   `Choice::conditioning`), from the L2 cache (a 20-sample trajectory's rows are about
//!   144 KB), and one covariance column of `m` values from the 6.5 MB covariance per
//!   candidate; the bound is the largest of the times those take at the measured FMA peak and
//!   read bandwidths;
//! - **the decision's conditioning taken apart** (`limits/row_update`): the cost of a candidate
//!   with no earlier rows (its column's scaling and squares) and the cost of each earlier row,
//!   for one and two new rows a call, each against its own bound, so that a change to the row
//!   kernel can be judged by the part it changes.
//!
//! Each figure is printed with its percent of the bound (bound / measured time): the figure of
//! merit, comparable across CPUs where milliseconds are not. See `docs/performance.md`.

use std::hint::black_box;
use std::time::Instant;

use pmcts_benches::decision::fixture;
use pmcts_benches::hotspot::{
    FixedMapHotspot, Pose, STEPS_PER_PRIMITIVE, StraightRollout, benchmark_case,
};
use pmcts_benches::machine::{
    best_seconds, fma_peak_gflops, print_machine, read_bandwidth_gbs, rotation_step_ns,
    straight_step_ns,
};
use pmcts_core::chooser::Uniform;
use pmcts_core::search::{NoClock, Problem, Search, SearchConfig, StateStore, StateStoreFor};
use pmcts_gp::SequentialConditioner;
use pmcts_motion::Pose2;
use pmcts_sim::config::{ParetoChooser, PlannerConfig};
use pmcts_sim::planner::Decider;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// Timed repetitions of each decision; the median is reported.
const REPEATS: usize = 31;

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// The machine's figures the bounds are stated in.
struct Machine {
    peak_gflops: f64,
    l2_gbs: f64,
    covariance_gbs: f64,
    step_ns: f64,
    straight_ns: f64,
}

fn measure_machine() -> Machine {
    let machine = Machine {
        peak_gflops: fma_peak_gflops(),
        // A buffer the size of a long trajectory's rows (L2), and one the size of the 900 x 900
        // covariance of the planning grid.
        l2_gbs: read_bandwidth_gbs(256 << 10),
        covariance_gbs: read_bandwidth_gbs(900 * 900 * 8),
        step_ns: rotation_step_ns(),
        straight_ns: straight_step_ns(),
    };
    println!(
        "one core: FMA peak {:.1} GFlop/s; read bandwidth {:.1} GB/s from 256 KiB (L2), \
         {:.1} GB/s from 6.5 MB (the covariance); hotspot step recurrence {:.2} ns per \
         turning step, {:.2} ns per straight one",
        machine.peak_gflops,
        machine.l2_gbs,
        machine.covariance_gbs,
        machine.step_ns,
        machine.straight_ns
    );
    machine
}

/// The hotspot problem with a count of the primitives it steps, turning and straight on (for
/// the bound only: the timed searches run the problem itself).
struct Counting {
    problem: FixedMapHotspot,
    turning: u64,
    straight: u64,
}

impl Problem for Counting {
    type State = Pose;
    type Action = u8;

    fn n_objectives(&self) -> usize {
        self.problem.n_objectives()
    }

    fn actions(&self, state: &Pose, actions: &mut Vec<u8>) {
        self.problem.actions(state, actions);
    }

    fn step(&mut self, state: &Pose, action: &u8, reward: &mut [f64]) -> Pose {
        if self.problem.goes_straight_on(state, *action) {
            self.straight += 1;
        } else {
            self.turning += 1;
        }
        self.problem.step(state, action, reward)
    }
}

/// The core search of [`benchmark_case`] with `new_search` (open or closed loop, named `loop_kind`).
fn core_search<N>(machine: &Machine, loop_kind: &str, new_search: fn(SearchConfig) -> Search<u8, N>)
where
    N: StateStore + StateStoreFor<Pose>,
{
    let (mut problem, root, config) = benchmark_case(1000);
    let mut search = new_search(config);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut run = |problem: &mut FixedMapHotspot| {
        search.reset();
        black_box(search.run_with(
            problem,
            &root,
            &mut Uniform,
            &mut StraightRollout,
            &NoClock,
            &mut rng,
        ));
    };
    run(&mut problem);
    let times: Vec<f64> = (0..REPEATS)
        .map(|_| best_seconds(1, || run(&mut problem)))
        .collect();
    let measured = median(times);
    let mut counting = Counting {
        problem: benchmark_case(1000).0,
        turning: 0,
        straight: 0,
    };
    let _ = new_search(config).run_with(
        &mut counting,
        &root,
        &mut Uniform,
        &mut StraightRollout,
        &NoClock,
        &mut ChaCha8Rng::seed_from_u64(4),
    );
    let per_primitive = STEPS_PER_PRIMITIVE as f64;
    let (turning, straight) = (counting.turning, counting.straight);
    let points = (turning + straight) * STEPS_PER_PRIMITIVE as u64;
    let bound = per_primitive
        * (turning as f64 * machine.step_ns + straight as f64 * machine.straight_ns)
        * 1e-9;
    println!(
        "core search, fixed-map hotspot, 1000 iterations, {loop_kind}: {:.3} ms (median of \
         {REPEATS}); {points} points stepped ({turning} turning and {straight} straight \
         primitives), bound {:.3} ms: {:.0}% of the bound",
        measured * 1e3,
        bound * 1e3,
        100.0 * bound / measured
    );
}

fn informative_decision(machine: &Machine) {
    let fixture = fixture(1000);
    let planner_config = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    let mut decider = Decider::new(
        &planner_config.validate().expect("valid"),
        &fixture.mission.validate().expect("valid"),
        fixture.world.grid(),
    )
    .expect("planner");
    let inputs = fixture.inputs(1000);
    let pose = Pose2::new(5_000.0, 5_000.0, 0.4);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut work = None;
    let times: Vec<f64> = (0..=REPEATS)
        .map(|_| {
            let start = Instant::now();
            let choice = decider.decide(&inputs, pose, &mut rng).expect("decision");
            let seconds = start.elapsed().as_secs_f64();
            work = Some(choice.conditioning);
            seconds
        })
        .skip(1)
        .collect();
    let measured = median(times);
    let work = work.expect("decisions ran");
    let m = fixture.posterior.n_points() as f64;
    let multiply_adds = work.row_multiply_adds as f64;
    // The FMA peak counts two flops a slot; a multiply takes a slot as well.
    let slot_seconds = 2.0 / (machine.peak_gflops * 1e9);
    let row_arithmetic = multiply_adds * slot_seconds;
    let scaling_and_squares = 2.0 * work.candidates as f64 * m * slot_seconds;
    let flops = row_arithmetic + scaling_and_squares;
    let row_reads = work.shared_row_reads as f64;
    let loads = row_reads * 8.0 / (machine.l2_gbs * 1e9)
        + work.candidates as f64 * m * 8.0 / (machine.covariance_gbs * 1e9);
    let bound = flops.max(loads);
    println!(
        "informative decision, Pareto MCTS, 20-sample horizon, 1000 iterations, n = 1000, \
         {m} cells: {:.2} ms (median of {REPEATS}); {} candidates, {:.1} M row multiply-adds, \
         {:.1} M row values read at least (once per step); bound {:.2} ms ({} bound; \
         arithmetic {:.2} ms, of which the rows' scaling and squares {:.2} ms; loads {:.2} ms): \
         {:.0}% of the bound ({:.0}% of the row multiply-adds' {:.2} ms alone)",
        measured * 1e3,
        work.candidates,
        multiply_adds / 1e6,
        row_reads / 1e6,
        bound * 1e3,
        if loads >= flops { "load" } else { "arithmetic" },
        flops * 1e3,
        scaling_and_squares * 1e3,
        loads * 1e3,
        100.0 * bound / measured,
        100.0 * row_arithmetic / measured,
        row_arithmetic * 1e3,
    );
}

/// Earlier rows before the timed candidates in [`row_update`]'s longer case: about the longest
/// a default decision's trajectories reach (few of its candidates have more).
const ROW_UPDATE_EARLIER: usize = 16;

/// Seconds per call of [`SequentialConditioner::add_grid_points`] adding `new` cells after
/// `earlier` ones of a `side` x `side` planning grid (median of [`REPEATS`] bursts; the state
/// rolled back after each call).
fn add_seconds(
    conditioner: &mut SequentialConditioner<'_>,
    side: usize,
    earlier: usize,
    new: usize,
) -> f64 {
    const CALLS: usize = 400;
    // Distinct cells along a diagonal-ish path of the square planning grid, as a trajectory's.
    assert!(earlier + new <= side, "one column of the grid a cell");
    let cells: Vec<usize> = (0..earlier + new)
        .map(|k| (3 + k / 2) % side * side + (5 + k) % side)
        .collect();
    conditioner.reset();
    for &cell in &cells[..earlier] {
        conditioner.add_grid_point(cell).expect("positive pivot");
    }
    let points: Vec<(usize, f64)> = cells[earlier..].iter().map(|&cell| (cell, 1e-2)).collect();
    let mut gains = vec![0.0; new];
    let times = (0..=REPEATS).map(|_| {
        let start = Instant::now();
        for _ in 0..CALLS {
            conditioner
                .add_grid_points(black_box(&points), &mut gains)
                .expect("positive pivots");
            conditioner.truncate(earlier);
        }
        start.elapsed().as_secs_f64() / CALLS as f64
    });
    median(times.skip(1).collect())
}

/// The decision's conditioning taken apart (its planning grid, `m` = 900 cells): the cost of a
/// candidate without earlier rows (the column's scaling and squares, `2 m` FMA slots, plus the
/// bookkeeping), and the cost of each earlier row (`m` multiply-adds per new row, and the row's
/// `8 m` bytes from the L2 cache once per call), from one and two new rows at a time, against
/// their bounds at the measured FMA peak and L2 bandwidth. The columns and rows are in the
/// cache here (the same cells every call), so the fixed cost is the arithmetic's, not the
/// covariance's loads.
fn row_update(machine: &Machine) {
    let fixture = fixture(1000);
    let m = fixture.posterior.n_points();
    let side = (1..=m).find(|side| side * side >= m).unwrap_or(1);
    assert_eq!(side * side, m, "a square planning grid");
    let mut conditioner = SequentialConditioner::with_capacity(&fixture.posterior, 64);
    let slot = 2.0 / (machine.peak_gflops * 1e9);
    let mf = m as f64;
    for new in [1, 2] {
        let alone = add_seconds(&mut conditioner, side, 0, new);
        let after = add_seconds(&mut conditioner, side, ROW_UPDATE_EARLIER, new);
        let per_candidate = alone / new as f64;
        let fixed_bound = 2.0 * mf * slot;
        // Per earlier row and new row: its multiply-adds, or its share of the row's loads.
        let per_row = (after - alone) / (ROW_UPDATE_EARLIER * new) as f64;
        let row_flops = mf * slot;
        let row_loads = mf * 8.0 / new as f64 / (machine.l2_gbs * 1e9);
        let row_bound = row_flops.max(row_loads);
        println!(
            "row update, {new} new row(s) a call, m = {m}: {:.0} ns a candidate without earlier \
             rows (bound {:.0} ns: {:.0}%); {:.1} ns an earlier row a candidate, from 0 to \
             {ROW_UPDATE_EARLIER} earlier rows (bound {:.1} ns, {} bound: {:.0}%; it includes \
             the forward solve's growth)",
            per_candidate * 1e9,
            fixed_bound * 1e9,
            100.0 * fixed_bound / per_candidate,
            per_row * 1e9,
            row_bound * 1e9,
            if row_loads > row_flops {
                "load"
            } else {
                "arithmetic"
            },
            100.0 * row_bound / per_row,
        );
    }
}

/// One part of the run, given the machine's figures.
type Part = fn(&Machine);

/// Runs the parts whose name (`limits/core_search/open_loop`, `limits/core_search/closed_loop`,
/// `limits/informative_decision`, `limits/row_update`) contains the filter, the first argument
/// that is not a flag (as `cargo bench -- FILTER` passes it), or all of them without one.
fn main() {
    let filter = std::env::args()
        .skip(1)
        .find(|argument| !argument.starts_with('-'))
        .unwrap_or_default();
    let parts: [(&str, Part); 4] = [
        ("limits/core_search/open_loop", |machine| {
            core_search(machine, "open loop", |config| {
                Search::new(config, 2).expect("valid search")
            })
        }),
        ("limits/core_search/closed_loop", |machine| {
            core_search(machine, "closed loop", |config| {
                Search::closed_loop(config, 2).expect("valid search")
            })
        }),
        ("limits/informative_decision", informative_decision),
        ("limits/row_update", row_update),
    ];
    let chosen: Vec<_> = parts
        .iter()
        .filter(|(name, _)| name.contains(filter.as_str()))
        .collect();
    if chosen.is_empty() {
        return;
    }
    print_machine();
    let machine = measure_machine();
    for (_, part) in chosen {
        part(&machine);
    }
}
