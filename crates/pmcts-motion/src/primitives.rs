//! The robot description, the rectangular workspace and motion-primitive libraries.

use alloc::vec::Vec;
use core::f64::consts::PI;

use crate::dubins::{self, DubinsPath};
use crate::{MotionError, Pose2};

fn positive(name: &'static str, value: f64) -> Result<f64, MotionError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(MotionError::NotPositive { name, value })
    }
}

/// A Dubins-car robot: constant speed, minimum turning radius and the arc length between two
/// consecutive sensor samples.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Robot {
    speed: f64,
    min_turning_radius: f64,
    sampling_interval: f64,
}

impl Robot {
    /// A robot with the given speed (length per unit time), minimum turning radius and sampling
    /// interval (arc length). Errors unless all three are finite and positive.
    pub fn new(
        speed: f64,
        min_turning_radius: f64,
        sampling_interval: f64,
    ) -> Result<Robot, MotionError> {
        Ok(Robot {
            speed: positive("speed", speed)?,
            min_turning_radius: positive("min_turning_radius", min_turning_radius)?,
            sampling_interval: positive("sampling_interval", sampling_interval)?,
        })
    }

    /// Speed, in length per unit time.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Minimum turning radius: the radius of every Dubins arc the robot drives.
    pub fn min_turning_radius(&self) -> f64 {
        self.min_turning_radius
    }

    /// Arc length between consecutive samples.
    pub fn sampling_interval(&self) -> f64 {
        self.sampling_interval
    }

    /// Time the robot needs to drive `path`.
    pub fn travel_time(&self, path: &DubinsPath) -> f64 {
        path.length() / self.speed
    }

    /// Appends the poses where the robot samples while driving `path`: every sampling interval
    /// of arc length, starting one interval after the start (the start pose was sampled at the
    /// end of the previous path) and not past the end. Returns how many were appended.
    pub fn sample_along(&self, path: &DubinsPath, out: &mut Vec<Pose2>) -> usize {
        // Both arguments are validated positive and finite, so this cannot fail.
        path.sample_from(self.sampling_interval, self.sampling_interval, out)
            .unwrap_or(0)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Robot {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Fields {
            speed: f64,
            min_turning_radius: f64,
            sampling_interval: f64,
        }
        let fields = Fields::deserialize(deserializer)?;
        Robot::new(
            fields.speed,
            fields.min_turning_radius,
            fields.sampling_interval,
        )
        .map_err(serde::de::Error::custom)
    }
}

/// An axis-aligned rectangle the robot must stay in (bounds inclusive).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Workspace {
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
}

impl Workspace {
    /// The rectangle `[x_min, x_max] x [y_min, y_max]`. Errors unless all bounds are finite,
    /// `x_min < x_max` and `y_min < y_max`.
    pub fn new(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Result<Workspace, MotionError> {
        let finite = [x_min, x_max, y_min, y_max]
            .iter()
            .all(|bound| bound.is_finite());
        if finite && x_min < x_max && y_min < y_max {
            Ok(Workspace {
                x_min,
                x_max,
                y_min,
                y_max,
            })
        } else {
            Err(MotionError::InvalidWorkspace {
                x_min,
                x_max,
                y_min,
                y_max,
            })
        }
    }

    /// Lower x bound.
    pub fn x_min(&self) -> f64 {
        self.x_min
    }

    /// Upper x bound.
    pub fn x_max(&self) -> f64 {
        self.x_max
    }

    /// Lower y bound.
    pub fn y_min(&self) -> f64 {
        self.y_min
    }

    /// Upper y bound.
    pub fn y_max(&self) -> f64 {
        self.y_max
    }

    /// Whether the point lies in the rectangle (bounds included; NaN is outside).
    #[inline]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x_min && x <= self.x_max && y >= self.y_min && y <= self.y_max
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Workspace {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Fields {
            x_min: f64,
            x_max: f64,
            y_min: f64,
            y_max: f64,
        }
        let fields = Fields::deserialize(deserializer)?;
        Workspace::new(fields.x_min, fields.x_max, fields.y_min, fields.y_max)
            .map_err(serde::de::Error::custom)
    }
}

/// Points the robot must not enter (for example land cells of a sea-surface field).
///
/// Implemented for every `Fn(f64, f64) -> bool` closure, which gets `(x, y)` and returns `true`
/// for a masked point.
pub trait Mask {
    /// Whether the point `(x, y)` is masked.
    fn is_masked(&self, x: f64, y: f64) -> bool;
}

impl<F: Fn(f64, f64) -> bool> Mask for F {
    fn is_masked(&self, x: f64, y: f64) -> bool {
        self(x, y)
    }
}

/// How the goal poses of the primitives are laid out around the robot.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub enum PrimitiveSet {
    /// Goal poses on a fan: for every heading change `delta` in `n_headings` evenly spaced values
    /// from `-max_heading_change` to `max_heading_change` (just 0 when `n_headings` is 1) and
    /// every length `l` in `lengths`, the goal lies at distance `l` in direction `delta` from the
    /// robot, heading `delta` relative to the robot's heading. 5 headings and 3 lengths give the
    /// paper's 15 primitives per pose.
    Fan {
        /// Number of heading changes (at least 1).
        n_headings: usize,
        /// Straight-line distances from the robot to the goals (finite, positive).
        lengths: Vec<f64>,
        /// Largest heading change in radians, in `[0, pi]`.
        max_heading_change: f64,
    },
    /// Explicit goal poses in the robot's frame: `x` forward, `y` to the left, `theta` the
    /// heading relative to the robot's. Each must be finite and away from the robot.
    Goals(Vec<Pose2>),
}

impl PrimitiveSet {
    /// The paper's layout: 5 heading changes in `[-pi/3, pi/3]` and the three given lengths.
    pub fn paper(lengths: [f64; 3]) -> PrimitiveSet {
        PrimitiveSet::Fan {
            n_headings: 5,
            lengths: lengths.to_vec(),
            max_heading_change: PI / 3.0,
        }
    }

    /// Goal poses in the robot's frame, validated.
    fn relative_goals(&self) -> Result<Vec<Pose2>, MotionError> {
        match self {
            PrimitiveSet::Fan {
                n_headings,
                lengths,
                max_heading_change,
            } => {
                if *n_headings == 0 || lengths.is_empty() {
                    return Err(MotionError::EmptyPrimitiveSet);
                }
                if !(0.0..=PI).contains(max_heading_change) {
                    return Err(MotionError::HeadingChangeOutOfRange {
                        max_heading_change: *max_heading_change,
                    });
                }
                for &length in lengths {
                    positive("fan length", length)?;
                }
                let mut goals = Vec::with_capacity(n_headings * lengths.len());
                for heading_index in 0..*n_headings {
                    let delta = if *n_headings == 1 {
                        0.0
                    } else {
                        -max_heading_change
                            + 2.0 * max_heading_change * heading_index as f64
                                / (*n_headings - 1) as f64
                    };
                    let (sin_delta, cos_delta) = crate::math::sin_cos(delta);
                    for &length in lengths {
                        goals.push(Pose2::new(length * cos_delta, length * sin_delta, delta));
                    }
                }
                Ok(goals)
            }
            PrimitiveSet::Goals(goals) => {
                if goals.is_empty() {
                    return Err(MotionError::EmptyPrimitiveSet);
                }
                for goal in goals {
                    if !goal.is_finite() {
                        return Err(MotionError::NonFinitePose {
                            x: goal.x,
                            y: goal.y,
                            theta: goal.theta,
                        });
                    }
                    let distance = crate::math::sqrt(goal.x * goal.x + goal.y * goal.y);
                    positive("goal distance", distance)?;
                }
                Ok(goals.clone())
            }
        }
    }
}

/// One primitive offered at a pose: its position in the library and its Dubins path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// Index of the primitive in the library (stable across poses).
    pub index: usize,
    /// The path from the pose to the primitive's goal.
    pub path: DubinsPath,
}

/// The primitives a robot may choose from at any pose: shortest Dubins paths to goal poses laid
/// out in the robot's frame by a [`PrimitiveSet`].
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveLibrary {
    robot: Robot,
    relative_goals: Vec<Pose2>,
}

impl PrimitiveLibrary {
    /// A library for `robot` from `set`. Errors when the set is empty or has invalid values.
    pub fn new(robot: Robot, set: &PrimitiveSet) -> Result<PrimitiveLibrary, MotionError> {
        Ok(PrimitiveLibrary {
            robot,
            relative_goals: set.relative_goals()?,
        })
    }

    /// The robot the primitives are built for.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Number of primitives per pose (before workspace and mask checks).
    pub fn len(&self) -> usize {
        self.relative_goals.len()
    }

    /// Whether the library has no primitive (never true for a constructed library).
    pub fn is_empty(&self) -> bool {
        self.relative_goals.is_empty()
    }

    /// Goal poses in the robot's frame (`x` forward, `y` left, relative heading).
    pub fn relative_goals(&self) -> &[Pose2] {
        &self.relative_goals
    }

    /// The world goal pose of primitive `index` from `pose`; `None` for an index out of range.
    pub fn goal(&self, pose: Pose2, index: usize) -> Option<Pose2> {
        self.relative_goals
            .get(index)
            .map(|relative| pose.compose(*relative))
    }

    /// The path of primitive `index` from `pose`, without workspace or mask checks; `None` for
    /// an index out of range or a non-finite pose.
    pub fn path(&self, pose: Pose2, index: usize) -> Option<DubinsPath> {
        dubins::shortest(pose, self.goal(pose, index)?, self.robot.min_turning_radius)
    }

    /// Appends to `out` the primitives from `pose` whose sample points all lie in `workspace`,
    /// and returns how many were appended.
    ///
    /// The points checked are those of [`DubinsPath::sample_every`] at the robot's sampling
    /// interval: the start, every interval, and the end.
    pub fn primitives_from(
        &self,
        pose: Pose2,
        workspace: &Workspace,
        out: &mut Vec<Primitive>,
    ) -> usize {
        self.primitives_from_masked(pose, workspace, &|_: f64, _: f64| false, out)
    }

    /// Like [`primitives_from`](Self::primitives_from), and also skips primitives with a sample
    /// point that `mask` reports as masked.
    pub fn primitives_from_masked<M: Mask + ?Sized>(
        &self,
        pose: Pose2,
        workspace: &Workspace,
        mask: &M,
        out: &mut Vec<Primitive>,
    ) -> usize {
        let before = out.len();
        let step = self.robot.sampling_interval;
        for index in 0..self.relative_goals.len() {
            let Some(path) = self.path(pose, index) else {
                continue;
            };
            let admissible = path.all_samples(step, |sample| {
                workspace.contains(sample.x, sample.y) && !mask.is_masked(sample.x, sample.y)
            });
            if admissible {
                out.push(Primitive { index, path });
            }
        }
        out.len() - before
    }
}
