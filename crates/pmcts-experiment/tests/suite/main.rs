//! Integration tests of pmcts-experiment: planners near coasts, experiments with real missions,
//! the runner's invariants and byte-identical outputs, the ocean world, re-scoring under common
//! hyperparameters, and studies. One test binary for the crate.

mod coast;
mod common;
mod experiment_missions;
mod experiment_properties;
mod experiment_runner;
mod ocean;
mod rescore;
mod study;
mod team;
