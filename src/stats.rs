//! Statistics of success rates (docs/MODELS.md section 10), plain functions of counts and samples
//! that the training pipeline and the experiments share: the Wilson score interval, Fisher's
//! exact test for two independent batches and McNemar's exact test for two batches on the same
//! seeds, each one-sided ("is the candidate worse than the base?"), and Student's t. Exact sums
//! over log-factorials; reference values from SciPy are committed under `tests/fixtures/stats/`.

/// Two-sided 95 % normal quantile, Phi^-1(0.975).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// Wilson score interval for k successes in n trials at normal quantile `z` (no continuity
/// correction, as SciPy's `binomtest(k, n).proportion_ci(method="wilson")`). (0, 1) for n = 0.
pub fn wilson_interval(k: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = k as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// k / n, or 0 for no trials.
pub fn rate(k: u64, n: u64) -> f64 {
    if n > 0 { k as f64 / n as f64 } else { 0.0 }
}

/// ln(k!) for k = 0..=n, by cumulative sums (exact to rounding for the sizes used here).
fn ln_factorials(n: u64) -> Vec<f64> {
    let mut out = Vec::with_capacity(n as usize + 1);
    let mut acc = 0.0f64;
    out.push(0.0);
    for k in 1..=n {
        acc += (k as f64).ln();
        out.push(acc);
    }
    out
}

/// Binomial upper tail P(X >= k), X ~ Binomial(n, 1/2).
pub fn binomial_half_upper_tail(k: u64, n: u64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if k > n {
        return 0.0;
    }
    let lf = ln_factorials(n);
    let ln_half_n = n as f64 * 0.5f64.ln();
    let terms: Vec<f64> = (k..=n)
        .map(|x| lf[n as usize] - lf[x as usize] - lf[(n - x) as usize] + ln_half_n)
        .collect();
    sum_exp(&terms).min(1.0)
}

/// sum(exp(t)) computed stably.
fn sum_exp(terms: &[f64]) -> f64 {
    let max = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return 0.0;
    }
    max.exp() * terms.iter().map(|t| (t - max).exp()).sum::<f64>()
}

/// A 2 x 2 table of successes and failures of a base and a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RateTable {
    /// Successes of the base.
    pub base_successes: u64,
    /// Trials of the base (at least `base_successes`).
    pub base_n: u64,
    /// Successes of the candidate.
    pub cand_successes: u64,
    /// Trials of the candidate (at least `cand_successes`).
    pub cand_n: u64,
}

/// One-sided Fisher's exact test of "the candidate's success rate is lower than the base's":
/// P(base successes >= observed) under the hypergeometric law with the table's margins. Equals
/// SciPy's `fisher_exact([[bs, bf], [cs, cf]], alternative="greater").pvalue`.
pub fn fisher_exact_worse(t: RateTable) -> f64 {
    let Some(h) = Hypergeometric::of(t) else {
        return 1.0;
    };
    let terms: Vec<f64> = (t.base_successes.max(h.lo)..=h.hi)
        .map(|x| h.ln_pmf(x))
        .collect();
    sum_exp(&terms).min(1.0)
}

/// Two-sided Fisher's exact test of "the two success rates differ" (the paper's test between
/// strategies, figures 12-13): the probability of every table with the margins of `t` that is
/// at most as likely as the observed one. Equals SciPy's `fisher_exact([[as, af], [bs, bf]])`
/// (`alternative="two-sided"`), which counts tables within a relative 1e-7 of the observed
/// probability as equally likely.
pub fn fisher_exact_two_sided(t: RateTable) -> f64 {
    let Some(h) = Hypergeometric::of(t) else {
        return 1.0;
    };
    let observed = h.ln_pmf(t.base_successes);
    let cut = observed + (1.0f64 + 1e-7).ln();
    let terms: Vec<f64> = (h.lo..=h.hi)
        .map(|x| h.ln_pmf(x))
        .filter(|&l| l <= cut)
        .collect();
    sum_exp(&terms).min(1.0)
}

/// The hypergeometric law of the base's successes given a table's margins.
struct Hypergeometric {
    lf: Vec<f64>,
    n: u64,
    row1: u64,
    col1: u64,
    lo: u64,
    hi: u64,
}

impl Hypergeometric {
    /// None when a margin is empty or full (every table is the observed one: p = 1).
    fn of(t: RateTable) -> Option<Hypergeometric> {
        let (a, b) = (t.base_successes, t.base_n - t.base_successes);
        let (c, d) = (t.cand_successes, t.cand_n - t.cand_successes);
        let n = a + b + c + d;
        let row1 = a + b;
        let col1 = a + c;
        if n == 0 || row1 == 0 || row1 == n || col1 == 0 || col1 == n {
            return None;
        }
        Some(Hypergeometric {
            lf: ln_factorials(n),
            n,
            row1,
            col1,
            lo: col1.saturating_sub(n - row1),
            hi: row1.min(col1),
        })
    }

    /// ln P(X = x): x successes in the base row.
    fn ln_pmf(&self, x: u64) -> f64 {
        let (lf, n, row1, col1) = (&self.lf, self.n, self.row1, self.col1);
        lf[row1 as usize] - lf[x as usize] - lf[(row1 - x) as usize] + lf[(n - row1) as usize]
            - lf[(col1 - x) as usize]
            - lf[(n - row1 - (col1 - x)) as usize]
            - (lf[n as usize] - lf[col1 as usize] - lf[(n - col1) as usize])
    }
}

/// Student's two-sample t-test with equal variances, two-sided (the paper's test of the
/// sinuosity index, figures 12c-d and 13b): (t, p). None when either sample has fewer than two
/// values or both have no spread. Equals SciPy's `ttest_ind(a, b, equal_var=True)`.
pub fn student_t_test(a: &[f64], b: &[f64]) -> Option<(f64, f64)> {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let (na, nb) = (a.len() as f64, b.len() as f64);
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (ma, sa) = mean_sd(a)?;
    let (mb, sb) = mean_sd(b)?;
    let df = na + nb - 2.0;
    let pooled = ((na - 1.0) * sa * sa + (nb - 1.0) * sb * sb) / df;
    let se = (pooled * (1.0 / na + 1.0 / nb)).sqrt();
    if se.is_nan() || se <= 0.0 {
        return None;
    }
    let t = (ma - mb) / se;
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    Some((t, (2.0 * dist.sf(t.abs())).min(1.0)))
}

/// One-sided exact McNemar test on paired outcomes (same seeds): `base_only` pairs where only
/// the base succeeded, `cand_only` where only the candidate did. P(X >= base_only),
/// X ~ Binomial(base_only + cand_only, 1/2), as SciPy's
/// `binomtest(base_only, base_only + cand_only, 0.5, alternative="greater").pvalue`.
pub fn mcnemar_exact_worse(base_only: u64, cand_only: u64) -> f64 {
    binomial_half_upper_tail(base_only, base_only + cand_only)
}

/// Median and quartiles (linear interpolation between order statistics, NumPy's default).
pub fn quartiles(values: &[f64]) -> Option<[f64; 3]> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let h = p * (v.len() - 1) as f64;
        let lo = h.floor() as usize;
        let hi = h.ceil() as usize;
        v[lo] + (h - lo as f64) * (v[hi] - v[lo])
    };
    Some([q(0.25), q(0.5), q(0.75)])
}

/// Mean and sample standard deviation (n - 1); sd is 0 for one value.
pub fn mean_sd(values: &[f64]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() == 1 {
        return Some((mean, 0.0));
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Some((mean, var.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_formula_at_the_edges() {
        assert_eq!(wilson_interval(0, 0, Z_95), (0.0, 1.0));
        let (lo, hi) = wilson_interval(0, 20, Z_95);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.16112515).abs() < 1e-7, "{hi}");
        let (lo, hi) = wilson_interval(20, 20, Z_95);
        assert!((lo - 0.83887485).abs() < 1e-7 && hi == 1.0, "{lo}");
    }

    #[test]
    fn binomial_tail_sums_to_one() {
        assert_eq!(binomial_half_upper_tail(0, 10), 1.0);
        assert!((binomial_half_upper_tail(10, 10) - 1.0 / 1024.0).abs() < 1e-15);
        let both = binomial_half_upper_tail(6, 10) + (1.0 - binomial_half_upper_tail(5, 10));
        assert!((both - 1.0 + 0.24609375).abs() < 1e-12, "{both}");
    }

    #[test]
    fn fisher_is_one_for_a_better_candidate_and_small_for_a_worse() {
        let worse = RateTable {
            base_successes: 18,
            base_n: 20,
            cand_successes: 5,
            cand_n: 20,
        };
        assert!(fisher_exact_worse(worse) < 1e-4);
        let better = RateTable {
            base_successes: 5,
            base_n: 20,
            cand_successes: 18,
            cand_n: 20,
        };
        assert!(fisher_exact_worse(better) > 0.999);
    }

    #[test]
    fn quartiles_and_sd() {
        assert_eq!(quartiles(&[4.0, 1.0, 3.0, 2.0]), Some([1.75, 2.5, 3.25]));
        let (m, sd) = mean_sd(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!((m - 2.5).abs() < 1e-15 && (sd - 1.2909944487358056).abs() < 1e-15);
    }
}
