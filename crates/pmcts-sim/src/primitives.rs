//! The robot's motion primitives, solved once per mission in the robot's frame.
//!
//! The search ([`crate::problem`]) moves the table's sample points to a pose at every step, and
//! the admissibility rule ([`crate::safety`]) checks its check points there: both read this
//! table, neither owns it.

use pmcts_motion::{Pose2, PrimitiveLibrary, PrimitiveSet, Robot};

use crate::SimError;
use crate::config::MissionConfig;

/// The shape of one primitive in the robot's frame (start at the origin, heading +x).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PrimitiveShape {
    /// Where the robot samples while driving it (every sampling interval, not the start).
    pub(crate) samples: Vec<Pose2>,
    /// The end pose.
    pub(crate) end: Pose2,
}

/// The motion-primitive library with every primitive solved once in the robot's frame.
///
/// Dubins paths are invariant under rigid motions, so the path of primitive `i` from any pose is
/// the path from the origin moved to that pose; the table stores its sample points and check
/// points in the robot frame, and a planning step only transforms them.
#[derive(Clone, Debug)]
pub struct PrimitiveTable {
    library: PrimitiveLibrary,
    pub(crate) shapes: Vec<PrimitiveShape>,
}

impl PrimitiveTable {
    /// The table of the mission's robot and primitive set.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the robot key the motion crate rejected.
    pub fn new(mission: &MissionConfig) -> Result<PrimitiveTable, SimError> {
        let robot_config = &mission.robot;
        let robot = Robot::new(
            1.0,
            robot_config.turning_radius,
            robot_config.sampling_interval,
        )
        .map_err(|error| SimError::config("mission.robot", error.to_string()))?;
        let set = PrimitiveSet::Fan {
            n_headings: robot_config.primitives.n_headings,
            lengths: robot_config.primitives.lengths.clone(),
            max_heading_change: robot_config.primitives.max_heading_change,
        };
        let library = PrimitiveLibrary::new(robot, &set)
            .map_err(|error| SimError::config("mission.robot.primitives", error.to_string()))?;
        let origin = Pose2::new(0.0, 0.0, 0.0);
        let mut shapes = Vec::with_capacity(library.len());
        for index in 0..library.len() {
            let path = library.path(origin, index).ok_or_else(|| {
                SimError::config(
                    "mission.robot.primitives",
                    format!("primitive {index} has no Dubins path"),
                )
            })?;
            let mut samples = Vec::new();
            robot.sample_along(&path, &mut samples);
            shapes.push(PrimitiveShape {
                samples,
                end: path.end(),
            });
        }
        Ok(PrimitiveTable { library, shapes })
    }

    /// The underlying library (for driving a primitive from an actual pose).
    pub fn library(&self) -> &PrimitiveLibrary {
        &self.library
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether the table is empty (never, for a constructed table).
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Most samples any primitive takes.
    pub fn max_samples_per_primitive(&self) -> usize {
        self.shapes
            .iter()
            .map(|s| s.samples.len())
            .max()
            .unwrap_or(0)
    }
}
