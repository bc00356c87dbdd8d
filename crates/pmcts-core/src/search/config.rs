//! Search parameters ([`SearchConfig`], [`Budget`], [`Horizon`], [`ReturnScaling`],
//! [`Normalization`]) and their validation ([`ConfigError`]).

use core::fmt;
use core::time::Duration;

/// How much a search may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Budget {
    /// The most iterations a search runs (at least 1).
    pub max_iterations: u64,
    /// An optional wall-time limit, checked before every iteration.
    #[cfg_attr(feature = "serde", serde(default))]
    pub max_time: Option<Duration>,
}

impl Budget {
    /// At most `max_iterations` iterations.
    pub const fn iterations(max_iterations: u64) -> Self {
        Self {
            max_iterations,
            max_time: None,
        }
    }

    /// At most `max_iterations` iterations and at most `max_time` of wall time.
    pub const fn iterations_and_time(max_iterations: u64, max_time: Duration) -> Self {
        Self {
            max_iterations,
            max_time: Some(max_time),
        }
    }
}

/// How mean returns are scaled before the UCB bound is added (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Normalization {
    /// Per objective, by the minimum and maximum return seen so far in the search.
    #[default]
    MinMax,
    /// Raw means; use only when returns already lie in `[0, 1]`.
    None,
}

/// How long a trajectory (tree path plus rollout) is; see the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Horizon {
    /// The tree path, then [`SearchConfig::rollout_depth`] rollout steps: trajectories through
    /// deeper parts of the tree are longer.
    #[default]
    TreePlusRollout,
    /// Every trajectory has exactly this many steps (at least 1) unless it reaches a terminal
    /// state or a state without actions first. The tree is not expanded below this depth, and
    /// [`SearchConfig::rollout_depth`] is not used.
    Fixed(u32),
}

/// What a trajectory backs up; see the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ReturnScaling {
    /// The sum of the step rewards.
    #[default]
    Total,
    /// The sum of the step rewards divided by the sum of their
    /// [`Problem::step_cost`](crate::search::Problem::step_cost)s (the sum itself when the costs
    /// add up to 0).
    PerCost,
}

/// Search parameters, checked by [`SearchConfig::validate`] (and by
/// [`Search::new`](crate::search::Search::new)).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SearchConfig {
    /// Iterations and optional wall time.
    pub budget: Budget,
    /// The deepest tree node that may be expanded (the root has depth 0); `None` for no limit.
    pub max_depth: Option<u32>,
    /// The most steps of the rollout after the tree path ([`Horizon::TreePlusRollout`] only).
    pub rollout_depth: u32,
    /// How long a trajectory is.
    pub horizon: Horizon,
    /// Whether a trajectory backs up its total return or its return per unit of cost.
    pub return_scaling: ReturnScaling,
    /// Multiplies the exploration bonus; 1.0 is the paper's bound, 0 is greedy.
    pub exploration: f64,
    /// How mean returns are scaled before the bound is added.
    pub normalization: Normalization,
    /// Whether [`Search::advance`](crate::search::Search::advance) keeps the chosen child's
    /// subtree as the next root.
    pub reuse_tree: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            budget: Budget::iterations(1000),
            max_depth: None,
            rollout_depth: 5,
            horizon: Horizon::TreePlusRollout,
            return_scaling: ReturnScaling::Total,
            exploration: 1.0,
            normalization: Normalization::MinMax,
            reuse_tree: false,
        }
    }
}

impl SearchConfig {
    /// Checks every invariant the search relies on.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.budget.max_iterations == 0 {
            return Err(ConfigError::ZeroIterations);
        }
        if self.budget.max_time == Some(Duration::ZERO) {
            return Err(ConfigError::ZeroTime);
        }
        if self.horizon == Horizon::Fixed(0) {
            return Err(ConfigError::ZeroHorizon);
        }
        if !(self.exploration.is_finite() && self.exploration >= 0.0) {
            return Err(ConfigError::InvalidExploration {
                value: self.exploration,
            });
        }
        Ok(())
    }

    /// The deepest a tree path may reach: [`max_depth`](Self::max_depth), capped by a fixed
    /// horizon.
    #[inline]
    pub(crate) fn tree_depth_limit(&self) -> Option<u32> {
        match self.horizon {
            Horizon::TreePlusRollout => self.max_depth,
            Horizon::Fixed(steps) => Some(self.max_depth.map_or(steps, |max| max.min(steps))),
        }
    }

    /// The most rollout steps after a tree path of `tree_depth` steps: a fixed horizon fills up
    /// what the tree path left.
    #[inline]
    pub(crate) fn rollout_steps(&self, tree_depth: u32) -> u32 {
        match self.horizon {
            Horizon::TreePlusRollout => self.rollout_depth,
            Horizon::Fixed(steps) => steps.saturating_sub(tree_depth),
        }
    }
}

/// A search configuration that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `budget.max_iterations` was 0.
    ZeroIterations,
    /// `budget.max_time` was zero.
    ZeroTime,
    /// The problem has no objectives.
    ZeroObjectives,
    /// `horizon` was `Fixed(0)`.
    ZeroHorizon,
    /// `exploration` must be finite and non-negative.
    InvalidExploration {
        /// The value given.
        value: f64,
    },
    /// A normalisation range floor must hold one finite, non-negative value per objective.
    RangeFloor {
        /// Values given.
        len: usize,
        /// Objectives of the search.
        n_objectives: usize,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ZeroIterations => write!(f, "budget.max_iterations must be at least 1, got 0"),
            Self::ZeroTime => write!(f, "budget.max_time must be positive, got 0"),
            Self::ZeroObjectives => write!(f, "the number of objectives must be at least 1, got 0"),
            Self::ZeroHorizon => write!(f, "a fixed horizon must be at least 1 step, got 0"),
            Self::InvalidExploration { value } => {
                write!(
                    f,
                    "exploration must be finite and non-negative, got {value}"
                )
            }
            Self::RangeFloor { len, n_objectives } => write!(
                f,
                "a range floor must hold {n_objectives} finite, non-negative values (one per \
                 objective), got {len} values or a negative or non-finite one"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_horizon_caps_the_tree_and_fills_up_the_rollout() {
        // (horizon, max_depth, tree path length, tree depth limit, rollout steps)
        let table = [
            (Horizon::TreePlusRollout, None, 3, None, 5),
            (Horizon::TreePlusRollout, Some(2), 2, Some(2), 5),
            (Horizon::Fixed(10), None, 3, Some(10), 7),
            (Horizon::Fixed(10), Some(4), 4, Some(4), 6),
            (Horizon::Fixed(3), Some(8), 3, Some(3), 0),
        ];
        for (horizon, max_depth, tree_depth, limit, rollout_steps) in table {
            let config = SearchConfig {
                horizon,
                max_depth,
                rollout_depth: 5,
                ..SearchConfig::default()
            };
            assert_eq!(
                config.tree_depth_limit(),
                limit,
                "{horizon:?} {max_depth:?}"
            );
            assert_eq!(
                config.rollout_steps(tree_depth),
                rollout_steps,
                "{horizon:?}"
            );
        }
    }
}
