//! The "fixed-map hotspot" problem: a planning benchmark that mirrors the reference Python demo
//! of Pareto MCTS.
//!
//! Two reward maps on a 100 x 100 grid (sums of Gaussian bumps); a robot pose (x, y, heading);
//! five steering actions spread evenly over [-0.1, 0.1] rad, each applied for 10 unit steps at
//! speed 1 (the heading changes by the steering value every step); a primitive's reward vector is
//! (map 1 summed over its 10 points, map 2 likewise); the rollout drives 5 straight primitives.
//! Points off the grid are worth 0.

use pmcts_core::random::unit_f64;
use pmcts_core::search::{Problem, RolloutPolicy};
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
    /// Row-major maps, `maps[m][row * SIZE + col]` for map `m`.
    maps: [Vec<f64>; 2],
    /// `(cos, sin)` of each steering value.
    rotations: [(f64, f64); 5],
}

impl FixedMapHotspot {
    /// Maps of `n_bumps` Gaussian bumps each, placed from `seed`.
    pub fn new(seed: u64, n_bumps: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let maps = [bump_map(&mut rng, n_bumps), bump_map(&mut rng, n_bumps)];
        let rotations = STEERING.map(|steer: f64| (steer.cos(), steer.sin()));
        Self { maps, rotations }
    }

    /// The value of map `map` at `(x, y)` (nearest cell; 0 off the grid).
    #[inline]
    pub fn value(&self, map: usize, x: f64, y: f64) -> f64 {
        if x < 0.0 || y < 0.0 {
            return 0.0;
        }
        let (col, row) = (x as usize, y as usize);
        if col >= SIZE || row >= SIZE {
            return 0.0;
        }
        self.maps[map][row * SIZE + col]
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
        let (cos_steer, sin_steer) = self.rotations[usize::from(*action)];
        let mut next = *pose;
        let (mut first, mut second) = (0.0, 0.0);
        for _ in 0..STEPS_PER_PRIMITIVE {
            let cos_heading = next.cos_heading * cos_steer - next.sin_heading * sin_steer;
            let sin_heading = next.sin_heading * cos_steer + next.cos_heading * sin_steer;
            next.cos_heading = cos_heading;
            next.sin_heading = sin_heading;
            next.x += cos_heading;
            next.y += sin_heading;
            first += self.value(0, next.x, next.y);
            second += self.value(1, next.x, next.y);
        }
        reward[0] = first;
        reward[1] = second;
        next
    }
}

/// The benchmark's rollout: always drive straight.
#[derive(Clone, Copy, Debug, Default)]
pub struct StraightRollout;

impl RolloutPolicy<FixedMapHotspot> for StraightRollout {
    fn choose<R: RngCore>(&mut self, _: &FixedMapHotspot, _: &Pose, _: &[u8], _: &mut R) -> usize {
        STRAIGHT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
