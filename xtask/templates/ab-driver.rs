// The driver of `cargo xtask ab` (written into `target/ab/driver/src/main.rs` and built there):
// one case of work, built from two revisions of the workspace (`base_*`, the base revision's
// crates, and `new_*`, the working tree's), timed in short alternating bursts in this one
// process, so that a drift of the machine's speed, which lasts seconds, falls on both sides of
// every pair alike.
//
// Arguments: `CASE PAIRS BASE_LABEL NEW_LABEL` (the case is compiled in; its name is for the
// report). Prints the machine, each side's median time per unit, the median of the pairs'
// ratios (new / base) with their quartiles, and whether every unit gave the same result on
// both sides.
//
// Plain comments, not inner doc comments: `benches/tests/ab_driver.rs` includes this file to
// build it against the workspace on both sides.

use std::time::Instant;

/// The digest of a search's result: the choice, and every root child's visits and mean returns
/// as bits (`children` as `(visits, mean returns)`).
fn digest<'a>(best: Option<usize>, children: impl Iterator<Item = (u64, &'a [f64])>) -> u64 {
    let mut words = vec![best.map_or(u64::MAX, |b| b as u64)];
    for (n_visits, mean_return) in children {
        words.push(n_visits);
        words.extend(mean_return.iter().map(|m| m.to_bits()));
    }
    fnv(&words)
}

/// One side of a core-search case: `$side::unit()` builds the fixed-map hotspot problem of the
/// `search_fixed_map_hotspot` benchmark (maps of seed 7 with 6 bumps, start (50, 50, 0), 1000
/// iterations, rollouts of 5, generator seed 4) and returns the search to repeat, built by
/// `Search::$loop_kind`.
#[allow(unused_macros)]
macro_rules! core {
    ($side:ident, $benches:ident, $core:ident, $loop_kind:ident) => {
        mod $side {
            use rand_chacha::ChaCha8Rng;
            use rand_core::SeedableRng;

            pub fn unit() -> Box<dyn FnMut() -> u64> {
                let config = $core::search::SearchConfig {
                    budget: $core::search::Budget::iterations(1000),
                    rollout_depth: 5,
                    ..$core::search::SearchConfig::default()
                };
                let mut problem = $benches::hotspot::FixedMapHotspot::new(7, 6);
                let root = $benches::hotspot::Pose::new(50.0, 50.0, 0.0);
                let mut search =
                    $core::search::Search::$loop_kind(config, 2).expect("a valid search");
                let mut rng = ChaCha8Rng::seed_from_u64(4);
                Box::new(move || {
                    search.reset();
                    let result = search.run_with(
                        &mut problem,
                        &root,
                        &mut $core::chooser::Uniform,
                        &mut $benches::hotspot::StraightRollout,
                        &$core::search::NoClock,
                        &mut rng,
                    );
                    let children = result.children.iter();
                    super::digest(result.best, children.map(|c| (c.n_visits, &c.mean_return[..])))
                })
            }
        }
    };
}

/// One side of the decision case: the `limits/informative_decision` fixture (Pareto MCTS, the
/// default mission with 1000 iterations, 1000 samples in the GP, pose (5000, 5000, 0.4),
/// generator seed 3).
#[allow(unused_macros)]
macro_rules! decision {
    ($side:ident, $benches:ident, $sim:ident, $motion:ident) => {
        mod $side {
            use rand_chacha::ChaCha8Rng;
            use rand_core::SeedableRng;

            pub fn unit() -> Box<dyn FnMut() -> u64> {
                let fixture: &'static $benches::decision::Fixture =
                    Box::leak(Box::new($benches::decision::fixture(1000)));
                let planner = $sim::config::PlannerConfig::ParetoMcts {
                    name: None,
                    chooser: $sim::config::ParetoChooser::Uniform,
                };
                let mut decider = $sim::planner::Decider::new(
                    &planner.validate().expect("a valid planner"),
                    &fixture.mission.validate().expect("a valid mission"),
                    fixture.world.grid(),
                )
                .expect("a planner");
                let inputs = fixture.inputs(1000);
                let pose = $motion::Pose2::new(5_000.0, 5_000.0, 0.4);
                let mut rng = ChaCha8Rng::seed_from_u64(3);
                Box::new(move || {
                    let choice = decider.decide(&inputs, pose, &mut rng).expect("a decision");
                    let children = choice.root.iter();
                    super::digest(choice.primitive, children.map(|c| (c.n_visits, &c.mean_return[..])))
                })
            }
        }
    };
}

// SIDES: the two sides of the case, written here by `cargo xtask ab`.

/// FNV-1a over the bytes of `words`.
fn fnv(words: &[u64]) -> u64 {
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for byte in words.iter().flat_map(|w| w.to_le_bytes()) {
        hash = (hash ^ u64::from(byte)).wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// Runs `unit` `reps` times: the seconds per unit, and the digests appended to `digests`.
fn burst(unit: &mut dyn FnMut() -> u64, reps: usize, digests: &mut Vec<u64>) -> f64 {
    let start = Instant::now();
    for _ in 0..reps {
        digests.push(unit());
    }
    start.elapsed().as_secs_f64() / reps as f64
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// What [`compare`] measured.
struct Comparison {
    /// Units per burst.
    reps: usize,
    /// Median seconds per unit of each side.
    base_seconds: f64,
    new_seconds: f64,
    /// The pairs' ratios (new / base): median and quartiles.
    ratio: [f64; 3],
    /// Units each side ran, and how many of them gave the same digest on both.
    units: usize,
    same: usize,
}

/// Times `pairs` pairs of bursts of the two sides, alternately, after `warm_up` pairs.
fn compare(
    pairs: usize,
    warm_up: usize,
    mut base_unit: Box<dyn FnMut() -> u64>,
    mut new_unit: Box<dyn FnMut() -> u64>,
) -> Comparison {
    // Bursts of about 10 ms (the base side's speed decides), at least one unit. Both sides run
    // every unit, this one too, so that their generators stay in step.
    let (mut base_digests, mut new_digests) = (Vec::new(), Vec::new());
    let once = burst(&mut *base_unit, 1, &mut base_digests);
    burst(&mut *new_unit, 1, &mut new_digests);
    let reps = ((0.01 / once) as usize).max(1);
    let (mut base_times, mut new_times, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for pair in 0..warm_up + pairs {
        // Alternate which side goes first, so that neither always follows the other.
        let (base_time, new_time) = if pair % 2 == 0 {
            let b = burst(&mut *base_unit, reps, &mut base_digests);
            (b, burst(&mut *new_unit, reps, &mut new_digests))
        } else {
            let n = burst(&mut *new_unit, reps, &mut new_digests);
            (burst(&mut *base_unit, reps, &mut base_digests), n)
        };
        if pair >= warm_up {
            base_times.push(base_time);
            new_times.push(new_time);
            ratios.push(new_time / base_time);
        }
    }
    for values in [&mut base_times, &mut new_times, &mut ratios] {
        values.sort_by(f64::total_cmp);
    }
    Comparison {
        reps,
        base_seconds: quantile(&base_times, 0.5),
        new_seconds: quantile(&new_times, 0.5),
        ratio: [0.5, 0.25, 0.75].map(|q| quantile(&ratios, q)),
        units: base_digests.len(),
        same: base_digests.iter().zip(&new_digests).filter(|(a, b)| a == b).count(),
    }
}

#[allow(dead_code)] // A test includes this file and has a main of its own.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, case, pairs, base_label, new_label] = &args[..] else {
        panic!("usage: CASE PAIRS BASE_LABEL NEW_LABEL");
    };
    let pairs: usize = pairs.parse().expect("PAIRS is a count");
    println!("{}", new_benches::machine::machine_line());
    let warm_up = 10;
    let c = compare(pairs, warm_up, base::unit(), new::unit());
    println!(
        "case {case}: {pairs} pairs of bursts of {} unit(s), after {warm_up} pairs of warm-up",
        c.reps
    );
    println!("base {base_label}: {:.4} ms per unit (median)", 1e3 * c.base_seconds);
    println!("new  {new_label}: {:.4} ms per unit (median)", 1e3 * c.new_seconds);
    println!(
        "new / base: {:.4} (median of the pairs' ratios; quartiles {:.4} and {:.4})",
        c.ratio[0], c.ratio[1], c.ratio[2]
    );
    if c.same == c.units {
        println!("results: the same on both sides in all {} units", c.units);
    } else {
        println!("results: DIFFERENT in {} of {} units", c.units - c.same, c.units);
    }
}
