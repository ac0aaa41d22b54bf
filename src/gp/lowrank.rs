//! Fast variance path (docs/MODELS.md section 7, "low-rank variance"): the top eigenpairs of K.
//!
//! With `K = c R + sigma^2 I = U diag(mu) U^T` (`sigma^2 = s + alpha + jitter`,
//! `mu_i = lambda_i + sigma^2`, `lambda_i` the eigenvalues of `c R`), the exact quadratic form is
//! `q = k*^T K^-1 k* = sum_i (u_i . k*)^2 / mu_i`. Keeping the `m` largest eigenpairs gives
//! `q_m = |W^T k*|^2`, `W = U_m diag(mu)^-1/2` (O(N m) per query instead of O(N^2)).
//!
//! Error bound (a priori, for every query): the noise-free posterior variance is non-negative, so
//! `sum_i (u_i . k*)^2 / lambda_i <= c`, hence the dropped part
//! `q - q_m = sum_{i>m} (u_i . k*)^2 / mu_i <= c lambda_{m+1} / (lambda_{m+1} + sigma^2)`.
//! The fast variance is never smaller than the exact one, the exact one is at least `s`, so the
//! relative std error is at most `(q - q_m) / (2 s)`. The stored rank `m_max` is the smallest
//! whose bound is at most the requested tolerance for every query.
//!
//! Per query, the rank adapts: eigenpairs are taken in blocks of [`BLOCK`], and after each block
//! two bounds on the rest are evaluated from what has been computed,
//! `(c - sum_{i<=m} (u_i . k*)^2 / lambda_i) lambda_{m+1} / (lambda_{m+1} + sigma^2)` (the same
//! inequality with the head removed) and `(|k*|^2 - sum_{i<=m} (u_i . k*)^2) / mu_min`; the query
//! stops as soon as the smaller one guarantees the tolerance against a lower bound of the exact
//! variance. Far from the data (small k*) or close to it (head carries the mass), few blocks
//! suffice. Should rounding ever leave the bound unmet at `m_max`, the exact path answers.
//!
//! Replicated inputs (a training row and its mirror image): the model works on the n distinct
//! inputs with `k*^T K^-1 k* = k*_u^T C^-1 k*_u`, `C = c R + sigma^2 diag(1 / a_i)`. With
//! `A = diag(a_i)` that is `kt^T M^-1 kt` for `kt = A^1/2 k*_u` and
//! `M = A^1/2 C A^1/2 = A^1/2 c R A^1/2 + sigma^2 I`: the same form as above, `M` in place of K
//! and `kt` of k*. The bound holds as it is: `sum_i (u_i . kt)^2 / lambda_i = k*_u^T (c R)^-1
//! k*_u <= c`, and `|kt|^2` is the N rows' `|k*|^2`.
//!
//! Memory: W is stored in f32, one cache line per training row and block, and a query reads
//! only the rows of its k* entries above [`PROJECTION_FLOOR`] `c`; both errors are bounded and
//! taken into the result ([`LowRankVariance::quadratic_form`]), so the fast variance stays at or
//! above the exact one.
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::{Col, Mat, Par};

use super::GpError;
use super::kernel::{DIAGONAL_ALPHA, Kernel, fill_train_matrix};

/// Truncated eigen-decomposition of K for O(N m) variances with a guaranteed error bound.
#[derive(Clone, Debug)]
pub struct LowRankVariance {
    /// `W` in column blocks of [`BLOCK`] (the last one zero-padded), each block row-major: the
    /// entry (i, b * BLOCK + c) is `w[b * n + i].0[c]`. A query reads, block by block,
    /// only the rows of its non-zero k* entries, each row one cache line. Stored in f32 (half
    /// the memory a query streams) and summed in f64; the rounding is bounded and taken into
    /// the result (see [`LowRankVariance::quadratic_form`]).
    w: Vec<Row>,
    /// `1 / sqrt(mu_j)`: the norm of W's column j.
    col_norm: Vec<f64>,
    arch: pulp::Arch,
    n: usize,
    rank: usize,
    /// `mu_i` of the kept columns and one more (the first dropped)
    mu: Vec<f64>,
    /// `lambda_i = max(mu_i - sigma^2, 0)`, same indexing as `mu`
    lambda: Vec<f64>,
    mu_min: f64,
    constant: f64,
    noise: f64,
    sigma2: f64,
    prior: f64,
    tol: f64,
    bound: f64,
    tail_eigenvalue: f64,
}

/// Eigenpairs per step of the adaptive rank.
pub const BLOCK: usize = 16;

/// k* entries below this fraction of the signal variance `c` are left out of the projection,
/// their norm counted in its error bound: with the shipped model in the tunnel, more than half
/// of the 1500 entries, for about 1e-5 of the 1e-3 tolerance.
pub const PROJECTION_FLOOR: f64 = 1e-6;

/// One training row of one column block of W: a cache line, aligned to one.
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct Row([f32; BLOCK]);

impl LowRankVariance {
    /// Eigen-decomposes a model's K (O(N^3), once) and keeps the smallest rank whose bound on
    /// the relative std error is at most `rel_tol`. `z_train` holds the model's `n` scaled
    /// training inputs of `d` values each (row-major), `kernel` and `jitter` are its own. With
    /// `counts` (`a_i` rows at each of the `n` distinct inputs), the matrix is
    /// `M = A^1/2 C A^1/2` and a query passes `A^1/2 k*` (module documentation).
    pub fn new(
        z_train: &[f64],
        d: usize,
        kernel: &Kernel,
        jitter: f64,
        counts: Option<&[f64]>,
        rel_tol: f64,
        par: Par,
    ) -> Result<Self, GpError> {
        if !(rel_tol.is_finite() && rel_tol > 0.0) {
            return Err(GpError::InvalidOption {
                field: "rel_tol",
                value: rel_tol.to_string(),
                reason: "must be finite and positive",
            });
        }
        let n = z_train.len() / d.max(1);
        let kern = kernel;
        let mut k = Mat::zeros(n, n);
        fill_train_matrix(z_train, d, kern, jitter, false, k.as_mut(), None, par);
        if let Some(a) = counts {
            // M = A^1/2 c R A^1/2 + sigma^2 I (lower triangle, as filled)
            let sigma2 = kern.noise_level + DIAGONAL_ALPHA + jitter;
            let root: Vec<f64> = a.iter().map(|a| a.sqrt()).collect();
            for j in 0..n {
                k[(j, j)] = a[j] * kern.constant + sigma2;
                for i in j + 1..n {
                    k[(i, j)] *= root[i] * root[j];
                }
            }
        }
        let mut s = Col::<f64>::zeros(n);
        let mut u = Mat::<f64>::zeros(n, n);
        let params = Default::default();
        let mut mem = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
            n,
            ComputeEigenvectors::Yes,
            par,
            params,
        ));
        evd::self_adjoint_evd(
            k.as_ref(),
            s.as_diagonal_mut(),
            Some(u.as_mut()),
            par,
            MemStack::new(&mut mem),
            params,
        )
        .map_err(|e| GpError::Decomposition {
            what: "eigen-decomposition of K",
            n,
            message: format!("{e:?}"),
        })?;
        drop(k);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
        let sigma2 = kern.noise_level + DIAGONAL_ALPHA + jitter;
        let c = kern.constant;
        let bound_at = |m: usize| -> (f64, f64) {
            if m >= n {
                return (0.0, 0.0);
            }
            let lambda = (s[order[m]] - sigma2).max(0.0);
            (
                c * lambda / (lambda + sigma2) / (2.0 * kern.noise_level),
                lambda,
            )
        };
        let mut rank = n;
        for m in 0..=n {
            if bound_at(m).0 <= rel_tol {
                rank = m;
                break;
            }
        }
        let (bound, tail_eigenvalue) = bound_at(rank);
        let blocks = rank.div_ceil(BLOCK);
        let mut w = vec![Row([0.0; BLOCK]); blocks * n];
        for (j, &e) in order.iter().take(rank).enumerate() {
            let scale = 1.0 / s[e].sqrt();
            let (b, c) = (j / BLOCK, j % BLOCK);
            for i in 0..n {
                w[b * n + i].0[c] = (u[(i, e)] * scale) as f32;
            }
        }
        let mu: Vec<f64> = (0..=rank)
            .map(|j| if j < n { s[order[j]] } else { sigma2 })
            .collect();
        let lambda = mu.iter().map(|m| (m - sigma2).max(0.0)).collect();
        // smallest eigenvalue of K; K is positive definite (it has a Cholesky factor)
        let mu_min = s[order[n - 1]].max(f64::MIN_POSITIVE);
        let col_norm = (0..rank).map(|j| 1.0 / s[order[j]].sqrt()).collect();
        Ok(Self {
            w,
            col_norm,
            arch: pulp::Arch::new(),
            n,
            rank,
            mu,
            lambda,
            mu_min,
            constant: c,
            noise: kern.noise_level,
            sigma2,
            prior: kern.prior_variance(),
            tol: rel_tol,
            bound,
            tail_eigenvalue,
        })
    }

    /// Number of eigenpairs kept (m).
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The guaranteed bound on the relative std error of any query.
    pub fn error_bound(&self) -> f64 {
        self.bound
    }

    /// Largest dropped eigenvalue of `c R` (normalised units).
    pub fn tail_eigenvalue(&self) -> f64 {
        self.tail_eigenvalue
    }

    /// Adaptive `q_m = |W_m^T k|^2` (see the module docs) for `k` = k*, using `idx` as scratch
    /// (capacity N). Returns `(q, m)` with `q <= q_m` (so the variance is never below the exact
    /// one), or `None` when the bound is not met at `m_max` (use the exact path).
    ///
    /// Two approximations, both bounded and taken into the result:
    /// - W is stored in f32: each entry carries a relative error of at most `u = 2^-24`;
    /// - entries of k* below [`PROJECTION_FLOOR`] `c` are left out of the projection (their
    ///   norm `|k_out|` is summed).
    ///
    /// A projection `p_j` computed so is off by at most
    /// `e_j = (u |k*| + |k_out|) |W_j| = (u |k*| + |k_out|) / sqrt(mu_j)` (Cauchy-Schwarz).
    /// Every sum uses the lower bound `(|p_j| - e_j)^2` of `p_j^2`, and the stopping test adds
    /// the spread `4 |p_j| e_j` to the truncation bound.
    pub(crate) fn quadratic_form(&self, k: &[f64], idx: &mut Vec<u32>) -> Option<(f64, usize)> {
        let floor = PROJECTION_FLOOR * self.constant;
        idx.clear();
        idx.resize(k.len(), 0);
        let (mut kept, mut kk, mut kk_out) = (0, 0.0, 0.0);
        for (i, &v) in k.iter().enumerate() {
            let k2 = v * v;
            kk += k2;
            idx[kept] = i as u32;
            if v >= floor {
                kept += 1;
            } else {
                kk_out += k2;
            }
        }
        idx.truncate(kept);
        let idx = &idx[..];
        let m_max = self.rank;
        let k_err = kk.sqrt() * f64::from(f32::EPSILON) * 0.5 + kk_out.sqrt();
        let (mut q, mut head, mut energy, mut spread) = (0.0, 0.0, 0.0, 0.0);
        let mut b = 0;
        loop {
            let e = (b + BLOCK).min(m_max);
            if e > b {
                let block = &self.w[(b / BLOCK) * self.n..][..self.n];
                let p = project_block(self.arch, block, k, idx);
                for i in b..e {
                    let err = k_err * self.col_norm[i];
                    let low = (p[i - b].abs() - err).max(0.0);
                    let p2 = low * low;
                    spread += 4.0 * p[i - b].abs() * err;
                    q += p2;
                    energy += p2 * self.mu[i];
                    if self.lambda[i] > 0.0 {
                        head += p2 * self.mu[i] / self.lambda[i];
                    }
                }
            }
            let next = self.lambda[e];
            let by_mass = (self.constant - head).max(0.0) * next / (next + self.sigma2);
            let by_energy = (kk - energy).max(0.0) / self.mu_min;
            let rest = by_mass.min(by_energy) + spread;
            let var_lower = (self.prior - q - rest).max(self.noise);
            if rest <= 2.0 * self.tol * var_lower {
                return Some((q, e));
            }
            if e >= m_max {
                return None;
            }
            b = e;
        }
    }
}

/// One block of `W^T k*`: `sum_i k_i W[i, block]` over the non-zero entries, in index order.
/// Compiled for the widest instruction set the CPU has (pulp's runtime dispatch, as faer does);
/// Rust never fuses a multiply and an add, so every instruction set rounds alike and gives the
/// same bits.
#[inline]
fn project_block(arch: pulp::Arch, block: &[Row], k: &[f64], idx: &[u32]) -> [f64; BLOCK] {
    arch.dispatch(Project { block, k, idx })
}

struct Project<'a> {
    block: &'a [Row],
    k: &'a [f64],
    idx: &'a [u32],
}

impl pulp::WithSimd for Project<'_> {
    type Output = [f64; BLOCK];

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> [f64; BLOCK] {
        let _ = simd;
        // two sets of accumulators, for even and odd entries, so that consecutive rows do not
        // wait for each other's additions
        let mut acc = [[0.0; BLOCK]; 2];
        let row = |i: u32| -> (f64, &[f32; BLOCK]) {
            let i = i as usize;
            (self.k[i], &self.block[i].0)
        };
        let mut pairs = self.idx.chunks_exact(2);
        for pair in &mut pairs {
            for (acc, &i) in acc.iter_mut().zip(pair) {
                let (kv, w) = row(i);
                for (a, w) in acc.iter_mut().zip(w) {
                    *a += kv * f64::from(*w);
                }
            }
        }
        for &i in pairs.remainder() {
            let (kv, w) = row(i);
            for (a, w) in acc[0].iter_mut().zip(w) {
                *a += kv * f64::from(*w);
            }
        }
        std::array::from_fn(|c| acc[0][c] + acc[1][c])
    }
}
