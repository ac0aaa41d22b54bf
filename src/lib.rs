//! cpt-arena: a simulator in which a Mecanum-wheeled robot traces a chemical plume to its source.
//!
//! Module map (data flows one way, top to bottom):
//! - [`arena`]: the arena file (field, boundary, source, start poses, fan, emission, obstacles).
//! - [`plume`]: the wind (fan, meander, flow round obstacles) and the odour filaments (ppm).
//! - [`sensor`]: the MiCS5524 breakout and its ADC (ppm to volts), its sample clock, edge counts.
//! - [`gp`]: Gaussian-process regression (MODELS.md section 7): fit, predict, sample, model files.
//! - [`dataset`]: the paper's training pipeline: wind tunnel, sensor array, synthetic moth, appendices A-B.
pub mod arena;
pub mod cli;
pub mod controller;
pub mod dataset;
pub mod experiment;
pub mod gp;
pub mod plume;
pub mod report;
pub mod robot;
pub mod sensor;
pub mod trial;
pub mod util;
pub mod world;
