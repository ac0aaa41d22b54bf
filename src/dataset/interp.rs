//! Appendix A: the odour stimulus at the moth, a Gaussian-process interpolation of the array's
//! voltages to the moth's position at every camera frame.
//!
//! Model (docs/MODELS.md 7, the kernel of the paper's eq. 4.1 as scikit-learn writes it): within a
//! window of `window_frames` consecutive frames, frame f's voltages are
//! `v_f(p) = m_f + sigma_w g_f(p)`, with `m_f` the mean of that frame's sensors, `sigma_w` the
//! window's pooled spread about those means (at least [`MIN_SCALE_V`]), and independent
//! `g_f ~ GP(0, c RBF(l) + s white)` that **share one kernel**. The three hyperparameters
//! maximise the window's log marginal likelihood (the sum over its frames) by L-BFGS-B with the
//! analytic gradient, in log space within 1e-5..1e5, as scikit-learn does; the prediction at
//! the moth is the posterior mean `m_f + sigma_w k*^T K^-1 g_f`.
//!
//! Why a window rather than each frame alone: one frame is 27 numbers, most of them clean air;
//! its own three hyperparameters are poorly determined (the optimum often runs to a bound).
//! The sensor positions are the same in every frame, so a window shares one 27 x 27 Cholesky
//! per likelihood evaluation, and a 1 s window (15 frames) is short against the plume's
//! changes of its spread (the meander's period is about 3 s) while giving 15 times the data.
//! Outside the grid (the moth starts at x = 0.5 m, the grid ends at 0.45 m) the GP
//! extrapolates, and with a large signal variance it can overshoot (below clean air in 3-5 %
//! of the frames of a trial, nearly all beyond the grid's ends): [`interpolate_recording`]
//! therefore clamps each value to the range of its frame's sensors \[ours], so the stimulus
//! stays a voltage the array could have read. Between sensors no clamp is needed (see the
//! tests).
use basin::{BoxConstraints, CostFunction, Executor, Gradient, LbfgsState, Lbfgsb};
use serde::{Deserialize, Serialize};

use super::DatasetError;
use super::recording::Recording;
use crate::gp::{DIAGONAL_ALPHA, Kernel};

/// Smallest pooled spread used to scale a window, V (a fifth of a 10-bit ADC step).
pub const MIN_SCALE_V: f64 = 1e-3;

/// How to interpolate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterpOptions {
    /// Frames that share one kernel [ours: 15 = 1 s at 15 Hz].
    pub window_frames: usize,
    /// Starting hyperparameters: c, l (m), s [ours: 1, 0.05 m = the grid spacing, 0.1].
    pub initial: Kernel,
    /// Bounds of every hyperparameter, natural units [scikit-learn: 1e-5..1e5].
    pub bounds: (f64, f64),
    /// Iteration budget of L-BFGS-B per window.
    pub max_iter: u64,
}

impl Default for InterpOptions {
    fn default() -> Self {
        InterpOptions {
            window_frames: 15,
            initial: Kernel {
                constant: 1.0,
                length_scales: vec![0.05],
                noise_level: 0.1,
            },
            bounds: (1e-5, 1e5),
            max_iter: 200,
        }
    }
}

/// The fitted GP of one window of frames.
#[derive(Debug, Clone)]
pub struct WindowGp {
    positions: Vec<(f64, f64)>,
    /// The window's fitted kernel (hyperparameters in metres over the sensor positions).
    pub kernel: Kernel,
    /// Frame means `m_f`, V.
    pub means: Vec<f64>,
    /// Pooled spread `sigma_w`, V.
    pub scale_v: f64,
    /// Log marginal likelihood of the window (normalised values).
    pub log_marginal_likelihood: f64,
    chol: Vec<f64>,
    /// n x F: K^-1 g_f column by column (row-major n rows, F columns).
    alpha: Vec<f64>,
}

/// A Cholesky factor `K = L L^T`: `L` row by row, and its transpose (so that both triangular
/// solves read along rows, in the order of the sums as written).
struct Factor {
    n: usize,
    chol: Vec<f64>,
    upper: Vec<f64>,
}

/// `K = c exp(-|p - p'|^2 / 2 l^2) + (s + alpha) I`, and R (the RBF part without c).
fn kernel_matrix(pos: &[(f64, f64)], k: &Kernel, jitter: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = pos.len();
    let l = k.length_scales[0];
    let mut kk = vec![0.0; n * n];
    let mut r = vec![0.0; n * n];
    let mut d2s = vec![0.0; n * n];
    let rows = kk
        .chunks_exact_mut(n)
        .zip(r.chunks_exact_mut(n))
        .zip(d2s.chunks_exact_mut(n));
    for (i, ((krow, rrow), drow)) in rows.enumerate() {
        let pi = pos[i];
        for (((kij, rij), d2ij), pj) in krow.iter_mut().zip(rrow).zip(drow).zip(pos) {
            let d2 = (pi.0 - pj.0).powi(2) + (pi.1 - pj.1).powi(2);
            *rij = (-0.5 * d2 / (l * l)).exp();
            *d2ij = d2;
            *kij = k.constant * *rij;
        }
        krow[i] += k.noise_level + DIAGONAL_ALPHA + jitter;
    }
    (kk, r, d2s)
}

/// Lower Cholesky factor in place (row-major); `None` when not positive definite.
fn cholesky(mut a: Vec<f64>, n: usize) -> Option<Factor> {
    for j in 0..n {
        // Rows 0..=j are final once row j's diagonal is; the rows below take from row j.
        let (done, below) = a.split_at_mut((j + 1) * n);
        let row_j = &mut done[j * n..];
        let mut d = row_j[j];
        for ljk in &row_j[..j] {
            d -= ljk * ljk;
        }
        if d <= 0.0 || !d.is_finite() {
            return None;
        }
        let d = d.sqrt();
        row_j[j] = d;
        row_j[j + 1..].fill(0.0);
        let row_j = &row_j[..j];
        for row_i in below.chunks_exact_mut(n) {
            let mut s = row_i[j];
            for (lik, ljk) in row_i[..j].iter().zip(row_j) {
                s -= lik * ljk;
            }
            row_i[j] = s / d;
        }
    }
    let mut upper = vec![0.0; n * n];
    for (i, row) in a.chunks_exact(n).enumerate() {
        for (k, lik) in row[..=i].iter().enumerate() {
            upper[k * n + i] = *lik;
        }
    }
    Some(Factor { n, chol: a, upper })
}

/// Solves L z = b in place, L lower triangular (row-major, n x n).
fn solve_lower(chol: &[f64], n: usize, b: &mut [f64]) {
    for (i, row) in chol.chunks_exact(n).enumerate() {
        let (done, rest) = b.split_at_mut(i);
        let mut s = rest[0];
        for (l, bk) in row[..i].iter().zip(&*done) {
            s -= l * bk;
        }
        rest[0] = s / row[i];
    }
}

impl Factor {
    /// Solves K x = b (K = L L^T) in place.
    fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        solve_lower(&self.chol, n, b);
        for (i, row) in self.upper.chunks_exact(n).enumerate().rev() {
            let (head, later) = b.split_at_mut(i + 1);
            let mut s = head[i];
            for (u, bk) in row[i + 1..].iter().zip(&*later) {
                s -= u * bk;
            }
            head[i] = s / row[i];
        }
    }
    fn half_log_det(&self) -> f64 {
        let n = self.n;
        (0..n).map(|i| self.chol[i * n + i].ln()).sum()
    }
}

/// Factor with jitter escalation (1e-10 .. 1e-4 of the diagonal); the jitter used.
fn factor(pos: &[(f64, f64)], k: &Kernel) -> Result<(Factor, Vec<f64>, Vec<f64>, f64), String> {
    let mut jitter = 0.0;
    let diag = k.constant + k.noise_level;
    for _ in 0..8 {
        let (kk, r, d2) = kernel_matrix(pos, k, jitter);
        if let Some(f) = cholesky(kk, pos.len()) {
            return Ok((f, r, d2, jitter));
        }
        jitter = if jitter == 0.0 {
            1e-10 * diag
        } else {
            jitter * 10.0
        };
    }
    Err(format!("kernel matrix not positive definite at {k:?}"))
}

/// Normalised window: y[f][i] = (v - m_f) / sigma.
struct Window<'a> {
    pos: &'a [(f64, f64)],
    /// F vectors of n values.
    y: Vec<Vec<f64>>,
}

impl Window<'_> {
    /// LML and its gradient in theta = [ln c, ln l, ln s].
    fn lml(&self, theta: &[f64]) -> Result<(f64, [f64; 3]), String> {
        let k = Kernel {
            constant: theta[0].exp(),
            length_scales: vec![theta[1].exp()],
            noise_level: theta[2].exp(),
        };
        let n = self.pos.len();
        let fr = self.y.len() as f64;
        let (f, r, d2, _) = factor(self.pos, &k)?;
        // A = K^-1 Y; W = A A^T - F K^-1
        let mut w = vec![0.0; n * n];
        let mut fit = 0.0;
        let mut a = vec![0.0; n];
        for yf in &self.y {
            a.copy_from_slice(yf);
            f.solve(&mut a);
            fit += yf.iter().zip(&a).map(|(p, q)| p * q).sum::<f64>();
            for (wrow, ai) in w.chunks_exact_mut(n).zip(&a) {
                for (wij, aj) in wrow.iter_mut().zip(&a) {
                    *wij += ai * aj;
                }
            }
        }
        let mut e = vec![0.0; n];
        for j in 0..n {
            e.fill(0.0);
            e[j] = 1.0;
            f.solve(&mut e);
            for (wrow, ei) in w.chunks_exact_mut(n).zip(&e) {
                wrow[j] -= fr * ei;
            }
        }
        let lml = -0.5 * fit
            - fr * f.half_log_det()
            - 0.5 * fr * n as f64 * (2.0 * std::f64::consts::PI).ln();
        let l2 = k.length_scales[0].powi(2);
        let mut g = [0.0; 3];
        let rows = w
            .chunks_exact(n)
            .zip(r.chunks_exact(n))
            .zip(d2.chunks_exact(n));
        for (i, ((wrow, rrow), drow)) in rows.enumerate() {
            for ((wij, rij), d2ij) in wrow.iter().zip(rrow).zip(drow) {
                let wr = wij * k.constant * rij;
                g[0] += wr;
                g[1] += wr * d2ij / l2;
            }
            g[2] += wrow[i] * k.noise_level;
        }
        g.iter_mut().for_each(|v| *v *= 0.5);
        Ok((lml, g))
    }
}

struct Objective<'a, 'b> {
    window: &'b Window<'a>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    best: &'b std::cell::RefCell<Option<(f64, Vec<f64>)>>,
}

impl Objective<'_, '_> {
    fn eval(&self, theta: &[f64]) -> Result<(f64, Vec<f64>), String> {
        let (lml, g) = self.window.lml(theta)?;
        if lml.is_finite() {
            let mut b = self.best.borrow_mut();
            if b.as_ref().is_none_or(|(v, _)| lml > *v) {
                *b = Some((lml, theta.to_vec()));
            }
        }
        Ok((-lml, g.iter().map(|v| -v).collect()))
    }
}

/// The optimiser's error type (basin needs one that is `std::error::Error`).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct FitFailure(String);

impl CostFunction for Objective<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    type Error = FitFailure;
    fn cost(&self, theta: &Vec<f64>) -> Result<f64, FitFailure> {
        Ok(self.eval(theta).map_err(FitFailure)?.0)
    }
}

impl Gradient for Objective<'_, '_> {
    type Gradient = Vec<f64>;
    fn gradient(&self, theta: &Vec<f64>) -> Result<Vec<f64>, FitFailure> {
        Ok(self.eval(theta).map_err(FitFailure)?.1)
    }
    fn cost_and_gradient(&self, theta: &Vec<f64>) -> Result<(f64, Vec<f64>), FitFailure> {
        self.eval(theta).map_err(FitFailure)
    }
}

impl BoxConstraints for Objective<'_, '_> {
    fn lower(&self) -> &Vec<f64> {
        &self.lower
    }
    fn upper(&self) -> &Vec<f64> {
        &self.upper
    }
}

/// Fits one window: `volts` is F frames x n sensors, row-major.
pub fn fit_window(
    positions: &[(f64, f64)],
    volts: &[f64],
    opts: &InterpOptions,
) -> Result<WindowGp, DatasetError> {
    let n = positions.len();
    let bad = |problem: String| DatasetError::InvalidOption {
        field: "interpolation",
        problem,
    };
    if n < 2 || volts.is_empty() || !volts.len().is_multiple_of(n) {
        return Err(bad(format!(
            "{} values for {n} sensor positions: need whole frames of at least 2 sensors",
            volts.len()
        )));
    }
    let frames = volts.len() / n;
    let means: Vec<f64> = volts
        .chunks_exact(n)
        .map(|f| f.iter().sum::<f64>() / n as f64)
        .collect();
    let ss: f64 = volts
        .chunks_exact(n)
        .zip(&means)
        .map(|(f, m)| f.iter().map(|v| (v - m).powi(2)).sum::<f64>())
        .sum();
    let scale_v = (ss / (frames * n) as f64).sqrt().max(MIN_SCALE_V);
    let window = Window {
        pos: positions,
        y: volts
            .chunks_exact(n)
            .zip(&means)
            .map(|(f, m)| f.iter().map(|v| (v - m) / scale_v).collect())
            .collect(),
    };
    let (lo, hi) = opts.bounds;
    let lower = vec![lo.ln(); 3];
    let upper = vec![hi.ln(); 3];
    let x0: Vec<f64> = opts
        .initial
        .theta()
        .iter()
        .zip(lower.iter().zip(&upper))
        .map(|(t, (l, u))| t.clamp(*l, *u))
        .collect();
    let best = std::cell::RefCell::new(None);
    let problem = Objective {
        window: &window,
        lower,
        upper,
        best: &best,
    };
    let solver = Lbfgsb::new()
        .with_absolute_projected_gradient_tolerance(1e-5)
        .with_relative_cost_change_tolerance(2.220446049250313e-9);
    // The run's own result is not needed: the best point it evaluated is kept by the objective.
    let run = Executor::new(problem, solver, LbfgsState::new(x0, 10))
        .max_iter(opts.max_iter)
        .run();
    drop(run);
    let best = best.into_inner();
    let (lml, theta) = best.ok_or_else(|| bad("the likelihood could not be evaluated".into()))?;
    let kernel = Kernel {
        constant: theta[0].exp(),
        length_scales: vec![theta[1].exp()],
        noise_level: theta[2].exp(),
    };
    let (f, _, _, _) = factor(positions, &kernel).map_err(bad)?;
    let mut alpha = vec![0.0; n * frames];
    for (fi, yf) in window.y.iter().enumerate() {
        let mut a = yf.clone();
        f.solve(&mut a);
        for i in 0..n {
            alpha[i * frames + fi] = a[i];
        }
    }
    Ok(WindowGp {
        positions: positions.to_vec(),
        kernel,
        means,
        scale_v,
        log_marginal_likelihood: lml,
        chol: f.chol,
        alpha,
    })
}

impl WindowGp {
    /// The same window as an exact interpolator: the fitted hyperparameters, but the white
    /// noise left out of the system the mean is solved with (only scikit-learn's 1e-10 and, if
    /// needed for a positive-definite factor, a jitter remain), so that the mean at a sensor's
    /// own position returns that sensor's value. `volts` are the window's frames (F x n,
    /// row-major), as given to [`fit_window`].
    pub fn interpolating(&self, volts: &[f64]) -> Result<WindowGp, DatasetError> {
        let n = self.positions.len();
        let frames = self.frames();
        if volts.len() != n * frames {
            return Err(DatasetError::InvalidOption {
                field: "interpolation",
                problem: format!("{} values for {frames} frames of {n} sensors", volts.len()),
            });
        }
        let kernel = Kernel {
            noise_level: 0.0,
            ..self.kernel.clone()
        };
        let (f, _, _, _) =
            factor(&self.positions, &kernel).map_err(|problem| DatasetError::InvalidOption {
                field: "interpolation",
                problem,
            })?;
        let mut alpha = vec![0.0; n * frames];
        for (fi, frame) in volts.chunks_exact(n).enumerate() {
            let mut a: Vec<f64> = frame
                .iter()
                .map(|v| (v - self.means[fi]) / self.scale_v)
                .collect();
            f.solve(&mut a);
            for i in 0..n {
                alpha[i * frames + fi] = a[i];
            }
        }
        Ok(WindowGp {
            kernel,
            chol: f.chol,
            alpha,
            ..self.clone()
        })
    }

    /// Posterior mean of frame `frame`'s voltage at (x, y), V (no allocation; see
    /// [`WindowGp::predict`] for the standard deviation too).
    pub fn predict_mean(&self, frame: usize, x: f64, y: f64) -> f64 {
        let fr = self.frames();
        let l = self.kernel.length_scales[0];
        let inv = -0.5 / (l * l);
        let mean: f64 = self
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                self.kernel.constant
                    * (inv * ((p.0 - x).powi(2) + (p.1 - y).powi(2))).exp()
                    * self.alpha[i * fr + frame]
            })
            .sum();
        self.means[frame] + self.scale_v * mean
    }

    /// Frames in the window.
    pub fn frames(&self) -> usize {
        self.means.len()
    }

    /// Posterior mean and standard deviation (with the white noise, as scikit-learn returns it)
    /// of frame `frame`'s voltage at (x, y), V.
    pub fn predict(&self, frame: usize, x: f64, y: f64) -> (f64, f64) {
        let n = self.positions.len();
        let fr = self.frames();
        let l = self.kernel.length_scales[0];
        let mut ks: Vec<f64> = self
            .positions
            .iter()
            .map(|p| {
                self.kernel.constant
                    * (-0.5 * ((p.0 - x).powi(2) + (p.1 - y).powi(2)) / (l * l)).exp()
            })
            .collect();
        let mean: f64 = (0..n).map(|i| ks[i] * self.alpha[i * fr + frame]).sum();
        solve_lower(&self.chol, n, &mut ks);
        let var = (self.kernel.constant + self.kernel.noise_level
            - ks.iter().map(|v| v * v).sum::<f64>())
        .max(0.0);
        (
            self.means[frame] + self.scale_v * mean,
            self.scale_v * var.sqrt(),
        )
    }
}

/// Appendix A over a whole recording: the interpolated voltage at the moth for every frame
/// (clamped to the range of that frame's sensors), and the kernel of every window.
pub fn interpolate_recording(
    positions: &[(f64, f64)],
    rec: &Recording,
    opts: &InterpOptions,
) -> Result<(Vec<f64>, Vec<Kernel>), DatasetError> {
    if opts.window_frames == 0 {
        return Err(DatasetError::InvalidOption {
            field: "window_frames",
            problem: "must be at least 1".into(),
        });
    }
    let n = positions.len();
    let mut out = Vec::with_capacity(rec.len());
    let mut kernels = Vec::new();
    let mut start = 0;
    while start < rec.len() {
        let end = (start + opts.window_frames).min(rec.len());
        let gp = fit_window(positions, &rec.volts[start * n..end * n], opts)?;
        for f in start..end {
            let v = rec.frame_volts(f);
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            out.push(
                gp.predict(f - start, rec.x_m[f], rec.y_m[f])
                    .0
                    .clamp(lo, hi),
            );
        }
        kernels.push(gp.kernel);
        start = end;
    }
    Ok((out, kernels))
}
