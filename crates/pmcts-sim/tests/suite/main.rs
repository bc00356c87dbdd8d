//! Integration tests of pmcts-sim: configuration, the mission-side controls, missions, the online
//! planner (and its committed golden loop), the informative-planning problem, what a robot's
//! control loop relies on, missions beyond the paper's scale, and worlds. One test binary for the
//! crate.

mod common;
mod config;
mod controls;
mod mission;
mod online;
mod online_golden;
mod problem;
mod robot;
mod scale;
mod team;
mod world;
mod world_controls;
