//! Benchmarks of pmcts-core: non-dominated sets, one Pareto UCB selection, and search
//! iterations per second on the fixed-map hotspot problem.

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group};
use pmcts_benches::hotspot::{Pose, StraightRollout, benchmark_case};
use pmcts_core::bandit::ParetoUcb;
use pmcts_core::chooser::Uniform;
use pmcts_core::pareto::{non_dominated, non_dominated_pairwise, non_dominated_sweep_2d};
use pmcts_core::random::unit_f64;
use pmcts_core::search::{NoClock, Search, StateStore, StateStoreFor};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use std::hint::black_box;

fn random_points(n_points: usize, n_objectives: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n_points * n_objectives)
        .map(|_| unit_f64(&mut rng))
        .collect()
}

fn pareto(c: &mut Criterion) {
    let mut group = c.benchmark_group("non_dominated");
    for n_objectives in [2, 3] {
        let points = random_points(15, n_objectives, 1);
        group.bench_with_input(
            BenchmarkId::new("15_points", format!("D={n_objectives}")),
            &points,
            |b, p| b.iter(|| non_dominated(black_box(p), n_objectives)),
        );
    }
    // Where the O(n log n) sweep overtakes the pairwise test (sets the dispatch threshold).
    for n_points in [15, 32, 64, 256] {
        let points = random_points(n_points, 2, 2);
        group.bench_with_input(
            BenchmarkId::new("pairwise_2d", n_points),
            &points,
            |b, p| b.iter(|| non_dominated_pairwise(black_box(p), 2)),
        );
        group.bench_with_input(BenchmarkId::new("sweep_2d", n_points), &points, |b, p| {
            b.iter(|| non_dominated_sweep_2d(black_box(p)))
        });
    }
    group.finish();
}

fn bandit(c: &mut Criterion) {
    let mut bandit = ParetoUcb::new(15, 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..1000 {
        let arm = bandit.select(&mut rng);
        let reward = [unit_f64(&mut rng), unit_f64(&mut rng)];
        bandit.update(arm, &reward).unwrap();
    }
    c.bench_function("pareto_ucb_select_15_arms", |b| {
        b.iter(|| bandit.select(black_box(&mut rng)))
    });
}

fn search(c: &mut Criterion) {
    let mut group = c.benchmark_group("search_fixed_map_hotspot");
    let iterations = 1000;
    group.throughput(Throughput::Elements(iterations));
    let (_, _, config) = benchmark_case(iterations);
    search_case(
        &mut group,
        "1000_iterations",
        Search::new(config, 2).unwrap(),
    );
    // The same search keeping every tree node's pose, as the authors' demo does: the same bits
    // (the problem's steps depend on the pose and the action alone), with no step repeated along
    // the tree path.
    search_case(
        &mut group,
        "1000_iterations_closed_loop",
        Search::closed_loop(config, 2).unwrap(),
    );
    group.finish();
}

/// Benchmarks `search` on the hotspot benchmark's case, from an empty tree each time.
fn search_case<N: StateStore + StateStoreFor<Pose>>(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    mut search: Search<u8, N>,
) {
    let (mut problem, root, _) = benchmark_case(search.config().budget.max_iterations);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    group.bench_function(name, |b| {
        b.iter(|| {
            search.reset();
            search.run_with(
                &mut problem,
                &root,
                &mut Uniform,
                &mut StraightRollout,
                &NoClock,
                &mut rng,
            )
        })
    });
}

criterion_group!(benches, pareto, bandit, search);
/// Names the machine first, then runs the benchmarks as `criterion_main!` would.
fn main() {
    pmcts_benches::machine::print_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
