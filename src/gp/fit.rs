//! Fitting: the log marginal likelihood (LML) of docs/MODELS.md section 7 with its analytic gradient
//! in log-parameter space, and its maximisation by L-BFGS-B (the `basin` crate's port of the
//! Fortran v3.0 code that SciPy wraps) from the initial hyperparameters and from seeded restarts.
//!
//! With the normalised outputs `Y` (n x 2, both outputs share the kernel: scikit-learn's
//! multi-output convention) and `K = L L^T`, `A = K^-1 Y`:
//!
//! `LML = -1/2 sum_k y_k^T a_k - 2 sum_i ln L_ii - n ln(2 pi)`
//!
//! `dLML/dtheta_p = 1/2 tr((A A^T - 2 K^-1) dK/dtheta_p)`, with
//! `dK/dln c = c R`, `dK/dln l_k = c R o (x_k - x_k')^2 / l_k^2`, `dK/dln s = s I`.
//!
//! **Replicated inputs** (a row and its mirror image share their inputs; `Replicates`): with
//! N rows on n distinct inputs, `a_i` rows at input i, `sigma = s + alpha + jitter`, the group
//! means `ybar` and the within-group sums of squares `SS_k`, the N x N problem is exactly an
//! n x n one on `C = c R + sigma diag(1 / a_i)` (Binois, Gramacy and Ludkovski 2018, section
//! 3.1: K_N's span of the group indicators and its complement, where K_N is `sigma I`):
//!
//! `y_k^T K_N^-1 y_k = SS_k / sigma + ybar_k^T C^-1 ybar_k`,
//! `ln det K_N = (N - n) ln sigma + sum_i ln a_i + ln det C`,
//!
//! and the gradient is the n x n one with `dC/dln s = s diag(1 / a_i)` plus
//! `s (sum_k SS_k / sigma^2 - m (N - n) / sigma)` for the noise. For the mirrored training rows
//! (N = 2n) that is an eighth of the flops of each evaluation.
use std::cell::RefCell;

use basin::{BoxConstraints, CostFunction, Executor, Gradient, LbfgsState, Lbfgsb};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Mat, MatRef, Par};
use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::kernel::{
    DIAGONAL_ALPHA, Kernel, fill_train_matrix, map_columns, packed_offset, scale_inputs, sq_dist,
};
use super::{GpError, N_OUTPUTS};

/// How to fit. `Default` is scikit-learn's `GaussianProcessRegressor(kernel=C(1)*RBF(1)+White(1),
/// alpha=1e-10, normalize_y=True, n_restarts_optimizer=0)`.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// One length scale per input (ARD) instead of one shared length scale.
    pub ard: bool,
    /// Extra optimiser starts drawn uniformly in log space within the bounds.
    pub restarts: usize,
    /// Seed of the restart starts (`ChaCha8Rng::seed_from_u64`).
    pub seed: u64,
    /// Standardise each output (mean 0, variance 1) before fitting.
    pub normalize_y: bool,
    /// Starting hyperparameters; `None` means [`Kernel::initial`].
    pub initial: Option<Kernel>,
    /// Bounds of every hyperparameter, natural units.
    pub bounds: (f64, f64),
    /// `false` keeps the initial hyperparameters (scikit-learn's `optimizer=None`).
    pub optimize: bool,
    /// Iteration budget per start (SciPy's default `maxiter` is 15000).
    pub max_iter: u64,
    /// faer parallelism of the N x N work. Use `Par::Seq` inside rayon-parallel trials.
    pub par: Par,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            ard: false,
            restarts: 0,
            seed: 0,
            normalize_y: true,
            initial: None,
            bounds: (1e-5, 1e5),
            optimize: true,
            max_iter: 15_000,
            par: Par::Seq,
        }
    }
}

/// One optimiser start: where it began and what it reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartReport {
    /// Where the start began: `[ln c, ln l.., ln s]`.
    pub start_theta: Vec<f64>,
    /// Best point the start evaluated (empty when it failed).
    pub theta: Vec<f64>,
    /// Its LML (`None` when the start failed).
    pub log_marginal_likelihood: Option<f64>,
    /// L-BFGS-B iterations taken (0 when the start failed).
    pub iterations: u64,
    /// LML evaluations (cost function calls) made (0 when the start failed).
    pub evaluations: u64,
    /// Termination reason, or the error that ended the start.
    pub outcome: String,
}

/// What the fit did, kept in the model file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Random restarts made besides the initial start ([`FitOptions::restarts`]).
    pub restarts: usize,
    /// Seed of the restarts ([`FitOptions::seed`]).
    pub seed: u64,
    /// Bounds of every hyperparameter, natural units ([`FitOptions::bounds`]).
    pub bounds: (f64, f64),
    /// Every start, the initial one first, in start order.
    pub starts: Vec<StartReport>,
    /// Largest jitter any LML evaluation had to add to the diagonal (0 when none).
    pub max_jitter: f64,
}

/// Training data after validation and output normalisation.
#[derive(Clone, Debug)]
pub(crate) struct TrainSet {
    pub n: usize,
    pub d: usize,
    /// Row-major n x d inputs.
    pub x: Vec<f64>,
    /// Row-major n x 2 raw outputs.
    pub y: Vec<f64>,
    pub y_mean: [f64; N_OUTPUTS],
    pub y_std: [f64; N_OUTPUTS],
    /// n x 2 normalised outputs.
    pub yn: Mat<f64>,
}

/// Rows needed: two to estimate an output's spread, three so a fit has more data than
/// hyperparameters of the isotropic kernel.
pub const MIN_ROWS: usize = 3;

/// The most optimiser restarts a fit takes: each is a whole fit, so more is a typo.
pub const MAX_RESTARTS: usize = 1000;

/// The largest magnitude of an input or output value: beyond it the squares and sums of
/// normalisation and of the kernel overflow (1e151 squared times a thousand rows is infinite).
/// Volts and metres are many orders of magnitude below it.
pub const MAX_ABS_VALUE: f64 = 1e100;

const OUTPUT_NAMES: [&str; N_OUTPUTS] = ["dx", "dy"];

impl TrainSet {
    /// Validates shapes and values. `x` is row-major n x d, `y` row-major n x 2.
    pub fn new(x: Vec<f64>, d: usize, y: Vec<f64>, normalize_y: bool) -> Result<Self, GpError> {
        if d == 0 {
            return Err(GpError::Dimension {
                what: "input dimension",
                found: 0,
                expected: 1,
            });
        }
        if !x.len().is_multiple_of(d) {
            return Err(GpError::Dimension {
                what: "input values (a multiple of the input dimension)",
                found: x.len(),
                expected: x.len() / d * d,
            });
        }
        let n = x.len() / d;
        if y.len() != n * N_OUTPUTS {
            return Err(GpError::Dimension {
                what: "output values (2 per input row)",
                found: y.len(),
                expected: n * N_OUTPUTS,
            });
        }
        if n < MIN_ROWS {
            return Err(GpError::TooFewRows {
                rows: n,
                min: MIN_ROWS,
            });
        }
        for (row, xr) in x.chunks_exact(d).enumerate() {
            if let Some(k) = xr.iter().position(|v| !v.is_finite()) {
                return Err(not_finite(row, format!("c{k}"), xr[k]));
            }
            let yr = &y[row * N_OUTPUTS..(row + 1) * N_OUTPUTS];
            if let Some(k) = yr.iter().position(|v| !v.is_finite()) {
                return Err(not_finite(row, OUTPUT_NAMES[k].into(), yr[k]));
            }
            let names = (0..d)
                .map(|k| format!("c{k}"))
                .chain(OUTPUT_NAMES.map(String::from));
            if let Some((column, &value)) = names
                .zip(xr.iter().chain(yr))
                .find(|(_, v)| v.abs() > MAX_ABS_VALUE)
            {
                return Err(GpError::TooLarge {
                    path: None,
                    line: row as u64,
                    column,
                    value,
                    max: MAX_ABS_VALUE,
                });
            }
        }
        let mut y_mean = [0.0; N_OUTPUTS];
        let mut y_std = [1.0; N_OUTPUTS];
        for k in 0..N_OUTPUTS {
            let col = || y.iter().skip(k).step_by(N_OUTPUTS);
            let mean = col().sum::<f64>() / n as f64;
            let var = col().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
            // A spread at rounding level of the mean is no spread.
            if var.sqrt() <= 1e-12 * mean.abs().max(f64::MIN_POSITIVE) || var == 0.0 {
                return Err(GpError::ConstantOutput {
                    column: OUTPUT_NAMES[k].into(),
                    value: mean,
                });
            }
            if normalize_y {
                y_mean[k] = mean;
                y_std[k] = var.sqrt();
            }
        }
        let yn = Mat::from_fn(n, N_OUTPUTS, |i, k| {
            (y[i * N_OUTPUTS + k] - y_mean[k]) / y_std[k]
        });
        Ok(Self {
            n,
            d,
            x,
            y,
            y_mean,
            y_std,
            yn,
        })
    }
}

/// The training rows grouped by identical inputs (bit for bit, -0 and 0 alike), for the
/// LML on the distinct inputs (module documentation). `None` from [`Replicates::of`] when every
/// input is distinct.
#[derive(Clone, Debug)]
pub(crate) struct Replicates {
    /// Distinct inputs.
    pub n: usize,
    /// Row-major n x d distinct inputs, in order of first appearance.
    pub x: Vec<f64>,
    /// `a_i`: the number of rows at input i.
    pub count: Vec<f64>,
    /// `1 / a_i`.
    pub inv_count: Vec<f64>,
    /// `sqrt(a_i)`, the weights of the low-rank variance's cross-covariance.
    pub root_count: Vec<f64>,
    /// `sum_i ln a_i`.
    pub ln_count_sum: f64,
    /// n x 2 group means of the normalised outputs.
    pub ybar: Mat<f64>,
    /// Per output, the sum of squares of the normalised outputs about their group means.
    pub within_ss: [f64; N_OUTPUTS],
}

impl Replicates {
    /// Groups `ts`'s rows by their inputs; `None` when no input repeats.
    pub fn of(ts: &TrainSet) -> Option<Self> {
        let d = ts.d;
        let mut index: std::collections::HashMap<Vec<u64>, usize> =
            std::collections::HashMap::with_capacity(ts.n);
        // the group of every row, groups numbered in order of first appearance
        let mut group = Vec::with_capacity(ts.n);
        let mut first = Vec::new();
        for (i, row) in ts.x.chunks_exact(d).enumerate() {
            let key: Vec<u64> = row.iter().map(|v| (v + 0.0).to_bits()).collect();
            let next = first.len();
            let g = *index.entry(key).or_insert(next);
            if g == next {
                first.push(i);
            }
            group.push(g);
        }
        let n = first.len();
        if n == ts.n {
            return None;
        }
        let mut count = vec![0usize; n];
        let mut sum = vec![[0.0; N_OUTPUTS]; n];
        for (i, &g) in group.iter().enumerate() {
            count[g] += 1;
            for (o, s) in sum[g].iter_mut().enumerate() {
                *s += ts.yn[(i, o)];
            }
        }
        let ybar = Mat::from_fn(n, N_OUTPUTS, |g, o| sum[g][o] / count[g] as f64);
        let mut within_ss = [0.0; N_OUTPUTS];
        for (i, &g) in group.iter().enumerate() {
            for (o, ss) in within_ss.iter_mut().enumerate() {
                let e = ts.yn[(i, o)] - ybar[(g, o)];
                *ss += e * e;
            }
        }
        Some(Self {
            n,
            x: first
                .iter()
                .flat_map(|&i| ts.x[i * d..(i + 1) * d].iter().copied())
                .collect(),
            inv_count: count.iter().map(|&a| 1.0 / a as f64).collect(),
            count: count.iter().map(|&a| a as f64).collect(),
            root_count: count.iter().map(|&a| (a as f64).sqrt()).collect(),
            ln_count_sum: count.iter().map(|&a| (a as f64).ln()).sum(),
            ybar,
            within_ss,
        })
    }
}

/// The order of the matrices an LML evaluation factors: the distinct inputs when they repeat.
pub(crate) fn fit_dim(ts: &TrainSet, rep: Option<&Replicates>) -> usize {
    rep.map_or(ts.n, |r| r.n)
}

fn not_finite(row: usize, column: String, v: f64) -> GpError {
    GpError::NotFinite {
        path: None,
        line: row as u64,
        column,
        value: v.to_string(),
    }
}

/// Relative jitters tried, in order, when the Cholesky factorisation fails (times the mean
/// diagonal of K). The first is none: scikit-learn's alpha = 1e-10 is always on the diagonal.
const JITTERS: [f64; 8] = [0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4];

/// Builds K for `kernel` in `k` and factors it in place (lower triangle = L), escalating the
/// jitter when K is not numerically positive definite. Returns the jitter added. With
/// `inv_count` (replicated inputs), the matrix is the distinct inputs' `C`: the diagonal is
/// `c + (s + alpha + jitter) / a_i`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn factor_in_place(
    z: &[f64],
    d: usize,
    kernel: &Kernel,
    inv_count: Option<&[f64]>,
    k: &mut Mat<f64>,
    mut r_packed: Option<&mut [f64]>,
    par: Par,
    stack: &mut MemStack,
) -> Result<f64, GpError> {
    let n = z.len() / d;
    let mean_diag = kernel.prior_variance();
    for rel in JITTERS {
        let jitter = rel * mean_diag;
        fill_train_matrix(
            z,
            d,
            kernel,
            jitter,
            false,
            k.as_mut(),
            r_packed.as_deref_mut(),
            par,
        );
        if let Some(w) = inv_count {
            let sigma = kernel.noise_level + DIAGONAL_ALPHA + jitter;
            for (j, w) in w.iter().enumerate() {
                k[(j, j)] = kernel.constant + sigma * w;
            }
        }
        let ok = llt::factor::cholesky_in_place(
            k.as_mut(),
            Default::default(),
            par,
            stack,
            Default::default(),
        );
        if ok.is_ok() {
            return Ok(jitter);
        }
    }
    Err(GpError::NotPositiveDefinite {
        n,
        jitter: JITTERS[JITTERS.len() - 1] * mean_diag,
    })
}

/// Scratch stack size for [`factor_in_place`] and the inverse at dimension `n`.
pub(crate) fn stack_req(n: usize, par: Par) -> StackReq {
    StackReq::any_of(&[
        llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default()),
        llt::inverse::inverse_scratch::<f64>(n, par),
    ])
}

/// `A = K^-1 Y` from the factor (lower triangle of `l`).
pub(crate) fn solve_alpha(l: MatRef<'_, f64>, yn: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut a = yn.to_owned();
    solve_lower_triangular_in_place(l, a.as_mut(), par);
    solve_upper_triangular_in_place(l.transpose(), a.as_mut(), par);
    a
}

/// Reusable N x N buffers of the LML evaluations.
pub(crate) struct Workspace {
    k: Mat<f64>,
    kinv: Mat<f64>,
    /// `c R_ij`, i > j, packed by columns (for the gradient)
    r: Vec<f64>,
    mem: MemBuffer,
}

impl Workspace {
    pub fn new(n: usize, par: Par) -> Self {
        Self {
            k: Mat::zeros(n, n),
            kinv: Mat::zeros(n, n),
            r: vec![0.0; n * n.saturating_sub(1) / 2],
            mem: MemBuffer::new(stack_req(n, par)),
        }
    }
}

/// Log marginal likelihood of `kernel` on `ts` and, when `grad` is given, its gradient with
/// respect to `kernel.theta()`. Returns `(lml, jitter)`. With `rep` (the rows' replicated
/// inputs, [`Replicates::of`]) the work is on the distinct inputs (module documentation); `ws`
/// is sized by [`fit_dim`].
pub(crate) fn log_marginal_likelihood(
    ts: &TrainSet,
    rep: Option<&Replicates>,
    kernel: &Kernel,
    ws: &mut Workspace,
    par: Par,
    grad: Option<&mut [f64]>,
) -> Result<(f64, f64), GpError> {
    let (n, d) = (fit_dim(ts, rep), ts.d);
    let (x, yn) = match rep {
        Some(r) => (&r.x[..], r.ybar.as_ref()),
        None => (&ts.x[..], ts.yn.as_ref()),
    };
    let inv_count = rep.map(|r| &r.inv_count[..]);
    let inv = kernel.inverse_scales(d);
    let z = scale_inputs(x, &inv);
    let stack = MemStack::new(&mut ws.mem);
    let jitter = factor_in_place(
        &z,
        d,
        kernel,
        inv_count,
        &mut ws.k,
        Some(&mut ws.r),
        par,
        stack,
    )?;
    let l = ws.k.as_ref();
    let a = solve_alpha(l, yn, par);
    let m = N_OUTPUTS as f64;
    let mut fit = 0.0;
    for k in 0..N_OUTPUTS {
        for i in 0..n {
            fit += yn[(i, k)] * a[(i, k)];
        }
    }
    let log_det_half: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
    let lml = lml_of_factor(ts, rep, kernel, jitter, fit, log_det_half);
    let sigma = kernel.noise_level + DIAGONAL_ALPHA + jitter;

    if let Some(g) = grad {
        llt::inverse::inverse(ws.kinv.as_mut(), l, par, stack);
        let kinv = ws.kinv.as_ref();
        let r = &ws.r;
        let c = kernel.constant;
        let ard = kernel.is_ard();
        let n_len = g.len() - 2;
        // per column j: [d/dln c, d/dln l_1.., trace of W], over the pairs i >= j
        let partial = |j: usize| -> Vec<f64> {
            let mut acc = vec![0.0; n_len + 2];
            let zj = &z[j * d..(j + 1) * d];
            let (a0j, a1j) = (a[(j, 0)], a[(j, 1)]);
            let col = kinv.col(j).try_as_col_major().unwrap().as_slice();
            let rj = &r[packed_offset(n, j)..packed_offset(n, j) + (n - 1 - j)];
            // diagonal: R_jj = 1, distance 0
            let wjj = a0j * a0j + a1j * a1j - m * col[j];
            // dC/dln s = s diag(1 / a_i) on the distinct inputs
            acc[n_len + 1] = inv_count.map_or(wjj, |w| wjj * w[j]);
            acc[0] = wjj * c;
            for (t, i) in (j + 1..n).enumerate() {
                let zi = &z[i * d..(i + 1) * d];
                // off-diagonal pairs count twice (W and dK symmetric)
                let w = 2.0 * (a[(i, 0)] * a0j + a[(i, 1)] * a1j - m * col[i]);
                let wk = w * rj[t];
                acc[0] += wk;
                if ard {
                    for kk in 0..d {
                        let dz = zi[kk] - zj[kk];
                        acc[1 + kk] += wk * dz * dz;
                    }
                } else {
                    acc[1] += wk * sq_dist(zi, zj);
                }
            }
            acc
        };
        let parts = map_columns(n, par, partial);
        let mut tot = vec![0.0; n_len + 2];
        for p in &parts {
            for (t, v) in tot.iter_mut().zip(p) {
                *t += v;
            }
        }
        for (gi, t) in g[..n_len + 1].iter_mut().zip(&tot) {
            *gi = 0.5 * t;
        }
        let trace = match rep {
            None => tot[n_len + 1],
            Some(r) => {
                let ss: f64 = r.within_ss.iter().sum();
                tot[n_len + 1] + ss / (sigma * sigma) - m * (ts.n - r.n) as f64 / sigma
            }
        };
        g[n_len + 1] = 0.5 * kernel.noise_level * trace;
    }
    Ok((lml, jitter))
}

/// The LML from a factor's terms: `fit = sum_k y_k^T a_k` and `log_det_half = sum_i ln L_ii`
/// of the N rows' K, or with `rep` of the distinct inputs' C (`ybar_k^T C^-1 ybar_k`), to which
/// the within-group parts are added (module documentation).
pub(crate) fn lml_of_factor(
    ts: &TrainSet,
    rep: Option<&Replicates>,
    kernel: &Kernel,
    jitter: f64,
    fit: f64,
    log_det_half: f64,
) -> f64 {
    let m = N_OUTPUTS as f64;
    let ln_2pi = (2.0 * std::f64::consts::PI).ln();
    match rep {
        None => -0.5 * fit - m * log_det_half - 0.5 * m * ts.n as f64 * ln_2pi,
        Some(r) => {
            // the noise variance of every row
            let sigma = kernel.noise_level + DIAGONAL_ALPHA + jitter;
            let extra = (ts.n - r.n) as f64;
            let ss: f64 = r.within_ss.iter().sum();
            -0.5 * (fit + ss / sigma)
                - m * log_det_half
                - 0.5 * m * (extra * sigma.ln() + r.ln_count_sum)
                - 0.5 * m * ts.n as f64 * ln_2pi
        }
    }
}

/// The L-BFGS-B problem: minimise `-LML(theta)` within log bounds. Keeps the best point it has
/// evaluated, so a start that ends abnormally still yields its best hyperparameters.
struct Objective<'a> {
    ts: &'a TrainSet,
    rep: Option<&'a Replicates>,
    ws: &'a RefCell<Workspace>,
    par: Par,
    lower: Vec<f64>,
    upper: Vec<f64>,
    best: &'a RefCell<Option<(f64, Vec<f64>)>>,
    max_jitter: &'a RefCell<f64>,
}

impl Objective<'_> {
    fn eval(&self, theta: &[f64], want_grad: bool) -> Result<(f64, Vec<f64>), GpError> {
        let kernel = Kernel::from_theta_unchecked(theta);
        let mut g = vec![0.0; theta.len()];
        let (lml, jitter) = log_marginal_likelihood(
            self.ts,
            self.rep,
            &kernel,
            &mut self.ws.borrow_mut(),
            self.par,
            want_grad.then_some(&mut g[..]),
        )?;
        {
            let mut mj = self.max_jitter.borrow_mut();
            *mj = mj.max(jitter);
        }
        if lml.is_finite() {
            let mut best = self.best.borrow_mut();
            if best.as_ref().is_none_or(|(b, _)| lml > *b) {
                *best = Some((lml, theta.to_vec()));
            }
        }
        g.iter_mut().for_each(|v| *v = -*v);
        Ok((-lml, g))
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    type Error = GpError;
    fn cost(&self, theta: &Vec<f64>) -> Result<f64, GpError> {
        Ok(self.eval(theta, false)?.0)
    }
}

impl Gradient for Objective<'_> {
    type Gradient = Vec<f64>;
    fn gradient(&self, theta: &Vec<f64>) -> Result<Vec<f64>, GpError> {
        Ok(self.eval(theta, true)?.1)
    }
    fn cost_and_gradient(&self, theta: &Vec<f64>) -> Result<(f64, Vec<f64>), GpError> {
        self.eval(theta, true)
    }
}

impl BoxConstraints for Objective<'_> {
    fn lower(&self) -> &Vec<f64> {
        &self.lower
    }
    fn upper(&self) -> &Vec<f64> {
        &self.upper
    }
}

/// SciPy's L-BFGS-B defaults as scikit-learn calls it: `ftol = 2.22e-9`, `gtol = 1e-5`, `m = 10`.
const FTOL: f64 = 2.220446049250313e-9;
const PGTOL: f64 = 1e-5;

/// Maximises the LML from the initial kernel and `restarts` seeded random starts; returns the
/// best kernel, its LML and the report.
pub(crate) fn optimise(
    ts: &TrainSet,
    initial: &Kernel,
    opts: &FitOptions,
) -> Result<(Kernel, f64, FitReport), GpError> {
    let (lo, hi) = opts.bounds;
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
        return Err(GpError::InvalidOption {
            field: "bounds",
            value: format!("{lo}..{hi}"),
            reason: "need 0 < lower < upper, finite",
        });
    }
    if opts.restarts > MAX_RESTARTS {
        return Err(GpError::InvalidOption {
            field: "restarts",
            value: opts.restarts.to_string(),
            reason: "at most 1000 (each restart is a whole fit)",
        });
    }
    let p = initial.n_params();
    let lower = vec![lo.ln(); p];
    let upper = vec![hi.ln(); p];
    let mut starts = vec![initial.theta()];
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    for _ in 0..opts.restarts {
        starts.push(
            (0..p)
                .map(|i| rng.random_range(lower[i]..upper[i]))
                .collect(),
        );
    }
    // Restarts are independent: with a parallel `par`, run them side by side, each sequential
    // inside (coarse-grained parallelism scales better than parallel N x N kernels on few
    // cores). Results are collected in start order, so the outcome does not depend on timing.
    let bounds = (&lower[..], &upper[..]);
    let rep = Replicates::of(ts);
    let (rep, dim) = (rep.as_ref(), fit_dim(ts, rep.as_ref()));
    let runs: Vec<(StartReport, f64)> = if !matches!(opts.par, Par::Seq) && starts.len() > 1 {
        starts
            .into_par_iter()
            .map(|start| {
                let ws = RefCell::new(Workspace::new(dim, Par::Seq));
                run_start((ts, rep), &start, bounds, opts.max_iter, Par::Seq, &ws)
            })
            .collect()
    } else {
        let ws = RefCell::new(Workspace::new(dim, opts.par));
        starts
            .iter()
            .map(|start| run_start((ts, rep), start, bounds, opts.max_iter, opts.par, &ws))
            .collect()
    };
    let mut reports = Vec::with_capacity(runs.len());
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut max_jitter: f64 = 0.0;
    for (report, jitter) in runs {
        max_jitter = max_jitter.max(jitter);
        if let Some(lml) = report.log_marginal_likelihood
            && best.as_ref().is_none_or(|(b, _)| lml > *b)
        {
            best = Some((lml, report.theta.clone()));
        }
        reports.push(report);
    }
    let report = FitReport {
        restarts: opts.restarts,
        seed: opts.seed,
        bounds: opts.bounds,
        starts: reports,
        max_jitter,
    };
    match best {
        Some((lml, theta)) => Ok((Kernel::from_theta_unchecked(&theta), lml, report)),
        None => Err(GpError::Optimizer {
            message: report
                .starts
                .iter()
                .map(|s| s.outcome.clone())
                .collect::<Vec<_>>()
                .join("; "),
        }),
    }
}

/// One L-BFGS-B run from `start` (clipped into the bounds, as SciPy does). Returns its report
/// and the largest jitter its evaluations needed.
fn run_start(
    (ts, rep): (&TrainSet, Option<&Replicates>),
    start: &[f64],
    (lower, upper): (&[f64], &[f64]),
    max_iter: u64,
    par: Par,
    ws: &RefCell<Workspace>,
) -> (StartReport, f64) {
    let x0: Vec<f64> = start
        .iter()
        .zip(lower.iter().zip(upper))
        .map(|(t, (l, u))| t.clamp(*l, *u))
        .collect();
    let start_best = RefCell::new(None);
    let start_jitter = RefCell::new(0.0);
    let problem = Objective {
        ts,
        rep,
        ws,
        par,
        lower: lower.to_vec(),
        upper: upper.to_vec(),
        best: &start_best,
        max_jitter: &start_jitter,
    };
    let solver = Lbfgsb::new()
        .with_absolute_projected_gradient_tolerance(PGTOL)
        .with_relative_cost_change_tolerance(FTOL);
    let run = Executor::new(problem, solver, LbfgsState::new(x0.clone(), 10))
        .max_iter(max_iter)
        .run();
    let (iterations, evaluations, outcome) = match &run {
        Ok(r) => (r.iter(), r.cost_evals(), format!("{:?}", r.reason)),
        Err(e) => (0, 0, format!("error: {e}")),
    };
    let (theta, lml) = match start_best.into_inner() {
        Some((lml, theta)) => (theta, Some(lml)),
        None => (vec![], None),
    };
    let report = StartReport {
        start_theta: x0,
        theta,
        log_marginal_likelihood: lml,
        iterations,
        evaluations,
        outcome,
    };
    (report, start_jitter.into_inner())
}
