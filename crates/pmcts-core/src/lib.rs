//! Pareto Monte Carlo tree search: the search core of pmcts, usable for any multi-objective
//! sequential decision problem.
//!
//! The central design decision is that rewards are **vectors** and are never collapsed into a
//! weighted sum by the engine: each node compares its children by Pareto dominance of their upper
//! confidence bounds ([`bandit::pareto_ucb_bonus`]) and picks among the non-dominated ones with a
//! pluggable [`chooser`], as in Chen & Liu, "Pareto Monte Carlo Tree Search for Multi-Objective
//! Informative Planning" (RSS 2019). With one objective the same engine is classic UCT.
//!
//! The crate is `#![no_std]` with `alloc`, and knows nothing of Gaussian processes, fields or
//! geometry: a problem is anything that implements [`search::Problem`].
//!
//! - [`pareto`]: dominance, non-dominated sets, exact hypervolume (2-D and 3-D).
//! - [`bandit`]: [`bandit::ParetoUcb`] and [`bandit::Ucb1`], usable on their own.
//! - [`chooser`]: how a member of the Pareto set is picked (uniform, preferred objective, ...).
//! - [`search`]: the arena tree and the MCTS loop.
//! - [`scalarize`]: a weighted-sum view of a problem, for scalarised baselines.
//! - [`testbeds`]: standard benchmark problems (Deep Sea Treasure).
//!
//! # Example
//!
//! ```
//! use pmcts_core::search::{Search, SearchConfig, Budget};
//! use pmcts_core::testbeds::DeepSeaTreasure;
//! use rand_chacha::ChaCha8Rng;
//! use rand_core::SeedableRng;
//!
//! let mut problem = DeepSeaTreasure::new();
//! let config = SearchConfig { budget: Budget::iterations(2000), rollout_depth: 20, ..SearchConfig::default() };
//! let mut search = Search::new(config, 2)?;
//! let result = search.run(&mut problem, &DeepSeaTreasure::start(), &mut ChaCha8Rng::seed_from_u64(0));
//! // The root's Pareto set: actions whose mean (treasure, -time) returns no other action beats.
//! assert!(!result.pareto_front.is_empty());
//! # Ok::<(), pmcts_core::search::ConfigError>(())
//! ```
//!
//! # Features
//!
//! - `std` (default): [`search::StdClock`], `Search::run`, and `std::error::Error` impls.
//! - `serde`: serialise configurations and results (also without `std`).
//!
//! `alloc` is not a feature: the crate always links it (the tree and the sets allocate), so a
//! `no_std` user needs a global allocator.

#![no_std]
#![deny(missing_docs)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod bandit;
pub mod chooser;
pub mod pareto;
pub mod random;
pub mod scalarize;
pub mod search;
pub mod testbeds;
