#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
//!
//! # Module map
//!
//! Data flows one way through a trial, top to bottom:
//! - [`arena`]: the arena file (field, boundary, source, start poses, fan, emission, obstacles).
//! - [`plume`]: the wind (fan, meander, flow round obstacles) and the odour filaments (ppm).
//! - [`sensor`]: the MiCS5524 breakout and its ADC (ppm to volts), its sample clock, edge counts.
//! - [`controller`]: strategies: samples in, a body-frame motion out (GP, P-Moth, Casting, random).
//! - [`robot`]: the robot from URDF + TOML, feedforward loop, motors, Mecanum wheels that slip.
//! - [`world`]: the rapier2d world of one trial (walls, obstacles, the chassis), `drive`, `calibrate`.
//! - [`trial`]: one trial, from (arena, robot, controller, seeds) to an outcome and its metrics.
//!
//! Around it:
//! - [`gp`]: Gaussian-process regression (MODELS.md section 7): fit, predict, sample, model files.
//! - [`dataset`]: the paper's training pipeline: wind tunnel, sensor array, synthetic moth, appendices A-B.
//! - [`experiment`]: one trial, batches, comparisons, sweeps, the rehearsal, the plume map,
//!   statistics, limits; [`report`]: SVG figures and the trajectory CSV.
//! - [`formats`]: every file format, with examples. The `cpt-arena` command line is the binary
//!   (`src/main.rs`, `src/cli/`): it parses flags, calls the library once and prints.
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
