//! The odour a moth-scale agent senses in the paper's simulation experiment (section 5.1,
//! figure 11): "we used the sensor values measured ... over 300 s from a 9 x 5 sensor array",
//! GP-interpolated to the agent (appendix A). Three sources, each an [`OdourField`] or the live
//! plume:
//! - **replay** ([`ReplayField`]): the array records 300 s of the plume ([`record_array`], or a
//!   real record read from its CSV, [`ArrayRecord`]); at each sample the agent senses the
//!   interpolation of the frame's voltages at its position;
//! - **mean** ([`MeanField`]): the record's 300 s mean per sensor (figure 11's map), static;
//! - **live**: the synthetic plume read by a MiCS5524 at the agent ([`crate::trial::Sensing`]).
//!
//! The interpolation is appendix A's ([`crate::dataset::interp`]: one kernel per window of 15
//! frames, fitted by maximum likelihood), used as an exact interpolator
//! ([`WindowGp::interpolating`]): at a sensor's own position it returns that sensor's value, and
//! between sensors the fitted kernel's smooth surface; values are clamped to the frame's sensor
//! range (outside the grid the GP would extrapolate).
use rayon::prelude::*;

use crate::arena::Arena;
use crate::dataset::interp::{InterpOptions, WindowGp, fit_window};
use crate::dataset::{ArrayRecord, DatasetError};
use crate::plume::Plume;
use crate::seeds;
use crate::sensor::{SensorArray, SensorArrayConfig};
use crate::trial::{Observer, OdourField};

/// The camera's rate at which the array is recorded, Hz [paper: 15].
pub const FRAME_HZ: f64 = crate::dataset::moth::CAMERA_HZ;

/// The array `array` in `arena` recording the synthetic plume of environment seed `seed` for
/// `duration_s`: its latest 100 Hz sample at every 15 Hz frame. The plume and the sensors'
/// noise come from the seed's environment streams ([`seeds::environment_streams`]).
pub fn record_array(
    arena: &Arena,
    array: &SensorArrayConfig,
    seed: u64,
    duration_s: f64,
) -> ArrayRecord {
    let (plume_rng, noise) = seeds::environment_streams(seed);
    let mut recorder = ArrayRecorder {
        array: SensorArray::new(array, noise),
        record: ArrayRecord::new(array.len()),
        next_frame: 0,
    };
    let steps = (duration_s / arena.steps.plume_s).round() as u64 + 1;
    crate::trial::run_environment(
        arena,
        Plume::new(arena, plume_rng),
        steps,
        &mut [&mut recorder],
    );
    recorder.record
}

/// Samples the array every plume step and keeps a frame at the camera's rate.
struct ArrayRecorder {
    array: SensorArray,
    record: ArrayRecord,
    next_frame: u64,
}

impl Observer for ArrayRecorder {
    fn on_plume(&mut self, t_s: f64, dt_s: f64, plume: &Plume) {
        self.array.step(dt_s, plume);
        if t_s + 1e-9 >= self.next_frame as f64 / FRAME_HZ {
            self.record.push(self.next_frame, t_s, self.array.volts());
            self.next_frame += 1;
        }
    }
}

/// An array record replayed: at time t the frame at or before t (the last one after the record
/// ends), interpolated at the sensor's position.
#[derive(Debug, Clone)]
pub struct ReplayField {
    t_s: Vec<f64>,
    window_frames: usize,
    windows: Vec<WindowGp>,
    ranges: Vec<(f64, f64)>,
}

/// The (min, max) of each frame's sensors.
fn frame_ranges(volts: &[f64], n: usize) -> Vec<(f64, f64)> {
    volts
        .chunks_exact(n)
        .map(|f| {
            f.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                })
        })
        .collect()
}

impl ReplayField {
    /// Fits appendix A's window GPs over `record`, whose sensors sit at `positions` (the
    /// array's, in its column order).
    pub fn fit(
        positions: &[(f64, f64)],
        record: &ArrayRecord,
        opts: &InterpOptions,
    ) -> Result<ReplayField, DatasetError> {
        let n = record.n_sensors;
        if positions.len() != n || record.is_empty() || opts.window_frames == 0 {
            return Err(DatasetError::InvalidOption {
                field: "replay",
                problem: format!(
                    "a record of {} frames of {n} sensors for {} positions and windows of {} frames: need frames, one position per sensor and windows of at least 1 frame",
                    record.len(),
                    positions.len(),
                    opts.window_frames
                ),
            });
        }
        // The windows are independent fits: in parallel, collected in record order (each fit is
        // sequential, so the result does not depend on the thread count).
        let windows = record
            .volts
            .par_chunks(opts.window_frames * n)
            .map(|chunk| fit_window(positions, chunk, opts)?.interpolating(chunk))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ReplayField {
            t_s: record.t_s.clone(),
            window_frames: opts.window_frames,
            windows,
            ranges: frame_ranges(&record.volts, n),
        })
    }
}

impl OdourField for ReplayField {
    fn period_s(&self) -> Option<f64> {
        // The record's span plus one frame: wrapping round, the last frame holds for one frame.
        let n = self.t_s.len();
        (n > 1).then(|| self.t_s[n - 1] + (self.t_s[n - 1] - self.t_s[0]) / (n - 1) as f64)
    }

    fn volts(&self, t_s: f64, x_m: f64, y_m: f64) -> f64 {
        let i = self
            .t_s
            .partition_point(|&t| t <= t_s + 1e-9)
            .saturating_sub(1);
        let (lo, hi) = self.ranges[i];
        self.windows[i / self.window_frames]
            .predict_mean(i % self.window_frames, x_m, y_m)
            .clamp(lo, hi)
    }
}

/// The record's mean per sensor over its whole length (figure 11's map), interpolated; the same
/// at every time.
#[derive(Debug, Clone)]
pub struct MeanField {
    gp: WindowGp,
    range: (f64, f64),
    /// Each sensor's mean voltage, V, in the record's column order.
    pub means_v: Vec<f64>,
}

impl MeanField {
    /// The mean of `record`, whose sensors sit at `positions`, interpolated as one frame.
    pub fn of(
        positions: &[(f64, f64)],
        record: &ArrayRecord,
        opts: &InterpOptions,
    ) -> Result<MeanField, DatasetError> {
        let n = record.n_sensors;
        if positions.len() != n || record.is_empty() {
            return Err(DatasetError::InvalidOption {
                field: "mean",
                problem: format!(
                    "a record of {} frames of {n} sensors for {} positions",
                    record.len(),
                    positions.len()
                ),
            });
        }
        let frames = record.len() as f64;
        let means_v: Vec<f64> = (0..n)
            .map(|i| {
                (0..record.len())
                    .map(|f| record.frame_volts(f)[i])
                    .sum::<f64>()
                    / frames
            })
            .collect();
        let gp = fit_window(positions, &means_v, opts)?.interpolating(&means_v)?;
        Ok(MeanField {
            gp,
            range: frame_ranges(&means_v, n)[0],
            means_v,
        })
    }
}

impl OdourField for MeanField {
    fn volts(&self, _t_s: f64, x_m: f64, y_m: f64) -> f64 {
        self.gp
            .predict_mean(0, x_m, y_m)
            .clamp(self.range.0, self.range.1)
    }
}
