//! Pareto Monte Carlo tree search.
#![no_std]
#![deny(missing_docs)]
extern crate alloc;
