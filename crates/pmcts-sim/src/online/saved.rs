//! An [`OnlinePlanner`] saved to a file and restored from it, for a robot that reboots
//! mid-mission.
//!
//! The file holds everything the planner needs and nothing it can rebuild: the mission and
//! planner configuration (as JSON text, which round-trips every `f64`), the planning grid, the
//! mask as the raster of allowed cells the planner checks, the search budget, and the
//! [`PlannerState`] (samples, hyperparameters, inducing points, random streams, decision
//! count). The GP model is rebuilt from the state exactly as a resumed mission rebuilds it, so
//! a restored planner plans bit for bit as the one that was saved.
//!
//! Format: the mission checkpoint's ([`crate::checkpoint`]): bincode behind the checkpoint
//! format version and a tag that marks a saved planner, followed by a 64-bit FNV-1a checksum;
//! written to a temporary file and renamed, so a crash mid-write never leaves a torn file. A
//! truncated, damaged or altered file, or one of another format, is an error naming it.

use std::path::Path;
use std::time::Duration;

use pmcts_core::search::Budget;
use serde::{Deserialize, Serialize};

use super::{OnlinePlanner, PlannerState};
use crate::SimError;
use crate::checkpoint::{self, Checkpoint, FORMAT_VERSION};
use crate::config::{MissionConfig, PlannerConfig};
use crate::world::{CellMask, GridSpec, Mask};

/// Marks a saved planner where a mission checkpoint has its mission's fingerprint
/// (`b"pmctsOPL"` read as a little-endian `u64`).
const SAVED_PLANNER: u64 = u64::from_le_bytes(*b"pmctsOPL");

/// The contents of a saved planner.
#[derive(Debug, Serialize, Deserialize)]
struct SavedPlanner {
    mission: String,
    planner: String,
    area: GridSpec,
    /// The raster of allowed cells ([`crate::safety::SafeArea`]'s), if there is a mask.
    mask: Option<(GridSpec, Vec<bool>)>,
    max_iterations: u64,
    /// The wall-time limit in nanoseconds.
    max_time: Option<u64>,
    state: PlannerState,
}

fn encode_json<T: Serialize>(value: &T, key: &str) -> Result<String, SimError> {
    serde_json::to_string(value).map_err(|error| SimError::config(key, error.to_string()))
}

fn corrupt(path: &Path, reason: String) -> SimError {
    SimError::Checkpoint {
        path: path.to_owned(),
        reason,
    }
}

impl OnlinePlanner {
    /// Saves the whole planner to `path` (atomically: a temporary file, then a rename), to
    /// restore it with [`OnlinePlanner::load`] after a restart.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `mission.search.reuse_tree`) when the search keeps its
    /// tree between decisions (the tree is not saved, so the restored planner would plan
    /// differently); [`SimError::Io`] or [`SimError::Checkpoint`] when the file cannot be
    /// written.
    pub fn save(&self, path: &Path) -> Result<(), SimError> {
        checkpoint::save(path, &self.saved()?)
    }

    /// The bytes [`OnlinePlanner::save`] writes, for a caller that stores them elsewhere;
    /// [`OnlinePlanner::from_bytes`] reads them.
    ///
    /// # Errors
    /// As [`OnlinePlanner::save`].
    pub fn to_bytes(&self) -> Result<Vec<u8>, SimError> {
        checkpoint::encode(Path::new("<planner>"), &self.saved()?)
    }

    /// The planner saved at `path` by [`OnlinePlanner::save`].
    ///
    /// # Errors
    /// [`SimError::Io`] when it cannot be read; [`SimError::Checkpoint`] naming the file when
    /// it is truncated, damaged, altered, of another format version, or not a saved planner;
    /// the errors of [`OnlinePlanner::new`] if its configuration is no longer valid.
    pub fn load(path: &Path) -> Result<OnlinePlanner, SimError> {
        let bytes = std::fs::read(path).map_err(|source| SimError::io(path, source))?;
        OnlinePlanner::decode(&bytes, path)
    }

    /// The planner whose bytes [`OnlinePlanner::to_bytes`] gave.
    ///
    /// # Errors
    /// As [`OnlinePlanner::load`], naming the file `<planner>`.
    pub fn from_bytes(bytes: &[u8]) -> Result<OnlinePlanner, SimError> {
        OnlinePlanner::decode(bytes, Path::new("<planner>"))
    }

    fn saved(&self) -> Result<Checkpoint<SavedPlanner>, SimError> {
        if self.config.search.reuse_tree {
            return Err(SimError::config(
                "mission.search.reuse_tree",
                "must be false to save a planner: the search tree kept between decisions is \
                 not saved",
            ));
        }
        let budget = self.planner.budget();
        let max_iterations = budget.map_or(self.config.search.iterations as u64, |budget| {
            budget.max_iterations
        });
        let max_time = budget
            .and_then(|budget| budget.max_time)
            .map(|time| u64::try_from(time.as_nanos()).unwrap_or(u64::MAX));
        Ok(Checkpoint {
            format_version: FORMAT_VERSION,
            fingerprint: SAVED_PLANNER,
            state: SavedPlanner {
                mission: encode_json(&self.config, "mission")?,
                planner: encode_json(self.planner.config(), "planner")?,
                area: self.planning,
                mask: self
                    .area
                    .mask_raster()
                    .map(|(grid, allowed)| (grid, allowed.to_vec())),
                max_iterations,
                max_time,
                state: self.state.clone(),
            },
        })
    }

    fn decode(bytes: &[u8], path: &Path) -> Result<OnlinePlanner, SimError> {
        let saved: Checkpoint<SavedPlanner> =
            checkpoint::decode_kind(bytes, path, SAVED_PLANNER, checkpoint::PLANNER)?;
        let saved = saved.state;
        let mission: MissionConfig = serde_json::from_str(&saved.mission)
            .map_err(|error| corrupt(path, format!("its mission does not parse: {error}")))?;
        let planner: PlannerConfig = serde_json::from_str(&saved.planner)
            .map_err(|error| corrupt(path, format!("its planner does not parse: {error}")))?;
        let mask = saved
            .mask
            .map(|(grid, allowed)| CellMask::new(grid, allowed))
            .transpose()?;
        let mut online = OnlinePlanner::build(
            &mission.validate()?,
            &planner.validate()?,
            saved.area,
            mask.as_ref().map(|mask| mask as &dyn Mask),
            saved.state,
        )?;
        let budget = Budget {
            max_iterations: saved.max_iterations,
            max_time: saved.max_time.map(Duration::from_nanos),
        };
        online.set_budget(budget)?;
        Ok(online)
    }
}
