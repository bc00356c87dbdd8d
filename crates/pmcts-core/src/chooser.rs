//! Child choosers: which member of the Pareto-UCB non-dominated set a search (or bandit) takes.
//!
//! The paper chooses uniformly at random, since without preference information every
//! Pareto-optimal child is equally good. With a preference, a chooser picks the preferred member
//! (e.g. "most informative" early in a mission). Because the candidates are the non-dominated set
//! of the UCB vectors, [`PreferObjective`]`(d)` is exactly UCB1 on objective `d`.

use crate::random::uniform_index;
use alloc::vec::Vec;
use core::fmt;
use rand_core::RngCore;

/// What a chooser sees: the non-dominated children and every child's statistics.
#[derive(Clone, Copy, Debug)]
pub struct Candidates<'a> {
    /// The non-dominated children (ascending indices into the rows below); never empty.
    pub indices: &'a [usize],
    /// The Pareto UCB vector of every child, row-major (`n_objectives` per child).
    pub ucb: &'a [f64],
    /// The (normalised) mean return of every child, row-major.
    pub means: &'a [f64],
    /// The number of objectives, `D`.
    pub n_objectives: usize,
}

impl Candidates<'_> {
    /// The UCB vector of child `child`.
    pub fn ucb_of(&self, child: usize) -> &[f64] {
        &self.ucb[child * self.n_objectives..(child + 1) * self.n_objectives]
    }

    /// The mean return vector of child `child`.
    pub fn mean_of(&self, child: usize) -> &[f64] {
        &self.means[child * self.n_objectives..(child + 1) * self.n_objectives]
    }
}

/// Picks one child among the non-dominated candidates.
///
/// Return one of `candidates.indices`; any other value is replaced by a uniformly random
/// candidate, so a chooser can never make a search pick a dominated child.
pub trait ChildChooser {
    /// The chosen child (one of `candidates.indices`).
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize;
}

impl<C: ChildChooser + ?Sized> ChildChooser for &mut C {
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        (**self).choose(candidates, rng)
    }
}

/// Uniformly at random among the candidates (the paper's default).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Uniform;

impl ChildChooser for Uniform {
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        candidates.indices[uniform_index(rng, candidates.indices.len())]
    }
}

/// The candidate with the highest UCB value in one objective, ties uniformly at random.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PreferObjective(pub usize);

impl ChildChooser for PreferObjective {
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        Lexicographic::choose_by(&[self.0], candidates, rng)
    }
}

/// The candidate that is best in the first listed objective, ties broken by the next, and so on;
/// remaining ties uniformly at random. Objectives out of range are skipped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lexicographic(pub Vec<usize>);

impl Lexicographic {
    fn choose_by<R: RngCore>(order: &[usize], candidates: &Candidates<'_>, rng: &mut R) -> usize {
        // Narrow the tied set objective by objective, without allocating for small fronts.
        let mut tied: heapless_small::Small = heapless_small::Small::from(candidates.indices);
        for &objective in order.iter().filter(|&&d| d < candidates.n_objectives) {
            let best = tied
                .iter()
                .map(|&child| candidates.ucb_of(child)[objective])
                .fold(f64::NEG_INFINITY, f64::max);
            tied.retain(|&child| candidates.ucb_of(child)[objective] >= best);
            if tied.len() == 1 {
                break;
            }
        }
        let slice = tied.as_slice();
        slice[uniform_index(rng, slice.len())]
    }
}

impl ChildChooser for Lexicographic {
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        Self::choose_by(&self.0, candidates, rng)
    }
}

/// A chooser from a closure, e.g. a preference that depends on state outside the search.
pub struct FnChooser<F>(pub F);

impl<F> fmt::Debug for FnChooser<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FnChooser(..)")
    }
}

impl<F> ChildChooser for FnChooser<F>
where
    F: FnMut(&Candidates<'_>, &mut dyn RngCore) -> usize,
{
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        (self.0)(candidates, rng)
    }
}

/// A serialisable choice of the built-in choosers, for configuration files.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum ChooserConfig {
    /// [`Uniform`].
    #[default]
    Uniform,
    /// [`PreferObjective`].
    PreferObjective {
        /// The preferred objective.
        objective: usize,
    },
    /// [`Lexicographic`].
    Lexicographic {
        /// Objectives in order of priority.
        order: Vec<usize>,
    },
}

impl ChildChooser for ChooserConfig {
    fn choose<R: RngCore>(&mut self, candidates: &Candidates<'_>, rng: &mut R) -> usize {
        match self {
            Self::Uniform => Uniform.choose(candidates, rng),
            Self::PreferObjective { objective } => {
                PreferObjective(*objective).choose(candidates, rng)
            }
            Self::Lexicographic { order } => Lexicographic::choose_by(order, candidates, rng),
        }
    }
}

/// A tiny inline-or-heap list of indices, so tie-breaking allocates nothing for fronts of up to
/// 32 children.
mod heapless_small {
    use alloc::vec::Vec;

    const INLINE: usize = 32;

    #[allow(
        clippy::large_enum_variant,
        reason = "inline storage on the stack is the point"
    )]
    pub(super) enum Small {
        Inline { items: [usize; INLINE], len: usize },
        Heap(Vec<usize>),
    }

    impl From<&[usize]> for Small {
        fn from(source: &[usize]) -> Self {
            if source.len() <= INLINE {
                let mut items = [0; INLINE];
                items[..source.len()].copy_from_slice(source);
                Self::Inline {
                    items,
                    len: source.len(),
                }
            } else {
                Self::Heap(source.to_vec())
            }
        }
    }

    impl Small {
        pub(super) fn as_slice(&self) -> &[usize] {
            match self {
                Self::Inline { items, len } => &items[..*len],
                Self::Heap(items) => items,
            }
        }

        pub(super) fn iter(&self) -> core::slice::Iter<'_, usize> {
            self.as_slice().iter()
        }

        pub(super) fn len(&self) -> usize {
            self.as_slice().len()
        }

        pub(super) fn retain(&mut self, mut keep: impl FnMut(&usize) -> bool) {
            match self {
                Self::Inline { items, len } => {
                    let mut kept = 0;
                    for index in 0..*len {
                        if keep(&items[index]) {
                            items[kept] = items[index];
                            kept += 1;
                        }
                    }
                    *len = kept;
                }
                Self::Heap(items) => items.retain(keep),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;
    use rand_chacha::ChaCha8Rng;
    use rand_core::SeedableRng;

    fn candidates<'a>(indices: &'a [usize], ucb: &'a [f64]) -> Candidates<'a> {
        Candidates {
            indices,
            ucb,
            means: ucb,
            n_objectives: 2,
        }
    }

    #[test]
    fn prefer_and_lexicographic_pick_the_best_in_order() {
        let ucb = [0.9, 0.1, 0.5, 0.5, 0.9, 0.4, 0.1, 0.9];
        let indices = [0, 1, 2, 3];
        let c = candidates(&indices, &ucb);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert_eq!(PreferObjective(1).choose(&c, &mut rng), 3);
        // Objective 0 ties between children 0 and 2; objective 1 breaks it for child 2.
        assert_eq!(Lexicographic(vec![0, 1]).choose(&c, &mut rng), 2);
        assert_eq!(
            ChooserConfig::Lexicographic { order: vec![0, 1] }.choose(&c, &mut rng),
            2
        );
        assert_eq!(
            ChooserConfig::PreferObjective { objective: 1 }.choose(&c, &mut rng),
            3
        );
    }

    #[test]
    fn ties_are_broken_at_random_among_tied_only() {
        let ucb = [0.9, 0.1, 0.9, 0.2, 0.3, 0.9];
        let indices = [0, 1, 2];
        let c = candidates(&indices, &ucb);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut seen = [0u32; 3];
        for _ in 0..400 {
            seen[PreferObjective(0).choose(&c, &mut rng)] += 1;
        }
        assert_eq!(seen[2], 0);
        assert!(seen[0] > 120 && seen[1] > 120, "{seen:?}");
    }

    #[test]
    fn uniform_visits_every_candidate_and_only_candidates() {
        let ucb = [0.0; 10];
        let indices = [1, 3, 4];
        let c = Candidates {
            indices: &indices,
            ucb: &ucb,
            means: &ucb,
            n_objectives: 2,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut seen = [0u32; 5];
        for _ in 0..300 {
            seen[Uniform.choose(&c, &mut rng)] += 1;
        }
        assert_eq!((seen[0], seen[2]), (0, 0));
        assert!(seen[1] > 70 && seen[3] > 70 && seen[4] > 70, "{seen:?}");
    }

    #[test]
    fn closures_choose() {
        let ucb = [0.0; 6];
        let indices = [0, 2];
        let c = Candidates {
            indices: &indices,
            ucb: &ucb,
            means: &ucb,
            n_objectives: 2,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut last =
            FnChooser(|c: &Candidates<'_>, _: &mut dyn RngCore| *c.indices.last().unwrap());
        assert_eq!(last.choose(&c, &mut rng), 2);
    }
}
