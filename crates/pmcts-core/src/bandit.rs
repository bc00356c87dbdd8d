//! Multi-armed bandits with vector rewards (Pareto UCB) and scalar rewards (UCB1).
//!
//! Both are usable on their own, outside a tree: `select` an arm, pull it, `update` with the
//! reward. The search tree uses the same bound ([`pareto_ucb_bonus`]) at every node.
//!
//! [`ParetoUcb`] is Policy 1 of Chen & Liu (Eq. 3): play every arm once; afterwards compute for
//! each arm `k` the vector `U(k) = mean_k + sqrt((4 ln n + ln D) / (2 n_k))` (the same bonus added
//! to every objective), keep the arms whose `U` vectors are non-dominated, and choose one of them
//! uniformly at random. The bound assumes rewards in `[0, 1]`.

use crate::chooser::{Candidates, ChildChooser, Uniform};
use crate::pareto::non_dominated_into;
use crate::random::uniform_index;
use alloc::vec;
use alloc::vec::Vec;
use core::fmt;
use rand_core::RngCore;

/// The exploration bonus of Pareto UCB for an arm pulled `n_pulls` times out of `n_total`, with
/// `n_objectives` objectives: `sqrt((4 ln n + ln D) / (2 n_k))`.
///
/// With one objective this is UCB1's `sqrt(2 ln n / n_k)`.
#[inline]
pub fn pareto_ucb_bonus(n_total: u64, n_pulls: u64, n_objectives: usize) -> f64 {
    pareto_ucb_bonus_over(pareto_ucb_numerator(n_total, n_objectives), n_pulls)
}

/// The part of [`pareto_ucb_bonus`] that all arms of one selection share, `4 ln n + ln D`:
/// computed once per selection, so that the logarithms are not taken once per arm.
#[inline]
pub(crate) fn pareto_ucb_numerator(n_total: u64, n_objectives: usize) -> f64 {
    pareto_ucb_numerator_of_logs(libm::log(n_total as f64), libm::log(n_objectives as f64))
}

/// [`pareto_ucb_numerator`] from the logarithms `ln n` and `ln D` (the same bits when they are
/// `libm::log` of the same values), for a search that keeps them instead of taking them anew.
#[inline]
pub(crate) fn pareto_ucb_numerator_of_logs(log_n_total: f64, log_n_objectives: f64) -> f64 {
    4.0 * log_n_total + log_n_objectives
}

/// [`pareto_ucb_bonus`] of an arm pulled `n_pulls` times, from the selection's
/// [`pareto_ucb_numerator`] (the same bits).
#[inline]
pub(crate) fn pareto_ucb_bonus_over(numerator: f64, n_pulls: u64) -> f64 {
    libm::sqrt(numerator / (2.0 * n_pulls as f64))
}

/// Why a bandit could not be built or updated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum BanditError {
    /// A bandit needs at least one arm.
    ZeroArms,
    /// A bandit needs at least one objective.
    ZeroObjectives,
    /// The arm index is not below the number of arms.
    ArmOutOfRange {
        /// The arm given.
        arm: usize,
        /// The number of arms.
        n_arms: usize,
    },
    /// The reward vector has the wrong length.
    RewardDimension {
        /// The number of objectives.
        expected: usize,
        /// The length of the reward given.
        found: usize,
    },
    /// A reward component is NaN or infinite.
    NonFiniteReward {
        /// The objective whose reward was not finite.
        objective: usize,
    },
}

impl fmt::Display for BanditError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ZeroArms => write!(f, "a bandit needs at least one arm"),
            Self::ZeroObjectives => write!(f, "a bandit needs at least one objective"),
            Self::ArmOutOfRange { arm, n_arms } => {
                write!(
                    f,
                    "arm {arm} is out of range for a bandit with {n_arms} arms"
                )
            }
            Self::RewardDimension { expected, found } => {
                write!(f, "reward has {found} objectives, expected {expected}")
            }
            Self::NonFiniteReward { objective } => {
                write!(f, "reward for objective {objective} is NaN or infinite")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for BanditError {}

/// Pareto UCB: a multi-objective bandit whose choices converge to the Pareto-optimal arms.
///
/// ```
/// use pmcts_core::bandit::ParetoUcb;
/// use rand_chacha::ChaCha8Rng;
/// use rand_core::SeedableRng;
///
/// // Arm 0 is dominated by arm 1; arms 1 and 2 are incomparable.
/// let means = [[0.2, 0.2], [0.8, 0.3], [0.3, 0.8]];
/// let mut bandit = ParetoUcb::new(3, 2).unwrap();
/// let mut rng = ChaCha8Rng::seed_from_u64(7);
/// for _ in 0..2000 {
///     let arm = bandit.select(&mut rng);
///     bandit.update(arm, &means[arm]).unwrap();
/// }
/// assert!(bandit.pulls(0) < bandit.pulls(1) && bandit.pulls(0) < bandit.pulls(2));
/// ```
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParetoUcb {
    n_objectives: usize,
    n_pulls: Vec<u64>,
    /// Row-major: arm `k`'s reward sums are `reward_sums[k * D..(k + 1) * D]`.
    reward_sums: Vec<f64>,
    exploration: f64,
}

impl ParetoUcb {
    /// A bandit with `n_arms` arms and `n_objectives` objectives, no pulls yet.
    pub fn new(n_arms: usize, n_objectives: usize) -> Result<Self, BanditError> {
        if n_arms == 0 {
            return Err(BanditError::ZeroArms);
        }
        if n_objectives == 0 {
            return Err(BanditError::ZeroObjectives);
        }
        Ok(Self {
            n_objectives,
            n_pulls: vec![0; n_arms],
            reward_sums: vec![0.0; n_arms * n_objectives],
            exploration: 1.0,
        })
    }

    /// Scales the exploration bonus (1.0, the default, is the paper's bound). Values that are
    /// negative or not finite are clamped to 0 (pure exploitation).
    #[must_use]
    pub fn with_exploration(mut self, exploration: f64) -> Self {
        self.exploration = if exploration.is_finite() && exploration > 0.0 {
            exploration
        } else {
            0.0
        };
        self
    }

    /// The number of arms.
    pub fn n_arms(&self) -> usize {
        self.n_pulls.len()
    }

    /// The number of objectives, `D`.
    pub fn n_objectives(&self) -> usize {
        self.n_objectives
    }

    /// How often `arm` was pulled (0 for an arm out of range).
    pub fn pulls(&self, arm: usize) -> u64 {
        self.n_pulls.get(arm).copied().unwrap_or(0)
    }

    /// The mean reward vector of `arm`, or `None` if it was never pulled or is out of range.
    pub fn mean(&self, arm: usize) -> Option<Vec<f64>> {
        let pulls = *self.n_pulls.get(arm)?;
        (pulls > 0).then(|| self.sums(arm).iter().map(|&s| s / pulls as f64).collect())
    }

    /// The Pareto UCB vectors of every arm, row-major; `None` until every arm was pulled once.
    pub fn ucb_vectors(&self) -> Option<Vec<f64>> {
        if self.n_pulls.contains(&0) {
            return None;
        }
        let n_total: u64 = self.n_pulls.iter().sum();
        let mut ucb = Vec::with_capacity(self.reward_sums.len());
        let numerator = pareto_ucb_numerator(n_total, self.n_objectives);
        for (arm, &pulls) in self.n_pulls.iter().enumerate() {
            let bonus = self.exploration * pareto_ucb_bonus_over(numerator, pulls);
            ucb.extend(self.sums(arm).iter().map(|&s| s / pulls as f64 + bonus));
        }
        Some(ucb)
    }

    /// The arm to pull next: the first arm never pulled, otherwise one of the arms with a
    /// non-dominated UCB vector, uniformly at random.
    pub fn select<R: RngCore>(&self, rng: &mut R) -> usize {
        self.select_with(&mut Uniform, rng)
    }

    /// As [`select`](Self::select), with `chooser` picking among the non-dominated arms.
    pub fn select_with<C: ChildChooser, R: RngCore>(&self, chooser: &mut C, rng: &mut R) -> usize {
        if let Some(untried) = self.n_pulls.iter().position(|&pulls| pulls == 0) {
            return untried;
        }
        let ucb = self.ucb_vectors().unwrap_or_default();
        let means: Vec<f64> = (0..self.n_arms())
            .flat_map(|arm| {
                let pulls = self.n_pulls[arm] as f64;
                self.sums(arm).iter().map(move |&s| s / pulls)
            })
            .collect();
        let mut front = Vec::new();
        non_dominated_into(&ucb, self.n_objectives, &mut front);
        let candidates = Candidates {
            indices: &front,
            ucb: &ucb,
            means: &means,
            n_objectives: self.n_objectives,
        };
        let chosen = chooser.choose(&candidates, rng);
        if front.contains(&chosen) {
            chosen
        } else {
            front[uniform_index(rng, front.len())]
        }
    }

    /// Records a pull of `arm` with the given reward vector (each component in `[0, 1]` for the
    /// bound to hold).
    pub fn update(&mut self, arm: usize, reward: &[f64]) -> Result<(), BanditError> {
        let n_arms = self.n_arms();
        if arm >= n_arms {
            return Err(BanditError::ArmOutOfRange { arm, n_arms });
        }
        if reward.len() != self.n_objectives {
            return Err(BanditError::RewardDimension {
                expected: self.n_objectives,
                found: reward.len(),
            });
        }
        if let Some(objective) = reward.iter().position(|r| !r.is_finite()) {
            return Err(BanditError::NonFiniteReward { objective });
        }
        self.n_pulls[arm] += 1;
        let start = arm * self.n_objectives;
        for (sum, &r) in self.reward_sums[start..start + self.n_objectives]
            .iter_mut()
            .zip(reward)
        {
            *sum += r;
        }
        Ok(())
    }

    fn sums(&self, arm: usize) -> &[f64] {
        &self.reward_sums[arm * self.n_objectives..(arm + 1) * self.n_objectives]
    }
}

/// UCB1 (Auer et al. 2002) for scalar rewards in `[0, 1]`: play every arm once, then the arm
/// maximising `mean_k + sqrt(2 ln n / n_k)`, ties broken uniformly at random.
///
/// This is [`ParetoUcb`] with one objective (its bonus is then exactly UCB1's, and the
/// non-dominated set of scalars is the set of maximisers), with a scalar interface for baselines.
///
/// ```
/// use pmcts_core::bandit::Ucb1;
/// use rand_chacha::ChaCha8Rng;
/// use rand_core::SeedableRng;
///
/// let means = [0.1, 0.9];
/// let mut bandit = Ucb1::new(2).unwrap();
/// let mut rng = ChaCha8Rng::seed_from_u64(1);
/// for _ in 0..500 {
///     let arm = bandit.select(&mut rng);
///     bandit.update(arm, means[arm]).unwrap();
/// }
/// assert!(bandit.pulls(1) > 10 * bandit.pulls(0));
/// ```
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Ucb1(ParetoUcb);

impl Ucb1 {
    /// A bandit with `n_arms` arms, no pulls yet.
    pub fn new(n_arms: usize) -> Result<Self, BanditError> {
        ParetoUcb::new(n_arms, 1).map(Self)
    }

    /// Scales the exploration bonus (1.0 is UCB1); negative or non-finite values become 0.
    #[must_use]
    pub fn with_exploration(self, exploration: f64) -> Self {
        Self(self.0.with_exploration(exploration))
    }

    /// The number of arms.
    pub fn n_arms(&self) -> usize {
        self.0.n_arms()
    }

    /// How often `arm` was pulled (0 for an arm out of range).
    pub fn pulls(&self, arm: usize) -> u64 {
        self.0.pulls(arm)
    }

    /// The mean reward of `arm`, or `None` if it was never pulled or is out of range.
    pub fn mean(&self, arm: usize) -> Option<f64> {
        self.0.mean(arm).map(|mean| mean[0])
    }

    /// The arm to pull next.
    pub fn select<R: RngCore>(&self, rng: &mut R) -> usize {
        self.0.select(rng)
    }

    /// Records a pull of `arm` with reward `reward` (in `[0, 1]` for the bound to hold).
    pub fn update(&mut self, arm: usize, reward: f64) -> Result<(), BanditError> {
        self.0.update(arm, &[reward])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::ChaCha8Rng;
    use rand_core::SeedableRng;

    #[test]
    fn bonus_with_one_objective_is_ucb1() {
        let expected = libm::sqrt(2.0 * libm::log(100.0) / 7.0);
        assert!((pareto_ucb_bonus(100, 7, 1) - expected).abs() < 1e-15);
        let two = libm::sqrt((4.0 * libm::log(100.0) + libm::log(2.0)) / 14.0);
        assert!((pareto_ucb_bonus(100, 7, 2) - two).abs() < 1e-15);
    }

    #[test]
    fn the_shared_numerator_gives_the_same_bits_as_the_whole_bonus() {
        for (n_total, n_objectives) in [(1, 1), (2, 2), (15, 2), (1_000, 3), (123_457, 2)] {
            let numerator = pareto_ucb_numerator(n_total, n_objectives);
            for n_pulls in [1, 2, 7, n_total] {
                assert_eq!(
                    pareto_ucb_bonus_over(numerator, n_pulls).to_bits(),
                    libm::sqrt(
                        (4.0 * libm::log(n_total as f64) + libm::log(n_objectives as f64))
                            / (2.0 * n_pulls as f64)
                    )
                    .to_bits()
                );
            }
        }
    }

    #[test]
    fn every_arm_is_tried_first_in_order() {
        let mut bandit = ParetoUcb::new(4, 2).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for expected in 0..4 {
            let arm = bandit.select(&mut rng);
            assert_eq!(arm, expected);
            bandit.update(arm, &[0.5, 0.5]).unwrap();
        }
        assert!(bandit.ucb_vectors().is_some());
    }

    #[test]
    fn selection_stays_in_the_ucb_front() {
        let mut bandit = ParetoUcb::new(3, 2).unwrap();
        bandit.update(0, &[0.9, 0.1]).unwrap();
        bandit.update(1, &[0.1, 0.9]).unwrap();
        bandit.update(2, &[0.05, 0.05]).unwrap();
        // Equal pulls, equal bonus: arm 2 is dominated by both others.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut seen = [0u32; 3];
        for _ in 0..200 {
            seen[bandit.select(&mut rng)] += 1;
        }
        assert_eq!(seen[2], 0);
        assert!(
            seen[0] > 50 && seen[1] > 50,
            "uniform among the front: {seen:?}"
        );
    }

    #[test]
    fn bad_updates_are_errors() {
        let mut bandit = ParetoUcb::new(2, 2).unwrap();
        assert_eq!(
            bandit.update(2, &[0.0, 0.0]),
            Err(BanditError::ArmOutOfRange { arm: 2, n_arms: 2 })
        );
        assert_eq!(
            bandit.update(0, &[0.0]),
            Err(BanditError::RewardDimension {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            bandit.update(0, &[0.0, f64::NAN]),
            Err(BanditError::NonFiniteReward { objective: 1 })
        );
        assert_eq!(bandit.pulls(0), 0, "a rejected update changes nothing");
        assert_eq!(ParetoUcb::new(0, 2), Err(BanditError::ZeroArms));
        assert_eq!(ParetoUcb::new(2, 0), Err(BanditError::ZeroObjectives));
        assert_eq!(Ucb1::new(0), Err(BanditError::ZeroArms));
        let mut scalar = Ucb1::new(1).unwrap();
        assert_eq!(
            scalar.update(0, f64::INFINITY),
            Err(BanditError::NonFiniteReward { objective: 0 })
        );
    }

    #[test]
    fn ucb1_picks_the_largest_index_by_hand() {
        // Arm 0: 3 pulls, mean 2/3; arm 1: 1 pull, mean 0. n = 4:
        // U0 = 0.667 + sqrt(2 ln 4 / 3) = 1.628, U1 = 0 + sqrt(2 ln 4) = 1.665, so arm 1.
        let mut bandit = Ucb1::new(2).unwrap();
        for reward in [1.0, 1.0, 0.0] {
            bandit.update(0, reward).unwrap();
        }
        bandit.update(1, 0.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(bandit.select(&mut rng), 1);
        // One more success on arm 0 (mean 3/4, n = 5): U0 = 0.75 + sqrt(2 ln 5 / 4) = 1.647,
        // U1 = sqrt(2 ln 5) = 1.794: still arm 1. Greedy (no exploration) prefers arm 0.
        bandit.update(0, 1.0).unwrap();
        assert_eq!(bandit.select(&mut rng), 1);
        assert_eq!(bandit.clone().with_exploration(0.0).select(&mut rng), 0);
        assert_eq!(bandit.mean(0), Some(0.75));
    }
}
