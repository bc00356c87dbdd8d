//! Dubins paths and motion-primitive libraries for a Dubins-car robot.
//!
//! A robot that plans with Pareto MCTS chooses, at every decision, among a small fixed set of
//! motion primitives: shortest Dubins paths (arcs at the minimum turning radius joined by
//! straight lines) from its pose to goal poses laid out in its own frame. This crate provides
//! the pieces: [`Pose2`], the six-word Dubins solver in [`dubins`] (shortest path, path of a
//! given word, length, pose at an arc length, sampling at a fixed step, sub-paths), the
//! [`Robot`] description, the rectangular [`Workspace`], and the [`PrimitiveLibrary`] that
//! offers only primitives whose sample points stay in the workspace and out of masked cells.
//!
//! Central design decision: the solver is our own implementation of the Shkel & Lumelsky
//! formulation (as in Walker's C library, whose output the tests match), and the shortest-path
//! query prunes words by a cheap lower bound on their length instead of finishing all six,
//! which is what makes it fast enough to run inside the search tree. Everything is a plain
//! `Copy` value of `f64`s; there is no I/O and no randomness, so results are deterministic.
//! Batch sampling writes into caller-provided buffers.
//!
//! Features: `std` (default; without it the crate is `no_std` + `alloc` and uses `libm`),
//! `serde` (serialize poses, words and the robot, workspace and primitive-set configurations;
//! deserializing a [`Robot`] or [`Workspace`] validates it).
//!
//! ```
//! use pmcts_motion::{Pose2, PrimitiveLibrary, PrimitiveSet, Robot, Workspace, dubins};
//!
//! // A shortest Dubins path (a U-turn), its word, length and the pose half-way along it.
//! let path = dubins::shortest(
//!     Pose2::new(0.0, 0.0, 0.0),
//!     Pose2::new(0.0, 10.0, std::f64::consts::PI),
//!     1.0,
//! )
//! .unwrap();
//! assert_eq!(path.word(), dubins::Word::LSL);
//! assert!((path.length() - (8.0 + std::f64::consts::PI)).abs() < 1e-12);
//! let middle = path.sample(path.length() / 2.0);
//! assert!((middle.x - 1.0).abs() < 1e-12 && (middle.y - 5.0).abs() < 1e-12);
//! assert!((middle.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//!
//! // The paper's 15 primitives per pose, restricted to a 10 km x 10 km workspace.
//! let robot = Robot::new(1.0, 100.0, 50.0)?;
//! let library = PrimitiveLibrary::new(robot, &PrimitiveSet::paper([300.0, 600.0, 900.0]))?;
//! assert_eq!(library.len(), 15);
//! let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0)?;
//! let mut primitives = Vec::new();
//! // Near the east edge, heading east: only the shortest straight-ahead goals fit.
//! let offered = library.primitives_from(Pose2::new(9_500.0, 5_000.0, 0.0), &workspace, &mut primitives);
//! assert!(offered > 0 && offered < 15);
//! # Ok::<(), pmcts_motion::MotionError>(())
//! ```

#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

extern crate alloc;

pub mod dubins;
mod error;
mod math;
mod primitives;

pub use dubins::{DubinsPath, Word};
pub use error::MotionError;
pub use primitives::{Mask, Primitive, PrimitiveLibrary, PrimitiveSet, Robot, Workspace};

/// A planar pose: position `(x, y)` and heading `theta` in radians (counter-clockwise from the
/// x axis).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pose2 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// Heading in radians.
    pub theta: f64,
}

impl Pose2 {
    /// The pose `(x, y, theta)`.
    pub const fn new(x: f64, y: f64, theta: f64) -> Pose2 {
        Pose2 { x, y, theta }
    }

    /// Whether all three components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// Euclidean distance between the two positions.
    pub fn distance(&self, other: Pose2) -> f64 {
        let (dx, dy) = (other.x - self.x, other.y - self.y);
        math::sqrt(dx * dx + dy * dy)
    }

    /// `relative` (given in this pose's frame: `x` forward, `y` left) expressed in the world
    /// frame. The heading is `self.theta + relative.theta`, not normalised.
    pub fn compose(&self, relative: Pose2) -> Pose2 {
        let (sin_theta, cos_theta) = math::sin_cos(self.theta);
        Pose2 {
            x: self.x + cos_theta * relative.x - sin_theta * relative.y,
            y: self.y + sin_theta * relative.x + cos_theta * relative.y,
            theta: self.theta + relative.theta,
        }
    }
}
