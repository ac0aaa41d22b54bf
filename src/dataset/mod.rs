//! The paper's training pipeline (Okajima et al. 2021, sections 3-4 and appendices A-B;
//! docs/MODELS.md sections 2, 5, 7, 8 and 9): a wind tunnel with a 9 x 3 floor array of MiCS5524
//! sensors ([`crate::sensor::SensorArray`]), a synthetic silkworm moth walking under the plume ([`moth`]),
//! per-trial recordings at 15 Hz ([`recording`], the documented CSV format that real
//! recordings use too), the GP interpolation of the array to the moth (appendix A,
//! [`interp`]), the four-step training rows in the wind frame (appendix B, [`rows`]) and the
//! whole chain ([`pipeline`]). Training itself is [`crate::gp::GpModel::fit`].
//!
//! Commands:
//! - `cpt-arena dataset synth --arena arenas/tunnel-open.toml --out DIR [--moths 10]
//!   [--trials-per-moth 2] [--seed 1] [--max-rows 1500] [--mirror[=true|false]]`:
//!   `DIR/recordings/*.csv` (+ a `.json` each: arena, seeds, moth), `DIR/training.csv`,
//!   `DIR/summary.json` (success rate with its Wilson interval, mean speed, trials chosen, rows
//!   before and after the cap, whether mirrored, the model's own statistics: [`explains`]).
//! - `cpt-arena dataset build --recordings DIR --arena A --out training.csv [--seed 1]
//!   [--max-rows 1500] [--mirror[=true|false]]`: steps 4-5 from recordings made elsewhere
//!   ([`recording`] documents the format). `synth` builds its training set through this same
//!   code from the files it wrote, so `build` on synth's recordings reproduces its
//!   `training.csv` byte for byte.
//! - `cpt-arena train --data training.csv --out model.json [--mirror]`: scikit-learn's defaults
//!   (C * RBF + White, normalize_y, no restarts), fitted sequentially.
//!
//! Mirror images ([`rows::mirror_row`], on by default: [`DEFAULT_MIRROR`]): each training row
//! also enters as its mirror image about the wind axis (the same inputs, dy -> -dy), and the
//! row cap keeps a row with its image. The tunnel, its plume and the moth's inputs are
//! mirror-symmetric, so a mean crosswind displacement is a finite-sample artefact; docs/FIDELITY.md
//! ("Mirror images: a model with no side") gives the statistics that decided the default. `--mirror=false`
//! is the paper's literal procedure.
//!
//! Seeds: every moth's parameters, every trial's plume, sensor noise and start heading, the
//! choice of trials and the row cap come from [`crate::seeds::derive_seed`] of the master seed,
//! so the same seed gives the same bytes in every file, whatever the number of threads.
//!
//! Rows kept: the exact GP fit is O(N^3). The paper kept half of the trials "to reduce the
//! computational complexity"; with our moths ten successful trials still give about 20 000
//! rows, so the training set is capped at [`DEFAULT_MAX_ROWS`] = 1500 rows, a seeded uniform
//! subsample (in trial and time order) of the chosen trials' rows (750 and their mirror images
//! by default). `cpt-arena train` then takes
//! about 3.5 s in release on this machine (2 cores).
//!
//! The default model: `robots/moth-gp.json` is shipped, made by
//! `cpt-arena dataset synth --arena arenas/tunnel-open.toml --out target/moth-data` then
//! `cpt-arena train --data target/moth-data/training.csv --out robots/moth-gp.json`. Its
//! training set is committed as `tests/fixtures/dataset/moth-gp-training.csv`; a default test
//! retrains from it and compares bytes, an ignored one reruns the whole pipeline. Model frame:
//! inputs `c0..c3` in volts (the MiCS5524 model the robot also uses), outputs `dx, dy` in
//! metres over three 15 Hz frames (0.2 s) in the wind frame (x downwind, y to its left).
mod error;
pub mod explains;
pub mod interp;
pub mod moth;
pub mod pipeline;
pub mod recording;
pub mod rows;

pub use crate::seeds::MothTrialSeeds;
pub use crate::sensor::SensorArray;
pub use error::DatasetError;
pub use explains::{OdourExplains, SteadyDrift};
pub use interp::{InterpOptions, WindowGp, fit_window, interpolate_recording};
pub use moth::{MothParams, MothTrial, MothVariability, run_trial};
pub use pipeline::{
    BuildOptions, BuildResult, DEFAULT_MAX_ROWS, DEFAULT_MIRROR, SuccessRate, Summary,
    SynthOptions, bootstrap_recordings, build_training, read_recordings_dir, synth,
};
pub use recording::{ArrayRecord, Recording};
pub use rows::{Row, mirror_row, select_trials, to_wind_frame, trial_rows, with_mirrors};
