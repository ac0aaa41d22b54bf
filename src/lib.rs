#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
//!
//! # Module map
//!
//! Data flows one way through a trial, top to bottom; a module imports only modules above it in
//! this list's floors (the ground floor first), never one below:
//! - ground floor: [`motion`] (poses, velocities, frame turns), [`seeds`] (every seed and random
//!   stream), [`stats`] (Wilson, Fisher, McNemar, t), [`util`] (hashes, atomic writes, input
//!   and output checks);
//! - [`sensor`]: the MiCS5524 breakout and its ADC (ppm to volts), its sample clock, edge
//!   counts, the floor array's sensors; [`gp`]: Gaussian-process regression (docs/MODELS.md section
//!   7): fit, predict, sample, model files;
//! - [`arena`]: the arena file (field, boundary, source, start poses, fan, emission, obstacles,
//!   clocks, the sensor array's grid), valid by type once loaded ([`arena::ValidArena`]);
//!   [`robot`]: the robot from URDF + TOML, its motors and Mecanum wheels that slip
//!   ([`robot::ValidRobot`]); [`controller`]: strategies: samples in, a body-frame motion out
//!   (GP, P-Moth, Casting, random, a user's program);
//! - [`plume`]: the plume's physics only: the wind (fan, meander, flow round obstacles) and the
//!   odour filaments (ppm), one `step(dt)`; [`world`]: the rapier2d world of one robot trial;
//! - [`trial`]: the stepping core ([`trial::run_agent`], [`trial::run_environment`],
//!   [`trial::Core`]) and its trials: the robot ([`trial::run_trial`]) and the moth-scale point
//!   agent ([`trial::run_point_trial`]), from (arena, body, controller, seeds) to an outcome,
//!   and [`trial::Episode`], one trial stepped from outside a command per control tick;
//! - [`dataset`]: the paper's training pipeline: wind tunnel, sensor array, synthetic moth (a
//!   [`trial::Behaviour`]), appendices A-B, mirror images, the model's own statistics
//!   ([`dataset::explains`]); [`report`]: SVG figures and CSV writers, drawn from plain inputs
//!   they own;
//! - [`odour`]: what the point agent senses in the paper's simulation (a recorded array
//!   replayed, or its mean map);
//! - [`experiment`]: set-ups (one builder, [`experiment::Setup::builder`]), batches,
//!   comparisons, sweeps, the rehearsal, the tunnel experiment, training draws
//!   ([`experiment::draws`]: the tunnel and the rehearsal over K trained models), the plume's
//!   analyses (maps, statistics, the fit to a sensor log), re-simulation from recorded inputs;
//! - [`view`]: the HTML pages of `cpt-arena view`, which read and render, and ask the experiment
//!   layer to re-simulate.
//!
//! [`formats`] documents every file format, with examples. The `cpt-arena` command line is the
//! binary (`src/main.rs`, `src/cli/`): it parses flags, calls the library once and prints.
pub mod arena;
pub mod controller;
pub mod dataset;
pub mod experiment;
pub mod formats;
pub mod gp;
pub mod motion;
pub mod odour;
pub mod plume;
pub mod report;
pub mod robot;
pub mod seeds;
pub mod sensor;
pub mod stats;
pub mod trial;
pub mod util;
pub mod view;
pub mod world;
