//! The integration tests, one test binary with a module per topic (each was a `tests/*.rs`
//! binary of its own; one binary links the crate and its dependencies once, not 34 times).
//! Run one topic with `cargo test --test it -- MODULE::`, for example
//! `cargo test --test it -- trial_digests::`.
//!
//! Not here: the tests that install a counting `#[global_allocator]` (`tests/gp_alloc.rs`,
//! `tests/step_alloc.rs`, with `tests/support/counting_alloc.rs`). An allocator is global to its
//! binary: in this one it would count the allocations of the tests running beside it on other
//! threads, and would slow every test. Keep each such test a binary of its own.

mod support;

mod cli_batch;
mod cli_robot;
mod cli_run;
mod controls;
mod dataset_moth;
mod dataset_pipeline;
mod docs;
mod episode;
mod external;
mod foreign_robots;
mod fuzz_regressions;
mod gp_cli;
mod gp_engine;
mod gp_sklearn;
mod integrity;
mod limits;
mod malformed;
mod moth_targets;
mod numerical_error;
mod odour_replay;
mod output_failures;
mod plume_cli;
mod plume_fit;
mod plume_fit_cli;
mod plume_physics;
mod point_agent;
mod preflight;
mod properties;
mod regression_gate;
mod robot_fit;
mod sensor_dynamics;
mod sensor_fit;
mod slurm;
mod special_files;
mod stats_scipy;
mod training_draws;
mod trial_digests;
mod trial_gp;
mod tunnel;
mod turned_arena;
mod view_browser;
