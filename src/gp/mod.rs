//! Gaussian-process regression engine (docs/MODELS.md section 7): the data-driven model of the
//! controller, fitted as the paper fitted it with scikit-learn 1.9.1, and fast enough to run
//! inside thousands of simulated trials. Knows nothing about plumes or robots.
//!
//! - Kernel ([`kernel`]): constant x RBF (isotropic, or ARD) + white noise, `alpha = 1e-10` on
//!   the training diagonal, hyperparameters in log space within bounds 1e-5..1e5.
//! - Fit ([`fit`]): maximise the log marginal likelihood with its analytic gradient by L-BFGS-B
//!   (`basin`, a port of the Fortran code SciPy uses, with SciPy's tolerances), from the
//!   initial kernel plus seeded restarts uniform in log space; outputs normalised
//!   (`normalize_y`); jitter escalation, reported, when K is not positive definite. Rows that
//!   share their inputs (a mirrored row and its image) are fitted on the distinct inputs, the
//!   same likelihood in an n x n problem ([`fit`]'s "Replicated inputs").
//! - Two outputs (dx, dy) share **one kernel** ([`GpModel`]), as scikit-learn does for a
//!   two-column y.
//! - Prediction ([`GpModel::predict_with`], allocation-free with a [`PredictScratch`]):
//!   `mu = k*^T alpha`, `var = c + s - |L^-1 k*|^2`; a batch shares one triangular solve
//!   ([`GpModel::predict_batch`]); a low-rank variance with a guaranteed error bound
//!   ([`LowRankVariance`]); sampling from `N(mu, sigma)` per output (paper eq. 4.5) with the
//!   caller's RNG.
//! - Files ([`io`]): training/query CSVs and a versioned JSON model file.
//!
//! Single-query prediction runs faer with `Par::Seq`, so it is safe inside rayon-parallel
//! trials.
//!
//! Cost (`cargo bench --bench gp`, ratios against scikit-learn 1.9.1 timed on this machine by
//! `tests/fixtures/gp/make_fixtures.py --timings`): one LML evaluation with gradient is a
//! Cholesky plus the inverse from it (N^3 flops; scikit-learn's `cho_solve` with the identity
//! makes it 2.3 N^3), and L-BFGS-B takes the same number of evaluations as SciPy's, so the fit
//! is 5-8x faster up to N = 2000, where scikit-learn's overheads dominate, and about 2x at
//! N = 4000, where its BLAS does. Rows with repeated inputs (mirror pairs) cost as their
//! distinct inputs do: an eighth for pairs, 28-38x faster than scikit-learn on the moths'
//! mirrored rows (`cargo bench --bench gp -- mirrored`). The fast variance path costs O(n m)
//! with m about 40 here.
//!
//! ```
//! use cpt_arena::gp::{FitOptions, GpModel};
//! use rand::SeedableRng;
//!
//! // inputs: four lagged sensor voltages; outputs: displacement [dx, dy] in metres
//! let x: Vec<[f64; 4]> = (0..40).map(|i| {
//!     let v = 1.0 + (i as f64 * 0.3).sin();
//!     [v, v * 0.9, v * 0.8, v * 0.7]
//! }).collect();
//! let y: Vec<[f64; 2]> = x.iter().map(|r| [0.01 * r[0], -0.02 * (r[0] - r[3])]).collect();
//! let mut model = GpModel::fit_rows(&x, &y, &FitOptions { restarts: 2, ..Default::default() })?;
//! let p = model.predict(&[1.2, 1.1, 1.0, 0.9])?;
//! assert!(p.std[0] > 0.0 && p.std[1] > 0.0);
//!
//! // in a trial: one scratch and one RNG stream per trial, fast variance prepared once
//! model.prepare_fast_variance(1e-3, faer::Par::Seq)?;
//! let mut scratch = model.scratch();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let [dx, dy] = model.sample_with(&[1.2, 1.1, 1.0, 0.9], &mut scratch, &mut rng)?;
//! assert!(dx.is_finite() && dy.is_finite());
//! # Ok::<(), cpt_arena::gp::GpError>(())
//! ```
mod error;
pub mod fit;
pub mod io;
pub mod kernel;
mod lowrank;
mod model;
#[cfg(test)]
mod tests;

pub use error::GpError;
pub use fit::{FitOptions, FitReport, MAX_ABS_VALUE, MAX_RESTARTS, MIN_ROWS, StartReport};
pub use kernel::{DIAGONAL_ALPHA, Kernel};
pub use lowrank::LowRankVariance;
pub use model::{GpModel, LooR2, PredictScratch, Prediction};

/// Number of outputs: dx and dy.
pub const N_OUTPUTS: usize = 2;
