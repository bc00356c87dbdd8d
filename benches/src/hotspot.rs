//! The "fixed-map hotspot" problem: a planning benchmark that mirrors the reference Python demo
//! of Pareto MCTS.
//!
//! Two reward maps on a 100 x 100 grid (sums of Gaussian bumps); a robot pose (x, y, heading);
//! five steering actions spread evenly over [-0.1, 0.1] rad, each applied for 10 unit steps at
//! speed 1 (the heading changes by the steering value every step); a primitive's reward vector is
//! (map 1 summed over its 10 points, map 2 likewise); the rollout drives 5 straight primitives.
//! Points off the grid are worth 0.

use pmcts_core::random::unit_f64;
use pmcts_core::search::{Budget, Problem, RolloutPolicy, SearchConfig};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Grid side length (cells).
pub const SIZE: usize = 100;
/// Steps per primitive.
pub const STEPS_PER_PRIMITIVE: usize = 10;
/// The steering values (radians per step).
pub const STEERING: [f64; 5] = [-0.1, -0.05, 0.0, 0.05, 0.1];
/// The index of the straight action in [`STEERING`].
pub const STRAIGHT: usize = 2;

/// The robot's pose, with the heading kept as its cosine and sine so that steering is a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position x (cells).
    pub x: f64,
    /// Position y (cells).
    pub y: f64,
    /// Cosine of the heading.
    pub cos_heading: f64,
    /// Sine of the heading.
    pub sin_heading: f64,
}

impl Pose {
    /// A pose at `(x, y)` with heading `heading` (radians).
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self {
            x,
            y,
            cos_heading: heading.cos(),
            sin_heading: heading.sin(),
        }
    }
}

/// The two fixed reward maps and the steering rotations.
#[derive(Clone, Debug)]
pub struct FixedMapHotspot {
    /// Both maps interleaved, row-major: `cells[row * SIZE + col][m]` for map `m`, so that a
    /// point's two values are one index computation and one cache line.
    cells: Box<[[f64; 2]; SIZE * SIZE]>,
    /// `[cos, -sin, sin]` of each steering value.
    rotations: [[f64; 3]; 5],
}

impl FixedMapHotspot {
    /// Maps of `n_bumps` Gaussian bumps each, placed from `seed`.
    pub fn new(seed: u64, n_bumps: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let first = bump_map(&mut rng, n_bumps);
        let second = bump_map(&mut rng, n_bumps);
        let cells: Vec<[f64; 2]> = first.into_iter().zip(second).map(|(a, b)| [a, b]).collect();
        let cells = cells
            .into_boxed_slice()
            .try_into()
            .expect("bump_map gives SIZE * SIZE cells");
        let rotations = STEERING.map(|steer: f64| [steer.cos(), -steer.sin(), steer.sin()]);
        Self { cells, rotations }
    }

    /// Whether `action` from `pose` steps without turning: the straight action, whose rotation
    /// by `(1, -0, 0)` gives back the heading's bits (`c * 1 = c`, and `c + (-0 or +0) = c` for
    /// a non-zero `c`; the same for the sine) when neither component is zero. Such a step skips
    /// the rotation, and the position's two sums are its only dependency chain.
    #[inline]
    pub fn goes_straight_on(&self, pose: &Pose, action: u8) -> bool {
        let [cos_steer, _, sin_steer] = self.rotations[usize::from(action)];
        cos_steer == 1.0 && sin_steer == 0.0 && pose.cos_heading != 0.0 && pose.sin_heading != 0.0
    }

    /// The value of map `map` (0 or 1) at `(x, y)` (the cell containing the point; 0 off the
    /// grid).
    #[inline]
    pub fn value(&self, map: usize, x: f64, y: f64) -> f64 {
        self.values(x, y)[map]
    }

    /// The values of both maps at `(x, y)`, as [`value`](Self::value) gives them.
    #[inline]
    pub fn values(&self, x: f64, y: f64) -> [f64; 2] {
        if x < 0.0 || y < 0.0 {
            return [0.0; 2];
        }
        // Truncation: NaN becomes 0, and values too large for `u32` saturate, off the grid.
        let (col, row) = (x as u32 as usize, y as u32 as usize);
        if col >= SIZE || row >= SIZE {
            return [0.0; 2];
        }
        self.cells[row * SIZE + col]
    }
}

fn bump_map<R: RngCore>(rng: &mut R, n_bumps: usize) -> Vec<f64> {
    let bumps: Vec<(f64, f64, f64, f64)> = (0..n_bumps)
        .map(|_| {
            let centre_x = unit_f64(rng) * SIZE as f64;
            let centre_y = unit_f64(rng) * SIZE as f64;
            let spread = 5.0 + 15.0 * unit_f64(rng);
            let amplitude = 0.5 + 0.5 * unit_f64(rng);
            (centre_x, centre_y, spread, amplitude)
        })
        .collect();
    let mut map = vec![0.0; SIZE * SIZE];
    for row in 0..SIZE {
        for col in 0..SIZE {
            let (x, y) = (col as f64 + 0.5, row as f64 + 0.5);
            map[row * SIZE + col] = bumps
                .iter()
                .map(|&(cx, cy, s, a)| {
                    a * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp()
                })
                .sum();
        }
    }
    map
}

impl Problem for FixedMapHotspot {
    type State = Pose;
    type Action = u8;

    fn n_objectives(&self) -> usize {
        2
    }

    fn actions(&self, _: &Pose, actions: &mut Vec<u8>) {
        actions.extend(0..STEERING.len() as u8);
    }

    #[inline]
    fn step(&mut self, pose: &Pose, action: &u8, reward: &mut [f64]) -> Pose {
        let (next, [first, second]) = self.primitive(pose, *action);
        reward[0] = first;
        reward[1] = second;
        next
    }
}

impl FixedMapHotspot {
    /// The end pose of `action`'s primitive from `pose` and its reward vector: on x86-64 with
    /// the position and the heading as pairs in SSE2 registers ([`packed`]), elsewhere one
    /// coordinate at a time ([`primitive_scalar`](Self::primitive_scalar)). Both do the same
    /// operations in the same order on each coordinate, so they give the same bits.
    #[inline]
    fn primitive(&self, pose: &Pose, action: u8) -> (Pose, [f64; 2]) {
        #[cfg(target_arch = "x86_64")]
        {
            packed::primitive(self, pose, action)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.primitive_scalar(pose, action)
        }
    }

    /// [`primitive`](Self::primitive) one coordinate at a time.
    #[inline]
    fn primitive_scalar(&self, pose: &Pose, action: u8) -> (Pose, [f64; 2]) {
        let [cos_steer, minus_sin_steer, sin_steer] = self.rotations[usize::from(action)];
        let mut next = *pose;
        let (mut first, mut second) = (0.0, 0.0);
        if self.goes_straight_on(pose, action) {
            for _ in 0..STEPS_PER_PRIMITIVE {
                next.x += next.cos_heading;
                next.y += next.sin_heading;
                let [value_first, value_second] = self.values(next.x, next.y);
                first += value_first;
                second += value_second;
            }
            return (next, [first, second]);
        }
        for _ in 0..STEPS_PER_PRIMITIVE {
            // `cos * cos_steer - sin * sin_steer`, bit for bit: IEEE 754 defines `a - b` as
            // `a + (-b)`, and `sin * -sin_steer` is exactly `-(sin * sin_steer)`. Written as a sum
            // it has the shape of the sine's line, so that the two are one pair of products and
            // one addition.
            let cos_heading = next.cos_heading * cos_steer + next.sin_heading * minus_sin_steer;
            let sin_heading = next.sin_heading * cos_steer + next.cos_heading * sin_steer;
            next.cos_heading = cos_heading;
            next.sin_heading = sin_heading;
            next.x += cos_heading;
            next.y += sin_heading;
            let [value_first, value_second] = self.values(next.x, next.y);
            first += value_first;
            second += value_second;
        }
        (next, [first, second])
    }
}

/// The primitive with `(x, y)`, `(cos, sin)` and the two maps' sums each as the two lanes of an
/// SSE2 register (part of every x86-64 processor): a step is one vector addition for the
/// position, two products and an addition for the rotation, and one addition for the rewards,
/// each lane doing what [`FixedMapHotspot::primitive_scalar`] does to its coordinate. A point
/// inside the grid is found with two comparisons and one truncation of the pair, and one off the
/// grid with two more comparisons; a point with a NaN coordinate takes
/// [`FixedMapHotspot::values`] itself.
#[cfg(target_arch = "x86_64")]
mod packed {
    use super::{FixedMapHotspot, Pose, SIZE, STEPS_PER_PRIMITIVE};
    use core::arch::x86_64::__m128d;
    use pulp::core_arch::x86::Sse2;

    /// `[lane 0, lane 1]` of `pair`.
    #[inline(always)]
    fn lanes(sse2: Sse2, pair: __m128d) -> [f64; 2] {
        let high = sse2._mm_unpackhi_pd(pair, pair);
        [sse2._mm_cvtsd_f64(pair), sse2._mm_cvtsd_f64(high)]
    }

    /// Both maps' values at the position `(x, y)` in `position`, as [`FixedMapHotspot::values`]
    /// gives them.
    #[inline(always)]
    fn values(sse2: Sse2, problem: &FixedMapHotspot, position: __m128d) -> __m128d {
        // Ordered comparisons: false for NaN.
        let (zero, side) = (sse2._mm_setzero_pd(), sse2._mm_set1_pd(SIZE as f64));
        let inside = sse2._mm_and_pd(
            sse2._mm_cmpge_pd(position, zero),
            sse2._mm_cmplt_pd(position, side),
        );
        if sse2._mm_movemask_pd(inside) == 0b11 {
            // Both in [0, SIZE): truncated to 32-bit integers `[col, row, 0, 0]`, as `as u32`
            // truncates them.
            let cell = sse2._mm_cvttpd_epi32(position);
            let col = sse2._mm_cvtsi128_si32(cell) as u32 as usize;
            let row = sse2._mm_cvtsi128_si32(sse2._mm_srli_si128::<4>(cell)) as u32 as usize;
            let [first, second] = problem.cells[row * SIZE + col];
            return sse2._mm_set_pd(second, first);
        }
        let outside = sse2._mm_or_pd(
            sse2._mm_cmplt_pd(position, zero),
            sse2._mm_cmpge_pd(position, side),
        );
        if sse2._mm_movemask_pd(outside) != 0 {
            // Below 0, or at least `SIZE` once truncated (`as u32` saturates), in x or y.
            return zero;
        }
        // A NaN coordinate, which `values` truncates to 0.
        let [x, y] = lanes(sse2, position);
        let [first, second] = problem.values(x, y);
        sse2._mm_set_pd(second, first)
    }

    /// [`FixedMapHotspot::primitive`] on x86-64.
    #[inline]
    pub(super) fn primitive(
        problem: &FixedMapHotspot,
        pose: &Pose,
        action: u8,
    ) -> (Pose, [f64; 2]) {
        // SSE2 is part of x86-64, so this is known at compile time.
        let Some(sse2) = Sse2::try_new() else {
            return problem.primitive_scalar(pose, action);
        };
        let mut position = sse2._mm_set_pd(pose.y, pose.x);
        let mut heading = sse2._mm_set_pd(pose.sin_heading, pose.cos_heading);
        let mut sums = sse2._mm_setzero_pd();
        if problem.goes_straight_on(pose, action) {
            for _ in 0..STEPS_PER_PRIMITIVE {
                position = sse2._mm_add_pd(position, heading);
                sums = sse2._mm_add_pd(sums, values(sse2, problem, position));
            }
        } else {
            let [cos_steer, minus_sin_steer, sin_steer] = problem.rotations[usize::from(action)];
            let cos_steer = sse2._mm_set1_pd(cos_steer);
            let sin_steer = sse2._mm_set_pd(sin_steer, minus_sin_steer);
            for _ in 0..STEPS_PER_PRIMITIVE {
                // Lane 0: `cos * cos_steer + sin * -sin_steer`; lane 1: `sin * cos_steer +
                // cos * sin_steer`.
                let swapped = sse2._mm_shuffle_pd::<0b01>(heading, heading);
                heading = sse2._mm_add_pd(
                    sse2._mm_mul_pd(heading, cos_steer),
                    sse2._mm_mul_pd(swapped, sin_steer),
                );
                position = sse2._mm_add_pd(position, heading);
                sums = sse2._mm_add_pd(sums, values(sse2, problem, position));
            }
        }
        let [x, y] = lanes(sse2, position);
        let [cos_heading, sin_heading] = lanes(sse2, heading);
        let next = Pose {
            x,
            y,
            cos_heading,
            sin_heading,
        };
        (next, lanes(sse2, sums))
    }
}

/// The case of the `search_fixed_map_hotspot` benchmark (`benches/core.rs`): the problem, the
/// root pose and the search configuration for `iterations` iterations. The benchmark's random
/// generator is `ChaCha8Rng::seed_from_u64(4)`, its rollout [`StraightRollout`].
pub fn benchmark_case(iterations: u64) -> (FixedMapHotspot, Pose, SearchConfig) {
    let config = SearchConfig {
        budget: Budget::iterations(iterations),
        rollout_depth: 5,
        ..SearchConfig::default()
    };
    (
        FixedMapHotspot::new(7, 6),
        Pose::new(50.0, 50.0, 0.0),
        config,
    )
}

/// The benchmark's rollout: always drive straight.
#[derive(Clone, Copy, Debug, Default)]
pub struct StraightRollout;

/// For the hotspot problem and any problem over its poses and steering actions (a wrapper that
/// counts its steps, say).
impl<P: Problem<State = Pose, Action = u8>> RolloutPolicy<P> for StraightRollout {
    fn choose<R: RngCore>(&mut self, _: &P, _: &Pose, _: &[u8], _: &mut R) -> usize {
        STRAIGHT
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pmcts_core::chooser::Uniform;
    use pmcts_core::search::{NoClock, NodeId, Search, StateStore, StateStoreFor};
    use pmcts_test_support::Digest;

    /// Adds a pose's bits to `digest`.
    fn add_pose(digest: &mut Digest, pose: &Pose) {
        for value in [pose.x, pose.y, pose.cos_heading, pose.sin_heading] {
            digest.float(value);
        }
    }

    /// The bits of the maps at every cell and of the rewards and end poses of every action from
    /// poses inside, across the edges of and outside the grid, against the digest of the problem
    /// as first committed. A change of the problem's code must keep its floating-point operations
    /// and their order; if its results are meant to change, replace the expected value by the
    /// one the failure prints.
    #[test]
    fn maps_rewards_and_poses_keep_their_bits() {
        let mut problem = FixedMapHotspot::new(7, 6);
        let mut digest = Digest::new();
        for map in 0..2 {
            for row in 0..SIZE {
                for col in 0..SIZE {
                    digest.float(problem.value(map, col as f64 + 0.5, row as f64 + 0.5));
                }
            }
        }
        let starts = [
            Pose::new(50.0, 50.0, 0.0),
            Pose::new(3.2, 97.9, 1.1),
            Pose::new(95.5, 4.25, -0.4),
            Pose::new(0.5, 0.5, 3.5),
            Pose::new(-4.0, 50.0, 0.05),
            Pose::new(50.0, 105.0, -2.0),
            Pose::new(99.99, 99.99, 0.785),
        ];
        let mut reward = [0.0; 2];
        for start in &starts {
            let mut pose = *start;
            for step in 0..40 {
                let action = (step * 3 + 1) % STEERING.len();
                for candidate in 0..STEERING.len() as u8 {
                    reward.fill(0.0);
                    let end = problem.step(&pose, &candidate, &mut reward);
                    add_pose(&mut digest, &end);
                    reward.iter().for_each(|&r| digest.float(r));
                }
                reward.fill(0.0);
                pose = problem.step(&pose, &(action as u8), &mut reward);
            }
        }
        assert_eq!(
            digest.value(),
            0xf5be_4def_f5e9_2647,
            "new digest: {:#018x}",
            digest.value()
        );
    }

    /// The packed primitive (x86-64) against the scalar one, bit for bit, from poses inside, on
    /// the edges of, outside and far outside the grid, at NaN and infinite coordinates and at
    /// headings with zero components of either sign, for every action.
    #[test]
    fn the_packed_primitive_gives_the_scalar_bits() {
        let problem = FixedMapHotspot::new(7, 6);
        let coordinates = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            -1.0,
            1e-300,
            42.7,
            99.0,
            99.999,
            100.0,
            100.5,
            -7.0,
            105.0,
            4e9,
            -4e9,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let headings = [
            (1.0, 0.0),
            (1.0, -0.0),
            (-0.0, -1.0),
            (0.0, 1.0),
            (-1.0, 0.0),
            (0.3f64.cos(), 0.3f64.sin()),
            (2.9f64.cos(), 2.9f64.sin()),
            (f64::NAN, 0.5),
        ];
        let bits = |(pose, reward): (Pose, [f64; 2])| {
            [
                pose.x,
                pose.y,
                pose.cos_heading,
                pose.sin_heading,
                reward[0],
                reward[1],
            ]
            .map(f64::to_bits)
        };
        let mut compared = 0;
        for &x in &coordinates {
            for &y in &coordinates {
                for &(cos_heading, sin_heading) in &headings {
                    let pose = Pose {
                        x,
                        y,
                        cos_heading,
                        sin_heading,
                    };
                    for action in 0..STEERING.len() as u8 {
                        assert_eq!(
                            bits(problem.primitive(&pose, action)),
                            bits(problem.primitive_scalar(&pose, action)),
                            "{pose:?}, action {action}"
                        );
                        compared += 1;
                    }
                }
            }
        }
        assert_eq!(compared, 19 * 19 * 8 * 5);
    }

    /// Two consecutive searches of the benchmark's case with one generator (as the benchmark
    /// runs them): every node's visit count, the root children's visit counts and mean returns
    /// as bits, the chosen child and the Pareto set, against the digest as first committed.
    #[test]
    fn the_benchmark_search_keeps_its_bits() {
        let (_, _, config) = benchmark_case(1000);
        assert_keeps_the_benchmark_bits(Search::new(config, 2).unwrap());
    }

    /// The problem's steps depend on the pose and the action alone, so the closed-loop search
    /// (each tree node's pose kept) gives the open-loop bits.
    #[test]
    fn the_closed_loop_benchmark_search_keeps_the_open_loop_bits() {
        let (_, _, config) = benchmark_case(1000);
        assert_keeps_the_benchmark_bits(Search::closed_loop(config, 2).unwrap());
    }

    /// Asserts the digest of [`the_benchmark_search_keeps_its_bits`]'s two searches with
    /// `search` against the one first committed; if the results are meant to change, replace it
    /// by the one the failure prints.
    fn assert_keeps_the_benchmark_bits<N: StateStore + StateStoreFor<Pose>>(
        mut search: Search<u8, N>,
    ) {
        let (mut problem, root, _) = benchmark_case(1000);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut digest = Digest::new();
        for _ in 0..2 {
            search.reset();
            let result = search.run_with(
                &mut problem,
                &root,
                &mut Uniform,
                &mut StraightRollout,
                &NoClock,
                &mut rng,
            );
            digest.word(result.best.map_or(u64::MAX, |best| best as u64));
            for child in &result.children {
                digest.word(u64::from(child.action));
                digest.word(child.n_visits);
                child.mean_return.iter().for_each(|&m| digest.float(m));
            }
            result
                .pareto_front
                .iter()
                .for_each(|&i| digest.word(i as u64));
            for node in 0..search.n_nodes() {
                digest.word(search.n_visits(NodeId(node as u32)).unwrap_or(u64::MAX));
            }
        }
        assert_eq!(
            digest.value(),
            0x6869_a75d_6787_41b4,
            "new digest: {:#018x}",
            digest.value()
        );
    }

    #[test]
    fn a_straight_primitive_moves_ten_units_and_sums_the_maps() {
        let mut problem = FixedMapHotspot::new(1, 4);
        let start = Pose::new(10.0, 50.0, 0.0);
        let mut reward = [0.0; 2];
        let end = problem.step(&start, &(STRAIGHT as u8), &mut reward);
        assert!((end.x - 20.0).abs() < 1e-12 && (end.y - 50.0).abs() < 1e-12);
        let expected: f64 = (1..=10)
            .map(|i| problem.value(0, 10.0 + f64::from(i), 50.0))
            .sum();
        assert!((reward[0] - expected).abs() < 1e-12);
    }

    #[test]
    fn only_the_straight_action_from_a_heading_without_a_zero_component_skips_the_rotation() {
        let problem = FixedMapHotspot::new(1, 4);
        let oblique = Pose::new(50.0, 50.0, 0.3);
        assert!(problem.goes_straight_on(&oblique, STRAIGHT as u8));
        for action in (0..STEERING.len() as u8).filter(|&a| usize::from(a) != STRAIGHT) {
            assert!(!problem.goes_straight_on(&oblique, action));
        }
        // Heading 0: the sine is +0, and `+0 * 1 + cos * 0` need not keep its sign.
        let east = Pose::new(50.0, 50.0, 0.0);
        assert!(!problem.goes_straight_on(&east, STRAIGHT as u8));
        let negative_zero = Pose {
            cos_heading: -0.0,
            sin_heading: -1.0,
            ..east
        };
        assert!(!problem.goes_straight_on(&negative_zero, STRAIGHT as u8));
    }

    #[test]
    fn steering_turns_by_the_steering_value_every_step() {
        let mut problem = FixedMapHotspot::new(1, 4);
        let mut reward = [0.0; 2];
        let end = problem.step(&Pose::new(50.0, 50.0, 0.3), &4, &mut reward);
        let heading = end.sin_heading.atan2(end.cos_heading);
        assert!((heading - (0.3 + 10.0 * 0.1)).abs() < 1e-12);
        let x: f64 = 50.0
            + (1..=10)
                .map(|i| (0.3 + 0.1 * f64::from(i)).cos())
                .sum::<f64>();
        assert!((end.x - x).abs() < 1e-9);
    }
}
