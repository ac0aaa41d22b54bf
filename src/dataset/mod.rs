//! The paper's training pipeline (Okajima et al. 2021, sections 3-4 and appendices A-B;
//! MODELS.md sections 2, 5, 7, 8 and 9): a wind tunnel with a 9 x 3 floor array of MiCS5524
//! sensors ([`tunnel`]), a synthetic silkworm moth walking under the plume ([`moth`]),
//! per-trial recordings at 15 Hz ([`recording`], the documented CSV format that real
//! recordings use too), the GP interpolation of the array to the moth (appendix A,
//! [`interp`]), the four-step training rows in the wind frame (appendix B, [`rows`]) and the
//! whole chain ([`pipeline`]). Training itself is [`crate::gp::GpModel::fit`].
mod error;
pub mod interp;
pub mod moth;
pub mod pipeline;
pub mod recording;
pub mod rows;
pub mod tunnel;

pub use error::DatasetError;
pub use interp::{InterpOptions, WindowGp, fit_window, interpolate_recording};
pub use moth::{MothParams, MothVariability, TrialOutcome, TrialSeeds, run_trial};
pub use pipeline::{
    BuildOptions, BuildResult, DEFAULT_MAX_ROWS, SuccessRate, Summary, SynthOptions,
    build_training, read_recordings_dir, synth,
};
pub use recording::Recording;
pub use rows::{Row, select_trials, to_wind_frame, trial_rows};
pub use tunnel::SensorArray;
