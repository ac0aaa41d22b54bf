//! The fitted model and its predictions (docs/MODELS.md section 7):
//! `mu = k*^T alpha`, `var = k** - |L^-1 k*|^2` with `k** = c + s` (the white noise is on K's
//! diagonal, not in k*: scikit-learn's convention), then un-normalised per output.
//!
//! When training rows share their inputs (a mirrored row and its image), everything derived is
//! on the n distinct inputs ([`fit::Replicates`]): with `U` the rows' group indicators,
//! `U^T K^-1 y = C^-1 ybar` and `U^T K^-1 U = C^-1` for `C = c R + sigma diag(1 / a_i)`, so
//! `mu = k*_u^T C^-1 ybar` and `var = k** - k*_u^T C^-1 k*_u`, exactly, from n cross-covariances
//! instead of N.
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, Par};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use super::fit::{self, FitOptions, FitReport, TrainSet};
use super::kernel::{Kernel, dot, fill_cross, scale_inputs};
use super::lowrank::LowRankVariance;
use super::{GpError, N_OUTPUTS};

/// Mean and standard deviation of both outputs `[dx, dy]` at one input, in output units (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Predictive mean of `[dx, dy]`, m.
    pub mean: [f64; N_OUTPUTS],
    /// Predictive standard deviation of `[dx, dy]`, m.
    pub std: [f64; N_OUTPUTS],
}

impl Prediction {
    /// Draws `[dx, dy]`, each from its own `N(mu, sigma)` (paper eq. 4.5): one standard normal
    /// per output from `rng`, in output order ([`GpModel::sample_with`] is this after a
    /// prediction).
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> [f64; N_OUTPUTS] {
        std::array::from_fn(|o| {
            let e: f64 = StandardNormal.sample(rng);
            self.mean[o] + self.std[o] * e
        })
    }
}

/// Leave-one-out R^2 of a model ([`GpModel::loo_r2`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct LooR2 {
    /// Per output, `[dx, dy]`.
    pub outputs: [f64; N_OUTPUTS],
    /// Both outputs together.
    pub total: f64,
}

/// A fitted Gaussian process with two outputs (dx, dy).
///
/// **One shared kernel for both outputs** (scikit-learn's multi-output convention with a 2-column
/// `y`): one set of hyperparameters maximises the sum of the two outputs' LMLs, one Cholesky
/// factor serves both, and each output keeps its own mean/std normalisation, so the predictive
/// std of output k is `y_std_k * sqrt(c + s - |L^-1 k*|^2)`.
///
/// Everything derived (scaled inputs, Cholesky factor, `alpha`) is recomputed sequentially
/// (`Par::Seq`) from the training data and hyperparameters, both after a fit and after a load,
/// so a loaded model predicts bit-identical values. With replicated inputs it is on the distinct
/// inputs (the module's documentation).
#[derive(Clone, Debug)]
pub struct GpModel {
    pub(crate) ts: TrainSet,
    pub(crate) kernel: Kernel,
    pub(crate) lml: f64,
    pub(crate) report: Option<FitReport>,
    pub(crate) normalize_y: bool,
    // derived, on the distinct inputs when inputs repeat
    /// The rows grouped by their inputs, when some repeat.
    pub(crate) rep: Option<fit::Replicates>,
    pub(crate) z_train: Vec<f64>,
    /// The same by input (d columns of n values), for the cross-covariance's loops.
    pub(crate) z_cols: Vec<f64>,
    pub(crate) inv_scales: Vec<f64>,
    pub(crate) chol: Mat<f64>,
    pub(crate) alpha: Mat<f64>,
    pub(crate) jitter: f64,
    pub(crate) fast: Option<LowRankVariance>,
}

/// Reusable per-caller buffers that make single-query prediction allocation-free. Create one per
/// thread with [`GpModel::scratch`].
#[derive(Clone, Debug)]
pub struct PredictScratch {
    k: Mat<f64>,
    /// `sqrt(a_i) k*_i`, the cross-covariance the low-rank variance reads with replicated inputs.
    k_weighted: Vec<f64>,
    z: Vec<f64>,
    /// Indices of the k* entries the low-rank projection reads (capacity N, so filling it
    /// never allocates).
    projected: Vec<u32>,
    last_rank: usize,
}

impl PredictScratch {
    /// Eigenpairs the last fast prediction used (0: it took the exact path).
    pub fn last_fast_rank(&self) -> usize {
        self.last_rank
    }
}

impl GpModel {
    /// Fits a model to row-major inputs `x` (n x d) and outputs `y` (n x 2).
    pub fn fit(x: &[f64], d: usize, y: &[f64], opts: &FitOptions) -> Result<Self, GpError> {
        let ts = TrainSet::new(x.to_vec(), d, y.to_vec(), opts.normalize_y)?;
        let initial = opts
            .initial
            .clone()
            .unwrap_or_else(|| Kernel::initial(d, opts.ard));
        initial.validate(d)?;
        let (kernel, report) = if opts.optimize {
            let (k, _, r) = fit::optimise(&ts, &initial, opts)?;
            (k, Some(r))
        } else {
            (initial, None)
        };
        Self::assemble(ts, kernel, report, opts.normalize_y)
    }

    /// Fits a model to rows of `D` inputs and `[dx, dy]` outputs.
    pub fn fit_rows<const D: usize>(
        x: &[[f64; D]],
        y: &[[f64; N_OUTPUTS]],
        opts: &FitOptions,
    ) -> Result<Self, GpError> {
        Self::fit(x.as_flattened(), D, y.as_flattened(), opts)
    }

    /// Fits a model to an n x d input matrix and an n x 2 output matrix.
    pub fn fit_mat(
        x: faer::MatRef<'_, f64>,
        y: faer::MatRef<'_, f64>,
        opts: &FitOptions,
    ) -> Result<Self, GpError> {
        if y.ncols() != N_OUTPUTS || y.nrows() != x.nrows() {
            return Err(GpError::Dimension {
                what: "output matrix (n x 2, one row per input row)",
                found: y.nrows() * y.ncols(),
                expected: x.nrows() * N_OUTPUTS,
            });
        }
        let xs: Vec<f64> = (0..x.nrows())
            .flat_map(|i| (0..x.ncols()).map(move |k| x[(i, k)]))
            .collect();
        let ys: Vec<f64> = (0..y.nrows())
            .flat_map(|i| (0..N_OUTPUTS).map(move |k| y[(i, k)]))
            .collect();
        Self::fit(&xs, x.ncols(), &ys, opts)
    }

    /// Builds the model at given hyperparameters (no optimisation).
    pub(crate) fn assemble(
        ts: TrainSet,
        kernel: Kernel,
        report: Option<FitReport>,
        normalize_y: bool,
    ) -> Result<Self, GpError> {
        kernel.validate(ts.d)?;
        let inv_scales = kernel.inverse_scales(ts.d);
        let rep = fit::Replicates::of(&ts);
        let (x, yn, inv_count) = match &rep {
            Some(r) => (&r.x[..], r.ybar.as_ref(), Some(&r.inv_count[..])),
            None => (&ts.x[..], ts.yn.as_ref(), None),
        };
        let z_train = scale_inputs(x, &inv_scales);
        let (chol, alpha, jitter) = factor_and_solve(&z_train, ts.d, &kernel, inv_count, yn)?;
        let z_cols = (0..ts.d)
            .flat_map(|k| z_train.iter().skip(k).step_by(ts.d).copied())
            .collect();
        let mut model = Self {
            ts,
            kernel,
            lml: f64::NAN,
            report,
            normalize_y,
            rep,
            z_train,
            z_cols,
            inv_scales,
            chol,
            alpha,
            jitter,
            fast: None,
        };
        model.lml = model.lml_from_factor();
        Ok(model)
    }

    /// LML of the model's own factor: `-1/2 sum_k y_k^T a_k - 2 sum ln L_ii - n ln(2 pi)`, or
    /// its form on the distinct inputs ([`fit::lml_of_factor`]).
    fn lml_from_factor(&self) -> f64 {
        let n = self.alpha.nrows();
        let yn = match &self.rep {
            Some(r) => r.ybar.as_ref(),
            None => self.ts.yn.as_ref(),
        };
        let mut fit = 0.0;
        for o in 0..N_OUTPUTS {
            for i in 0..n {
                fit += yn[(i, o)] * self.alpha[(i, o)];
            }
        }
        let half_log_det: f64 = (0..n).map(|i| self.chol[(i, i)].ln()).sum();
        fit::lml_of_factor(
            &self.ts,
            self.rep.as_ref(),
            &self.kernel,
            self.jitter,
            fit,
            half_log_det,
        )
    }

    /// The order of the model's factor: its distinct inputs (all N rows when none repeats).
    fn dim(&self) -> usize {
        self.alpha.nrows()
    }

    /// Input dimension d.
    pub fn input_dim(&self) -> usize {
        self.ts.d
    }
    /// Number of training rows N.
    pub fn n_train(&self) -> usize {
        self.ts.n
    }
    /// Fitted (or given) hyperparameters.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }
    /// LML at the model's hyperparameters (normalised outputs, as scikit-learn reports it).
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.lml
    }
    /// What the optimiser did (`None` when the hyperparameters were given).
    pub fn fit_report(&self) -> Option<&FitReport> {
        self.report.as_ref()
    }
    /// Jitter added to the diagonal of the model's K (0 unless K was not positive definite).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
    /// Output normalisation `(mean, std)` per output.
    pub fn normalisation(&self) -> ([f64; N_OUTPUTS], [f64; N_OUTPUTS]) {
        (self.ts.y_mean, self.ts.y_std)
    }

    /// LML and its gradient with respect to log hyperparameters `theta` on this model's training
    /// data (scikit-learn's `log_marginal_likelihood(theta, eval_gradient=True)`).
    pub fn log_marginal_likelihood_at(
        &self,
        theta: &[f64],
        par: Par,
    ) -> Result<(f64, Vec<f64>), GpError> {
        if theta.len() != self.kernel.n_params() || theta.iter().any(|t| !t.is_finite()) {
            return Err(GpError::InvalidOption {
                field: "theta",
                value: format!("{theta:?}"),
                reason: "need one finite log value per hyperparameter",
            });
        }
        // the same arithmetic as the fit: on the distinct inputs when they repeat
        let rep = fit::Replicates::of(&self.ts);
        let mut ws = fit::Workspace::new(fit::fit_dim(&self.ts, rep.as_ref()), par);
        let mut g = vec![0.0; theta.len()];
        let (lml, _) = fit::log_marginal_likelihood(
            &self.ts,
            rep.as_ref(),
            &Kernel::from_theta_unchecked(theta),
            &mut ws,
            par,
            Some(&mut g),
        )?;
        Ok((lml, g))
    }

    /// Buffers for allocation-free [`Self::predict_with`] and friends.
    pub fn scratch(&self) -> PredictScratch {
        let n = self.dim();
        PredictScratch {
            k: Mat::zeros(n, 1),
            k_weighted: if self.rep.is_some() {
                vec![0.0; n]
            } else {
                Vec::new()
            },
            z: vec![0.0; self.ts.d],
            projected: Vec::with_capacity(n),
            last_rank: 0,
        }
    }

    fn check_query(&self, x: &[f64]) -> Result<(), GpError> {
        if x.len() != self.ts.d {
            return Err(GpError::Dimension {
                what: "query inputs",
                found: x.len(),
                expected: self.ts.d,
            });
        }
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(GpError::NotFinite {
                path: None,
                line: 0,
                column: format!("c{k}"),
                value: x[k].to_string(),
            });
        }
        Ok(())
    }

    /// Fills `scratch.k` with k* and returns the normalised means.
    fn cross_and_mean(&self, x: &[f64], s: &mut PredictScratch) -> [f64; N_OUTPUTS] {
        // a scratch made for another model is resized (allocates once), never misused
        if s.k.nrows() != self.dim()
            || s.z.len() != self.ts.d
            || s.k_weighted.len() != self.rep.as_ref().map_or(0, |_| self.dim())
        {
            *s = self.scratch();
        }
        for ((z, v), i) in s.z.iter_mut().zip(x).zip(&self.inv_scales) {
            *z = v * i;
        }
        let k =
            s.k.col_mut(0)
                .try_as_col_major_mut()
                .unwrap()
                .as_slice_mut();
        fill_cross(&self.z_cols, &s.z, self.kernel.constant, k);
        let mut mean = [0.0; N_OUTPUTS];
        for (o, m) in mean.iter_mut().enumerate() {
            *m = dot(k, self.alpha.col(o).try_as_col_major().unwrap().as_slice());
        }
        mean
    }

    fn finish(&self, mean_n: [f64; N_OUTPUTS], var_n: f64) -> Prediction {
        // scikit-learn clips negative variances (rounding) to zero
        let sd = var_n.max(0.0).sqrt();
        Prediction {
            mean: std::array::from_fn(|o| self.ts.y_std[o] * mean_n[o] + self.ts.y_mean[o]),
            std: std::array::from_fn(|o| self.ts.y_std[o] * sd),
        }
    }

    /// Exact mean and std at one input, without allocating (O(N^2): streams the factor once).
    pub fn predict_with(
        &self,
        x: &[f64],
        scratch: &mut PredictScratch,
    ) -> Result<Prediction, GpError> {
        self.check_query(x)?;
        let mean = self.cross_and_mean(x, scratch);
        solve_lower_triangular_in_place(self.chol.as_ref(), scratch.k.as_mut(), Par::Seq);
        let q = scratch.k.col(0).squared_norm_l2();
        Ok(self.finish(mean, self.kernel.prior_variance() - q))
    }

    /// Exact mean and std at one input (allocates a scratch; prefer [`Self::predict_with`]).
    pub fn predict(&self, x: &[f64]) -> Result<Prediction, GpError> {
        self.predict_with(x, &mut self.scratch())
    }

    /// Mean and std using the low-rank variance of [`Self::prepare_fast_variance`] (O(N m));
    /// the exact variance when it has not been prepared. The mean is always exact.
    pub fn predict_fast_with(
        &self,
        x: &[f64],
        scratch: &mut PredictScratch,
    ) -> Result<Prediction, GpError> {
        let Some(fast) = &self.fast else {
            return self.predict_with(x, scratch);
        };
        self.check_query(x)?;
        let mean = self.cross_and_mean(x, scratch);
        let k = scratch.k.col(0).try_as_col_major().unwrap().as_slice();
        // with replicated inputs the low-rank form is of A^1/2 C A^1/2: it reads A^1/2 k*_u
        let k = match &self.rep {
            Some(r) => {
                for ((w, k), root) in scratch.k_weighted.iter_mut().zip(k).zip(&r.root_count) {
                    *w = root * k;
                }
                &scratch.k_weighted[..]
            }
            None => k,
        };
        match fast.quadratic_form(k, &mut scratch.projected) {
            Some((q, rank)) => {
                scratch.last_rank = rank;
                Ok(self.finish(mean, self.kernel.prior_variance() - q))
            }
            None => {
                scratch.last_rank = 0;
                solve_lower_triangular_in_place(self.chol.as_ref(), scratch.k.as_mut(), Par::Seq);
                let q = scratch.k.col(0).squared_norm_l2();
                Ok(self.finish(mean, self.kernel.prior_variance() - q))
            }
        }
    }

    /// Prepares the fast variance path: the eigenpairs of K truncated at the smallest rank whose
    /// a-priori bound on the relative std error is at most `rel_tol`, used with a per-query
    /// adaptive rank (see [`LowRankVariance`]). The fast std is never below the exact one and at
    /// most `rel_tol` (relative) above it.
    pub fn prepare_fast_variance(&mut self, rel_tol: f64, par: Par) -> Result<(), GpError> {
        self.fast = Some(LowRankVariance::new(
            &self.z_train,
            self.ts.d,
            &self.kernel,
            self.jitter,
            self.rep.as_ref().map(|r| &r.count[..]),
            rel_tol,
            par,
        )?);
        Ok(())
    }

    /// The prepared fast variance path, if any.
    pub fn fast_variance(&self) -> Option<&LowRankVariance> {
        self.fast.as_ref()
    }

    /// Exact predictions for a batch of row-major inputs (b x d): one matrix product for the
    /// means and one triangular solve with b right-hand sides for the variances.
    pub fn predict_batch(&self, x: &[f64], par: Par) -> Result<Vec<Prediction>, GpError> {
        let d = self.ts.d;
        if !x.len().is_multiple_of(d) {
            return Err(GpError::Dimension {
                what: "batch inputs (a multiple of the input dimension)",
                found: x.len(),
                expected: x.len() / d * d,
            });
        }
        for row in x.chunks_exact(d) {
            self.check_query(row)?;
        }
        let b = x.len() / d;
        let zq = scale_inputs(x, &self.inv_scales);
        let n = self.dim();
        // K*^T: n x b, one column per query
        let mut kt = Mat::<f64>::zeros(n, b);
        let fill = |j: usize, col: faer::ColMut<'_, f64>| {
            let col = col.try_as_col_major_mut().unwrap().as_slice_mut();
            let zj = &zq[j * d..(j + 1) * d];
            fill_cross(&self.z_cols, zj, self.kernel.constant, col);
        };
        match par {
            Par::Seq => kt.col_iter_mut().enumerate().for_each(|(j, c)| fill(j, c)),
            #[allow(unreachable_patterns)]
            _ => kt
                .par_col_iter_mut()
                .enumerate()
                .for_each(|(j, c)| fill(j, c)),
        }
        let mut means = Mat::<f64>::zeros(b, N_OUTPUTS);
        matmul(
            means.as_mut(),
            Accum::Replace,
            kt.transpose(),
            self.alpha.as_ref(),
            1.0,
            par,
        );
        solve_lower_triangular_in_place(self.chol.as_ref(), kt.as_mut(), par);
        let prior = self.kernel.prior_variance();
        Ok((0..b)
            .map(|j| {
                let q = kt.col(j).squared_norm_l2();
                self.finish([means[(j, 0)], means[(j, 1)]], prior - q)
            })
            .collect())
    }

    /// Draws `[dx, dy]`, each from its own `N(mu, sigma)` (paper eq. 4.5), with the caller's RNG.
    /// Uses the fast variance path when prepared.
    pub fn sample_with<R: Rng + ?Sized>(
        &self,
        x: &[f64],
        scratch: &mut PredictScratch,
        rng: &mut R,
    ) -> Result<[f64; N_OUTPUTS], GpError> {
        Ok(self.predict_fast_with(x, scratch)?.draw(rng))
    }

    /// [`Self::sample_with`] with a fresh scratch.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        x: &[f64],
        rng: &mut R,
    ) -> Result<[f64; N_OUTPUTS], GpError> {
        self.sample_with(x, &mut self.scratch(), rng)
    }

    /// How much of each output the inputs explain out of sample: the leave-one-out R^2,
    /// `1 - sum_i (y_i - mu_-i)^2 / sum_i (y_i - mean y)^2`, with the leave-one-out means in
    /// closed form, `y_i - mu_-i = [K^-1 y]_i / [K^-1]_ii` (Rasmussen and Williams 2006, eq.
    /// 5.12), at the model's hyperparameters. `[dx, dy]` and both together (the sums of squares
    /// added). Costs one triangular inverse (N^3 / 3), and with replicated inputs the N rows'
    /// Cholesky factor (the model keeps the distinct inputs' one): an error only when that
    /// factor fails.
    pub fn loo_r2(&self) -> Result<LooR2, GpError> {
        self.loo_r2_blocks(1)
    }

    /// [`Self::loo_r2`] leaving out consecutive blocks of `block` rows at a time: 2 for a
    /// training set of rows each followed by its mirror image, whose twin would otherwise stay
    /// in and answer for it. In closed form, `y_B - mu_(B|-B) = ([K^-1]_BB)^-1 [K^-1 y]_B`, the
    /// block form of eq. 5.12. An error when `block` is 0 or does not divide N.
    pub fn loo_r2_blocks(&self, block: usize) -> Result<LooR2, GpError> {
        let n = self.ts.n;
        if block == 0 || !n.is_multiple_of(block) {
            return Err(GpError::InvalidOption {
                field: "leave-out block",
                value: format!("{block} rows of {n}"),
                reason: "a block must hold at least one row and divide the training rows",
            });
        }
        // the N rows' own factor: with replicated inputs the model keeps only the distinct
        // inputs' one, so the N x N factor is made here (the same as a model without them)
        let full;
        let (chol, alpha) = match &self.rep {
            None => (&self.chol, &self.alpha),
            Some(_) => {
                full = self.factor_of_all_rows()?;
                (&full.0, &full.1)
            }
        };
        let mut inv = Mat::<f64>::identity(n, n);
        solve_lower_triangular_in_place(chol.as_ref(), inv.as_mut(), Par::Seq);
        // [K^-1]_ij = sum_k (L^-1)_ki (L^-1)_kj, k >= max(i, j)
        let kinv =
            |i: usize, j: usize| -> f64 { (i.max(j)..n).map(|k| inv[(k, i)] * inv[(k, j)]).sum() };
        let mut res = [0.0; N_OUTPUTS];
        let mut tot = [0.0; N_OUTPUTS];
        let mut m = vec![0.0; block * block];
        let mut r = vec![0.0; block];
        for b0 in (0..n).step_by(block) {
            for a in 0..block {
                for c in 0..=a {
                    let v = kinv(b0 + a, b0 + c);
                    m[a * block + c] = v;
                    m[c * block + a] = v;
                }
            }
            if block == 1 {
                // eq. 5.12 as written (the same bits as a plain leave-one-out)
                for (o, ro) in res.iter_mut().enumerate() {
                    let e = self.ts.y_std[o] * alpha[(b0, o)] / m[0];
                    *ro += e * e;
                }
                continue;
            }
            let chol = small_cholesky(&mut m, block);
            for (o, ro) in res.iter_mut().enumerate() {
                for (a, ra) in r.iter_mut().enumerate() {
                    *ra = alpha[(b0 + a, o)];
                }
                if chol {
                    small_cholesky_solve(&m, block, &mut r);
                } else {
                    r.iter_mut().for_each(|v| *v = f64::NAN);
                }
                for v in &r {
                    let e = self.ts.y_std[o] * v;
                    *ro += e * e;
                }
            }
        }
        for (o, t) in tot.iter_mut().enumerate() {
            let mean = (0..n).map(|i| self.ts.y[i * N_OUTPUTS + o]).sum::<f64>() / n as f64;
            *t = (0..n)
                .map(|i| (self.ts.y[i * N_OUTPUTS + o] - mean).powi(2))
                .sum();
        }
        let r2 = |r: f64, t: f64| if t > 0.0 { 1.0 - r / t } else { 0.0 };
        Ok(LooR2 {
            outputs: std::array::from_fn(|o| r2(res[o], tot[o])),
            total: r2(res.iter().sum(), tot.iter().sum()),
        })
    }

    /// The Cholesky factor of the N rows' K and `K^-1 y` (normalised), as a model whose inputs
    /// are all distinct holds them.
    fn factor_of_all_rows(&self) -> Result<(Mat<f64>, Mat<f64>), GpError> {
        let z = scale_inputs(&self.ts.x, &self.inv_scales);
        let (chol, alpha, _) =
            factor_and_solve(&z, self.ts.d, &self.kernel, None, self.ts.yn.as_ref())?;
        Ok((chol, alpha))
    }

    /// Training inputs, row-major N x d.
    pub fn train_inputs(&self) -> &[f64] {
        &self.ts.x
    }
    /// Training outputs, row-major N x 2.
    pub fn train_outputs(&self) -> &[f64] {
        &self.ts.y
    }
}

/// The lower Cholesky factor of K (or, with `inv_count`, of the distinct inputs' C) for scaled
/// inputs `z`, sequential, its strictly upper part zeroed, and `K^-1 yn`; with the jitter added.
fn factor_and_solve(
    z: &[f64],
    d: usize,
    kernel: &Kernel,
    inv_count: Option<&[f64]>,
    yn: faer::MatRef<'_, f64>,
) -> Result<(Mat<f64>, Mat<f64>, f64), GpError> {
    let (n, par) = (z.len() / d, Par::Seq);
    let mut chol = Mat::zeros(n, n);
    let mut mem = MemBuffer::new(fit::stack_req(n, par));
    let jitter = fit::factor_in_place(
        z,
        d,
        kernel,
        inv_count,
        &mut chol,
        None,
        par,
        MemStack::new(&mut mem),
    )?;
    // zero the strictly upper part so the factor is a clean lower-triangular matrix
    for j in 1..n {
        for i in 0..j {
            chol[(i, j)] = 0.0;
        }
    }
    let alpha = fit::solve_alpha(chol.as_ref(), yn, par);
    Ok((chol, alpha, jitter))
}

/// In place: the lower Cholesky factor of the symmetric `b x b` matrix `m` (row-major); `false`
/// when it is not positive definite.
fn small_cholesky(m: &mut [f64], b: usize) -> bool {
    for j in 0..b {
        let mut d = m[j * b + j];
        for k in 0..j {
            d -= m[j * b + k] * m[j * b + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        m[j * b + j] = d;
        for i in j + 1..b {
            let mut v = m[i * b + j];
            for k in 0..j {
                v -= m[i * b + k] * m[j * b + k];
            }
            m[i * b + j] = v / d;
        }
    }
    true
}

/// Solves `L L^T x = r` in place with the factor of [`small_cholesky`].
fn small_cholesky_solve(l: &[f64], b: usize, r: &mut [f64]) {
    for i in 0..b {
        let mut v = r[i];
        for k in 0..i {
            v -= l[i * b + k] * r[k];
        }
        r[i] = v / l[i * b + i];
    }
    for i in (0..b).rev() {
        let mut v = r[i];
        for k in i + 1..b {
            v -= l[k * b + i] * r[k];
        }
        r[i] = v / l[i * b + i];
    }
}
