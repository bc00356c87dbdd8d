//! Benchmarks of pmcts-motion: Dubins shortest-path queries side by side with the `dubins_paths`
//! crate on the same fixed-seed queries, and the paper's 15-primitive expansion at one pose.

use std::f64::consts::PI;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group};
use pmcts_motion::{Pose2, PrimitiveLibrary, PrimitiveSet, Robot, Workspace, dubins};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

const N_QUERIES: usize = 1024;

/// Uniform in `[low, high)` from 53 random bits.
fn uniform(rng: &mut ChaCha8Rng, low: f64, high: f64) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    low + (high - low) * unit
}

/// Queries distributed like `golden/dubins_shortest.csv`: positions in `[-50, 50]^2`, headings in
/// `[-pi, pi)`, radius in `[0.5, 10)`, and every tenth goal within 3 units of its start.
fn queries() -> Vec<(Pose2, Pose2, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(20_190_404);
    (0..N_QUERIES)
        .map(|index| {
            let from = Pose2::new(
                uniform(&mut rng, -50.0, 50.0),
                uniform(&mut rng, -50.0, 50.0),
                uniform(&mut rng, -PI, PI),
            );
            let theta = uniform(&mut rng, -PI, PI);
            let to = if index % 10 == 0 {
                let (distance, direction) =
                    (uniform(&mut rng, 0.0, 3.0), uniform(&mut rng, -PI, PI));
                Pose2::new(
                    from.x + distance * direction.cos(),
                    from.y + distance * direction.sin(),
                    theta,
                )
            } else {
                Pose2::new(
                    uniform(&mut rng, -50.0, 50.0),
                    uniform(&mut rng, -50.0, 50.0),
                    theta,
                )
            };
            (from, to, uniform(&mut rng, 0.5, 10.0))
        })
        .collect()
}

fn bench_shortest(c: &mut Criterion) {
    let queries = queries();
    let theirs: Vec<_> = queries
        .iter()
        .map(|(from, to, radius)| {
            (
                dubins_paths::f64::PosRot::from_floats(from.x, from.y, from.theta),
                dubins_paths::f64::PosRot::from_floats(to.x, to.y, to.theta),
                *radius,
            )
        })
        .collect();
    let mut group = c.benchmark_group("dubins_shortest");
    group.throughput(Throughput::Elements(N_QUERIES as u64));
    group.bench_function("pmcts_motion", |b| {
        b.iter(|| {
            let mut total = 0.0;
            for &(from, to, radius) in black_box(&queries) {
                if let Some(path) = dubins::shortest(from, to, radius) {
                    total += path.length();
                }
            }
            total
        })
    });
    group.bench_function("dubins_paths", |b| {
        b.iter(|| {
            let mut total = 0.0;
            for &(from, to, radius) in black_box(&theirs) {
                if let Ok(path) = dubins_paths::f64::DubinsPath::shortest_from(from, to, radius) {
                    total += path.length();
                }
            }
            total
        })
    });
    group.finish();
}

fn bench_primitives(c: &mut Criterion) {
    let robot = Robot::new(1.0, 100.0, 50.0).expect("valid robot");
    let library = PrimitiveLibrary::new(robot, &PrimitiveSet::paper([300.0, 600.0, 900.0]))
        .expect("valid primitive set");
    let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).expect("valid workspace");
    let pose = Pose2::new(5_000.0, 5_000.0, 0.7);
    let mut primitives = Vec::with_capacity(library.len());
    let mut group = c.benchmark_group("primitives_from");
    group.throughput(Throughput::Elements(library.len() as u64));
    group.bench_function("paper_fan_15", |b| {
        b.iter(|| {
            primitives.clear();
            library.primitives_from(black_box(pose), &workspace, &mut primitives)
        })
    });
    group.finish();
}

criterion_group!(benches, bench_shortest, bench_primitives);
/// Names the machine first, then runs the benchmarks as `criterion_main!` would.
fn main() {
    pmcts_benches::machine::print_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
