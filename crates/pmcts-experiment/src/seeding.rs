//! Seed derivation: every world and every trial gets its own seed from the experiment seed.
//!
//! A trial is one planner on one seed index. Its random stream must not depend on the thread that
//! runs it, on the other trials, or on how the trials were split into shards, so every seed is a
//! pure function of the experiment's `base_seed` and an index:
//!
//! ```text
//! mix(a, b)             = splitmix64(splitmix64(a) ^ b)
//! world_seed(base, k)   = mix(mix(base, WORLD_STREAM), k)   k = seed index (summary.csv `seed`)
//! trial_seed(base, t)   = mix(mix(base, TRIAL_STREAM), t)   t = trial index = k * n_planners + p
//! ```
//!
//! `splitmix64` is the output function of Steele, Lea and Flood's SplitMix64 generator (a
//! bijection on `u64` with full avalanche), so distinct indices give distinct seeds for a fixed
//! base seed, and the two streams never share a seed derivation. The mission seeds its ChaCha8
//! generator with `ChaCha8Rng::seed_from_u64(trial_seed)`; the world (the synthetic field's
//! sources) is built from `world_seed`, so every planner of one seed index faces the same world,
//! which is what makes the paired comparison across seeds meaningful.

/// Domain separator of the world seeds.
const WORLD_STREAM: u64 = 1;
/// Domain separator of the trial seeds.
const TRIAL_STREAM: u64 = 2;

/// The SplitMix64 output function: a bijective 64-bit mixer.
#[must_use]
pub fn splitmix64(value: u64) -> u64 {
    let mut z = value.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Mixes a seed with an index: `splitmix64(splitmix64(seed) ^ index)`.
#[must_use]
pub fn mix(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ index)
}

/// The seed of the world of seed index `seed_index` (shared by every planner of that index).
#[must_use]
pub fn world_seed(base_seed: u64, seed_index: u64) -> u64 {
    mix(mix(base_seed, WORLD_STREAM), seed_index)
}

/// The seed of the random stream of trial `trial_index` (planner search and sensor noise).
#[must_use]
pub fn trial_seed(base_seed: u64, trial_index: u64) -> u64 {
    mix(mix(base_seed, TRIAL_STREAM), trial_index)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // The reference SplitMix64 generator with state 0 advances the state by the golden gamma
        // and outputs the mix of the new state; its first outputs are published test vectors.
        let mut state: u64 = 0;
        let mut outputs = Vec::new();
        for _ in 0..3 {
            outputs.push(splitmix64(state));
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        }
        assert_eq!(
            outputs,
            [
                0xE220_A839_7B1D_CDAF,
                0x6E78_9E6A_A1B9_65F4,
                0x06C4_5D18_8009_454F
            ]
        );
    }

    #[test]
    fn seeds_are_distinct_across_indices_and_streams() {
        let mut seen = HashSet::new();
        for base in [0_u64, 1, 2019, u64::MAX] {
            for index in 0..200 {
                assert!(seen.insert(("world", base, world_seed(base, index))));
                assert!(seen.insert(("trial", base, trial_seed(base, index))));
            }
            let worlds: HashSet<u64> = (0..200).map(|k| world_seed(base, k)).collect();
            let trials: HashSet<u64> = (0..200).map(|t| trial_seed(base, t)).collect();
            assert_eq!(worlds.len(), 200);
            assert_eq!(trials.len(), 200);
            assert!(worlds.is_disjoint(&trials));
        }
    }

    #[test]
    fn base_seed_changes_every_seed() {
        for index in 0..50 {
            assert_ne!(trial_seed(1, index), trial_seed(2, index));
            assert_ne!(world_seed(1, index), world_seed(2, index));
        }
    }
}
