//! The kernel of docs/MODELS.md section 7: constant x RBF (isotropic or ARD) + white noise,
//! `k(x, x') = c exp(-|(x - x') / l|^2 / 2) + s [x = x']`, with scikit-learn's `alpha = 1e-10`
//! added to the training diagonal.
//!
//! Hyperparameters are optimised in log space, in scikit-learn's order:
//! `theta = [ln c, ln l_1 (.. ln l_d with ARD), ln s]`.
use faer::reborrow::ReborrowMut;
use faer::{MatMut, Par};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::GpError;

/// scikit-learn's `GaussianProcessRegressor(alpha=1e-10)`: added to the training diagonal only.
pub const DIAGONAL_ALPHA: f64 = 1e-10;

/// Kernel hyperparameters in natural units (of the normalised outputs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kernel {
    /// Signal variance `c` of the constant kernel.
    pub constant: f64,
    /// RBF length scales in input units (volts): one value (isotropic) or one per input (ARD).
    pub length_scales: Vec<f64>,
    /// White-noise variance `s`.
    pub noise_level: f64,
}

impl Kernel {
    /// scikit-learn's defaults: `ConstantKernel(1.0) * RBF(1.0) + WhiteKernel(1.0)`.
    pub fn initial(input_dim: usize, ard: bool) -> Self {
        Self {
            constant: 1.0,
            length_scales: vec![1.0; if ard { input_dim } else { 1 }],
            noise_level: 1.0,
        }
    }

    /// Number of hyperparameters (the length of [`Self::theta`]).
    pub fn n_params(&self) -> usize {
        self.length_scales.len() + 2
    }

    /// True with one length scale per input.
    pub fn is_ard(&self) -> bool {
        self.length_scales.len() > 1
    }

    /// Log-space hyperparameters `[ln c, ln l.., ln s]`.
    pub fn theta(&self) -> Vec<f64> {
        let mut t = Vec::with_capacity(self.n_params());
        t.push(self.constant.ln());
        t.extend(self.length_scales.iter().map(|l| l.ln()));
        t.push(self.noise_level.ln());
        t
    }

    /// Inverse of [`Self::theta`]: `[ln c, ln l.., ln s]`, at least three finite values.
    pub fn from_theta(theta: &[f64]) -> Result<Self, GpError> {
        if theta.len() < 3 || theta.iter().any(|t| !t.is_finite()) {
            return Err(GpError::InvalidOption {
                field: "theta",
                value: format!("{theta:?}"),
                reason: "need finite [ln c, ln l (one or one per input), ln s]",
            });
        }
        Ok(Self::from_theta_unchecked(theta))
    }

    /// [`Self::from_theta`] for a vector known to be well formed (the optimiser's iterates).
    pub(crate) fn from_theta_unchecked(theta: &[f64]) -> Self {
        let p = theta.len();
        Self {
            constant: theta[0].exp(),
            length_scales: theta[1..p - 1].iter().map(|t| t.exp()).collect(),
            noise_level: theta[p - 1].exp(),
        }
    }

    /// Checks the values are finite and positive and the length-scale count fits `input_dim`.
    pub fn validate(&self, input_dim: usize) -> Result<(), GpError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.constant) {
            return Err(invalid("kernel.constant", self.constant));
        }
        if !ok(self.noise_level) {
            return Err(invalid("kernel.noise_level", self.noise_level));
        }
        if let Some(&l) = self.length_scales.iter().find(|&&l| !ok(l)) {
            return Err(invalid("kernel.length_scales", l));
        }
        let n = self.length_scales.len();
        if n != 1 && n != input_dim {
            return Err(GpError::Dimension {
                what: "kernel length scales (1 or one per input)",
                found: n,
                expected: input_dim,
            });
        }
        Ok(())
    }

    /// `1 / l_k` for every input dimension (the isotropic scale repeated).
    pub(crate) fn inverse_scales(&self, input_dim: usize) -> Vec<f64> {
        (0..input_dim)
            .map(|k| 1.0 / self.length_scales[if self.is_ard() { k } else { 0 }])
            .collect()
    }

    /// Prior variance of a noisy observation at any point: `k(x, x) = c + s` (what
    /// scikit-learn's `kernel_.diag` returns; the white noise is included).
    pub fn prior_variance(&self) -> f64 {
        self.constant + self.noise_level
    }
}

fn invalid(field: &'static str, v: f64) -> GpError {
    GpError::InvalidOption {
        field,
        value: v.to_string(),
        reason: "must be finite and positive",
    }
}

/// Scales row-major inputs `x` (n x d) by the inverse length scales: `z = x / l`.
pub(crate) fn scale_inputs(x: &[f64], inv_scales: &[f64]) -> Vec<f64> {
    let d = inv_scales.len();
    x.chunks_exact(d)
        .flat_map(|row| row.iter().zip(inv_scales).map(|(v, s)| v * s))
        .collect()
}

#[inline]
pub(crate) fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Offset of column `j`'s strictly-lower entries in a packed n x n lower triangle
/// (column-major, diagonal excluded).
#[inline]
pub(crate) fn packed_offset(n: usize, j: usize) -> usize {
    j * (n - 1) - j * j.saturating_sub(1) / 2
}

/// Runs `f(j)` for every column `j < n`, in parallel when `par` says so, and returns the results
/// in column order (so reductions over them do not depend on the thread count).
pub(crate) fn map_columns<T: Send>(
    n: usize,
    par: Par,
    f: impl Fn(usize) -> T + Sync + Send,
) -> Vec<T> {
    match par {
        Par::Seq => (0..n).map(f).collect(),
        #[allow(unreachable_patterns)]
        _ => (0..n).into_par_iter().map(f).collect(),
    }
}

/// Fills the lower triangle (diagonal included) of `k` with
/// `K = c R + (s + alpha + jitter) I`, `R_ij = exp(-|z_i - z_j|^2 / 2)`, for scaled inputs `z`;
/// when `r_packed` is given, also stores `c R_ij` (i > j) there, packed by columns, for the
/// gradient. With `full`, the upper triangle is mirrored too.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fill_train_matrix(
    z: &[f64],
    d: usize,
    kernel: &Kernel,
    jitter: f64,
    full: bool,
    mut k: MatMut<'_, f64>,
    r_packed: Option<&mut [f64]>,
    par: Par,
) {
    let n = z.len() / d;
    let c = kernel.constant;
    let diag = c + kernel.noise_level + DIAGONAL_ALPHA + jitter;
    let fill_col = |j: usize, col: &mut [f64], packed: Option<&mut [f64]>| {
        let zj = &z[j * d..(j + 1) * d];
        col[j] = diag;
        for i in j + 1..n {
            col[i] = c * (-0.5 * sq_dist(&z[i * d..(i + 1) * d], zj)).exp();
        }
        if let Some(p) = packed {
            p.copy_from_slice(&col[j + 1..]);
        }
    };
    // split the packed triangle into per-column slices
    let mut packed_cols: Vec<Option<&mut [f64]>> = Vec::with_capacity(n);
    match r_packed {
        Some(mut rest) => {
            for j in 0..n {
                let (head, tail) = rest.split_at_mut(n - 1 - j);
                packed_cols.push(Some(head));
                rest = tail;
            }
        }
        None => packed_cols.resize_with(n, || None),
    }
    match par {
        Par::Seq => {
            for ((j, col), p) in k.rb_mut().col_iter_mut().enumerate().zip(packed_cols) {
                fill_col(j, col.try_as_col_major_mut().unwrap().as_slice_mut(), p);
            }
        }
        #[allow(unreachable_patterns)]
        _ => {
            k.rb_mut()
                .par_col_iter_mut()
                .zip(packed_cols.into_par_iter())
                .enumerate()
                .for_each(|(j, (col, p))| {
                    fill_col(j, col.try_as_col_major_mut().unwrap().as_slice_mut(), p)
                });
        }
    }
    if full {
        for j in 0..n {
            for i in j + 1..n {
                k[(j, i)] = k[(i, j)];
            }
        }
    }
}

/// Exponents `|z* - z_i|^2 / 2` above this give an exactly zero k* entry: `exp(-40) = 4.2e-18`,
/// fifty times below the rounding of any sum of order one that the entry would enter, so the
/// prediction keeps its digits while far training rows add exact zeros (and [`exp_neg`] is
/// only asked for exponents in 0..=40).
pub(crate) const CROSS_CUTOFF: f64 = 40.0;

/// Cross-covariance `k*_i = c exp(-|z* - z_i|^2 / 2)` between one scaled query and the scaled
/// training inputs, given by column (`z_cols`: d columns of n values); the white kernel
/// contributes nothing off the training diagonal. Entries beyond [`CROSS_CUTOFF`] are zero.
///
/// The loops run in the widest instruction set the CPU has (pulp's runtime dispatch) with
/// [`exp_neg`], and round alike on every one of them: the same bits everywhere.
pub(crate) fn fill_cross(z_cols: &[f64], zq: &[f64], constant: f64, out: &mut [f64]) {
    pulp::Arch::new().dispatch(Cross {
        z_cols,
        zq,
        constant,
        out,
    });
}

/// `sum_i a_i b_i` in eight interleaved partial sums (a fixed order, so the same bits on every
/// instruction set), vectorised like [`fill_cross`].
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    struct Dot<'a>(&'a [f64], &'a [f64]);
    impl pulp::WithSimd for Dot<'_> {
        type Output = f64;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> f64 {
            let _ = simd;
            let mut acc = [0.0; 8];
            let (a, b) = (self.0.chunks_exact(8), self.1.chunks_exact(8));
            let tail: f64 = a
                .remainder()
                .iter()
                .zip(b.remainder())
                .map(|(x, y)| x * y)
                .sum();
            for (x, y) in a.zip(b) {
                for ((s, x), y) in acc.iter_mut().zip(x).zip(y) {
                    *s += x * y;
                }
            }
            acc.iter().sum::<f64>() + tail
        }
    }
    pulp::Arch::new().dispatch(Dot(a, b))
}

struct Cross<'a> {
    z_cols: &'a [f64],
    zq: &'a [f64],
    constant: f64,
    out: &'a mut [f64],
}

impl pulp::WithSimd for Cross<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let _ = simd;
        let n = self.out.len();
        // |z* - z_i|^2, summed over the inputs in order (as [`sq_dist`] does)
        self.out.fill(0.0);
        for (col, q) in self.z_cols.chunks_exact(n).zip(self.zq) {
            for (o, z) in self.out.iter_mut().zip(col) {
                *o += (z - q) * (z - q);
            }
        }
        for o in self.out.iter_mut() {
            let h = 0.5 * *o;
            let k = self.constant * exp_neg(h.min(CROSS_CUTOFF));
            *o = if h > CROSS_CUTOFF { 0.0 } else { k };
        }
    }
}

/// `exp(-h)` for `0 <= h <= 700`, within 2 ulp of the correctly rounded value (tested), with
/// nothing but multiplies, adds and bit operations, so that a loop of it vectorises and every
/// instruction set gives the same bits: `exp(-h) = 2^n exp(r)` with `n` the integer nearest
/// `-h / ln 2` and `r = -h - n ln 2` in two parts (Cody and Waite; fdlibm's split of ln 2),
/// `|r| <= ln 2 / 2`, and `exp(r)` by its Taylor series to degree 13 (the rest is below
/// `0.35^14 / 14! = 4e-18`).
#[inline(always)]
pub(crate) fn exp_neg(h: f64) -> f64 {
    // adding 1.5 * 2^52 rounds to the nearest integer and leaves it in the low mantissa bits
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const INV_FACT: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let x = -h;
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = INV_FACT[13];
    for c in INV_FACT[..13].iter().rev() {
        p = p * r + c;
    }
    // n as an integer (two's complement in the low bits), then 2^n as a float
    let n_int = t.to_bits().wrapping_sub(ROUND.to_bits());
    let scale = f64::from_bits(n_int.wrapping_add(1023) << 52);
    p * scale
}
