//! A weighted-sum view of a multi-objective problem, for linearly scalarised baselines.
//!
//! [`Scalarized`] wraps any [`Problem`] and reports one objective, `sum_d w_d r_d`. Running the
//! ordinary search on it is linearly scalarised UCT, the baseline that Pareto MCTS is compared
//! against: whatever the weights, it can only reach points on the convex hull of the Pareto front.

use crate::search::Problem;
use alloc::vec;
use alloc::vec::Vec;
use core::fmt;

/// Weights that cannot scalarise the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ScalarizeError {
    /// The number of weights differs from the problem's number of objectives.
    WeightCount {
        /// The problem's number of objectives.
        expected: usize,
        /// The number of weights given.
        found: usize,
    },
    /// A weight is NaN or infinite.
    NonFiniteWeight {
        /// Index of the weight.
        index: usize,
    },
}

impl fmt::Display for ScalarizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WeightCount { expected, found } => {
                write!(
                    f,
                    "got {found} weights for a problem with {expected} objectives"
                )
            }
            Self::NonFiniteWeight { index } => write!(f, "weight {index} is NaN or infinite"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ScalarizeError {}

/// A problem whose reward is the weighted sum of another problem's rewards.
#[derive(Clone, Debug)]
pub struct Scalarized<P> {
    inner: P,
    weights: Vec<f64>,
    scratch: Vec<f64>,
}

impl<P: Problem> Scalarized<P> {
    /// Wraps `inner` with one weight per objective.
    pub fn new(inner: P, weights: &[f64]) -> Result<Self, ScalarizeError> {
        let expected = inner.n_objectives();
        if weights.len() != expected {
            return Err(ScalarizeError::WeightCount {
                expected,
                found: weights.len(),
            });
        }
        if let Some(index) = weights.iter().position(|w| !w.is_finite()) {
            return Err(ScalarizeError::NonFiniteWeight { index });
        }
        Ok(Self {
            inner,
            weights: weights.to_vec(),
            scratch: vec![0.0; expected],
        })
    }

    /// The wrapped problem.
    pub fn inner(&self) -> &P {
        &self.inner
    }

    /// The wrapped problem, mutably (e.g. to update it between searches).
    pub fn inner_mut(&mut self) -> &mut P {
        &mut self.inner
    }

    /// The weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
}

impl<P: Problem> Problem for Scalarized<P> {
    type State = P::State;
    type Action = P::Action;

    fn n_objectives(&self) -> usize {
        1
    }

    fn actions(&self, state: &Self::State, actions: &mut Vec<Self::Action>) {
        self.inner.actions(state, actions);
    }

    fn step(
        &mut self,
        state: &Self::State,
        action: &Self::Action,
        reward: &mut [f64],
    ) -> Self::State {
        self.scratch.fill(0.0);
        let next = self.inner.step(state, action, &mut self.scratch);
        reward[0] = self
            .scratch
            .iter()
            .zip(&self.weights)
            .map(|(r, w)| r * w)
            .sum();
        next
    }

    fn begin_trajectory(&mut self, root: &Self::State) {
        self.inner.begin_trajectory(root);
    }

    fn begin_rollout(&mut self, state: &Self::State) {
        self.inner.begin_rollout(state);
    }

    fn is_terminal(&self, state: &Self::State) -> bool {
        self.inner.is_terminal(state)
    }

    fn step_cost(&self, state: &Self::State, action: &Self::Action) -> f64 {
        self.inner.step_cost(state, action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testbeds::{DeepSeaTreasure, Move};

    #[test]
    fn weighted_sum_of_the_inner_rewards() {
        let mut problem = Scalarized::new(DeepSeaTreasure::new(), &[0.5, 2.0]).unwrap();
        let mut reward = [0.0];
        // One step down from the start reaches the treasure of value 1 at a time cost of 1.
        let state = problem.step(&DeepSeaTreasure::start(), &Move::Down, &mut reward);
        assert_eq!(reward[0], 0.5 * 1.0 - 2.0 * 1.0);
        assert!(problem.is_terminal(&state));
        assert_eq!(problem.n_objectives(), 1);
    }

    #[test]
    fn bad_weights_are_errors() {
        assert_eq!(
            Scalarized::new(DeepSeaTreasure::new(), &[1.0]).unwrap_err(),
            ScalarizeError::WeightCount {
                expected: 2,
                found: 1
            }
        );
        assert_eq!(
            Scalarized::new(DeepSeaTreasure::new(), &[1.0, f64::NAN]).unwrap_err(),
            ScalarizeError::NonFiniteWeight { index: 1 }
        );
    }
}
