//! What the controller's model says about itself, from its training rows alone: how much of the
//! moth's displacement the odour history explains out of sample, and whether the model has a
//! side (a mean crosswind displacement under a steady stimulus).
//!
//! Why a side is an artefact: the tunnel, its plume and the moth's inputs (four concentration
//! values, no position) are mirror-symmetric about the wind axis through the source, so a model
//! of the moth's response to those inputs has no reason to prefer one side. A steady stimulus
//! (the same value at all four lags) is the plainest input on which to see one.
use serde::Serialize;

use super::DatasetError;
use super::rows::{LAGS, Row, are_mirror_pairs};
use crate::gp::{FitOptions, GpModel, LooR2};

/// Steady inputs at which [`SteadyDrift`] reads the model: evenly spaced across the training
/// range.
pub const STEADY_INPUTS: usize = 20;

/// The model's mean crosswind displacement at steady inputs, against the spread of the moth's
/// downwind displacement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteadyDrift {
    /// The steady inputs, V: [`STEADY_INPUTS`] values from the smallest to the largest
    /// training input (every lag).
    pub inputs_v: Vec<f64>,
    /// The model's mean dy at each (all four lags equal to the input), m per 0.2 s.
    pub mean_dy_m: Vec<f64>,
    /// Standard deviation of the training rows' dx, m per 0.2 s.
    pub sd_dx_m: f64,
    /// Largest `|mean dy| / sd(dx)` over the inputs.
    pub max_ratio: f64,
}

impl SteadyDrift {
    /// Reads `model` at [`STEADY_INPUTS`] steady inputs across its training range. An error
    /// when the model does not take four inputs.
    pub fn of(model: &GpModel) -> Result<SteadyDrift, DatasetError> {
        let bad = |problem: String| DatasetError::InvalidOption {
            field: "model",
            problem,
        };
        if model.input_dim() != LAGS {
            return Err(bad(format!(
                "takes {} inputs, the moth's model {LAGS}",
                model.input_dim()
            )));
        }
        let x = model.train_inputs();
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let inputs_v: Vec<f64> = (0..STEADY_INPUTS)
            .map(|i| lo + (hi - lo) * i as f64 / (STEADY_INPUTS - 1) as f64)
            .collect();
        let mean_dy_m = inputs_v
            .iter()
            .map(|&c| {
                model
                    .predict(&[c; LAGS])
                    .map(|p| p.mean[1])
                    .map_err(|e| bad(format!("prediction at a steady {c} V failed: {e}")))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let y = model.train_outputs();
        let n = y.len() / 2;
        let mean_dx = (0..n).map(|i| y[2 * i]).sum::<f64>() / n.max(1) as f64;
        let var_dx = (0..n).map(|i| (y[2 * i] - mean_dx).powi(2)).sum::<f64>() / n.max(1) as f64;
        let sd_dx_m = var_dx.sqrt();
        let max_ratio = mean_dy_m
            .iter()
            .map(|d| d.abs() / sd_dx_m)
            .fold(0.0, f64::max);
        Ok(SteadyDrift {
            inputs_v,
            mean_dy_m,
            sd_dx_m,
            max_ratio,
        })
    }
}

/// How much of the moth's wind-frame displacement its odour history explains: the controller's
/// GP (the `train` command's fit: C x RBF + White, normalize_y) fitted to the training rows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OdourExplains {
    /// The fitted kernel's signal fraction `c / (c + s)` (signal over signal plus white noise,
    /// on the normalised outputs; one kernel for dx and dy).
    pub signal_fraction: f64,
    /// Leave-one-out R^2 of the fitted GP ([`crate::gp::GpModel::loo_r2`]): the share of the
    /// variance of dx, of dy and of both that the four inputs predict for a row left out. For
    /// mirrored rows a row and its mirror image are left out together
    /// ([`crate::gp::GpModel::loo_r2_blocks`]).
    pub loo_r2: LooR2,
    /// Rows left out together in `loo_r2`: 1, or 2 for mirrored rows.
    pub loo_block: usize,
    /// The model's mean dy at steady inputs.
    pub steady_drift: SteadyDrift,
    /// The fitted kernel, as `train` prints it.
    pub kernel: String,
}

impl OdourExplains {
    /// Fits the controller's GP to `rows` and measures it; `mirrored` says the rows are pairs of a
    /// row and its mirror image.
    pub fn of(rows: &[Row], mirrored: bool) -> Result<OdourExplains, DatasetError> {
        let x: Vec<[f64; 4]> = rows.iter().map(|r| [r[0], r[1], r[2], r[3]]).collect();
        let y: Vec<[f64; 2]> = rows.iter().map(|r| [r[4], r[5]]).collect();
        let model = GpModel::fit_rows(&x, &y, &FitOptions::default()).map_err(|e| {
            DatasetError::InvalidOption {
                field: "training rows",
                problem: format!("the GP fit failed: {e}"),
            }
        })?;
        Self::of_model(&model, mirrored && are_mirror_pairs(rows))
    }

    /// Measures a fitted model; `pairs` leaves a row and its mirror image out together.
    pub fn of_model(model: &GpModel, pairs: bool) -> Result<OdourExplains, DatasetError> {
        let block = if pairs { 2 } else { 1 };
        let loo_r2 = model
            .loo_r2_blocks(block)
            .map_err(|e| DatasetError::InvalidOption {
                field: "training rows",
                problem: e.to_string(),
            })?;
        let k = model.kernel();
        Ok(OdourExplains {
            signal_fraction: k.constant / (k.constant + k.noise_level),
            loo_r2,
            loo_block: block,
            steady_drift: SteadyDrift::of(model)?,
            kernel: format!(
                "{:.4} * RBF({:?}) + White({:.4})",
                k.constant, k.length_scales, k.noise_level
            ),
        })
    }
}
