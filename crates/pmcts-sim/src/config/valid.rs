//! Configurations that passed validation: the types a world, a mission, an online planner and a
//! decider are built from, so that validation runs once and cannot be skipped.
//!
//! `validate` (keys under `world.`, `mission.`, `planner.`) or `validate_at` (keys under another
//! prefix) checks every value and returns the configuration wrapped in its valid type; nothing
//! else makes one, and none can be changed (each derefs to its configuration, read-only). To
//! change a value, take the configuration out ([`ValidMission::into_inner`]), change it and
//! validate again. A valid type serializes as its configuration.
//!
//! ```
//! use pmcts_sim::config::{MissionConfig, ValidMission};
//!
//! let mut mission = MissionConfig::default();
//! mission.sample_budget = 0;
//! let error = mission.validate().unwrap_err();
//! assert_eq!(error.to_string(), "mission.sample_budget must be > 0, got 0");
//! mission.sample_budget = 200;
//! let mission: ValidMission = mission.validate()?;
//! assert_eq!(mission.sample_budget, 200);
//! # Ok::<(), pmcts_sim::SimError>(())
//! ```

use std::ops::Deref;

use serde::Serialize;

use crate::SimError;
use crate::config::{MissionConfig, PlannerConfig, WorldConfig};

/// A [`WorldConfig`] whose every value was checked ([`WorldConfig::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct ValidWorld(WorldConfig);

/// A [`MissionConfig`] whose every value was checked ([`MissionConfig::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct ValidMission(MissionConfig);

/// A [`PlannerConfig`] whose every value was checked ([`PlannerConfig::validate`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct ValidPlanner(PlannerConfig);

impl WorldConfig {
    /// Checks every value; keys are reported under `world.`.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the first key out of range.
    pub fn validate(&self) -> Result<ValidWorld, SimError> {
        self.validate_at("world")
    }

    /// Checks every value; keys are reported under `prefix.`.
    ///
    /// # Errors
    /// As [`WorldConfig::validate`].
    pub fn validate_at(&self, prefix: &str) -> Result<ValidWorld, SimError> {
        self.check_at(prefix)?;
        Ok(ValidWorld(self.clone()))
    }
}

impl MissionConfig {
    /// Checks every value; keys are reported under `mission.`.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the first key out of range.
    pub fn validate(&self) -> Result<ValidMission, SimError> {
        self.validate_at("mission")
    }

    /// Checks every value; keys are reported under `prefix.`.
    ///
    /// # Errors
    /// As [`MissionConfig::validate`].
    pub fn validate_at(&self, prefix: &str) -> Result<ValidMission, SimError> {
        self.check_at(prefix)?;
        Ok(ValidMission(self.clone()))
    }
}

impl PlannerConfig {
    /// Checks every value; keys are reported under `planner.`.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the first key out of range.
    pub fn validate(&self) -> Result<ValidPlanner, SimError> {
        self.validate_at("planner")
    }

    /// Checks every value; keys are reported under `prefix.` (e.g. `planners[2]`).
    ///
    /// # Errors
    /// As [`PlannerConfig::validate`].
    pub fn validate_at(&self, prefix: &str) -> Result<ValidPlanner, SimError> {
        self.check_at(prefix)?;
        Ok(ValidPlanner(self.clone()))
    }
}

impl ValidWorld {
    /// The configuration, to change it (and validate it again).
    pub fn into_inner(self) -> WorldConfig {
        self.0
    }
}

impl ValidMission {
    /// The configuration, to change it (and validate it again).
    pub fn into_inner(self) -> MissionConfig {
        self.0
    }
}

impl ValidPlanner {
    /// The configuration, to change it (and validate it again).
    pub fn into_inner(self) -> PlannerConfig {
        self.0
    }
}

impl Deref for ValidWorld {
    type Target = WorldConfig;

    fn deref(&self) -> &WorldConfig {
        &self.0
    }
}

impl Deref for ValidMission {
    type Target = MissionConfig;

    fn deref(&self) -> &MissionConfig {
        &self.0
    }
}

impl Deref for ValidPlanner {
    type Target = PlannerConfig;

    fn deref(&self) -> &PlannerConfig {
        &self.0
    }
}
