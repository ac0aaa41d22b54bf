//! Regression gate between two batches: is the candidate's success rate worse than the base's?
//! McNemar's exact test when both ran on the same seeds (paired by trial index), Fisher's exact
//! test otherwise; both one-sided (docs/MODELS.md section 10).
use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::TrialRecord;
use super::batch::{BatchError, Experiment, read_batch};
use crate::stats::{
    RateTable, Z_95, fisher_exact_worse, mcnemar_exact_worse, rate, wilson_interval,
};
use crate::trial::Outcome;

/// Why two batches could not be compared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// A batch directory could not be read.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// The batches' arena or robot files differ (by SHA-256) and `allow_different` is false;
    /// holds what differs.
    #[error(
        "the batches ran on different inputs ({0}); pass --allow-different to compare them anyway"
    )]
    DifferentInputs(String),
    /// A batch directory holds no trial that ended in a success or a failure (none at all, or
    /// only numerical errors); holds the directory.
    #[error("{0} holds no finished trials (numerical errors do not count)")]
    Empty(String),
    /// A batch that has not finished (no `summary.json`, or fewer rows than its trials) and
    /// `allow_partial` is false.
    #[error(
        "{}: unfinished batch: {problem}; finish it with `cpt-arena batch ... --resume`, or pass --allow-partial to compare the trials it has",
        dir.display()
    )]
    Unfinished {
        /// The batch directory.
        dir: std::path::PathBuf,
        /// What is missing.
        problem: String,
    },
    /// The significance level is not strictly between 0 and 1; holds it.
    #[error("--alpha must lie strictly between 0 and 1, got {0}")]
    BadAlpha(f64),
}

/// One side of a comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Side {
    /// The batch directory.
    pub dir: String,
    /// The controller the batch ran.
    pub controller: String,
    /// Trials counted (those that ended in a numerical error are left out).
    pub n: u64,
    /// Trials that reached the source.
    pub successes: u64,
    /// `successes / n` (0 when `n` is 0).
    pub rate: f64,
    /// 95 % Wilson interval of the rate, [low, high].
    pub rate_ci95: [f64; 2],
}

/// The verdict of `compare`.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The reference batch.
    pub base: Side,
    /// The batch tested for a regression.
    pub candidate: Side,
    /// `mcnemar_exact` (same seeds) or `fisher_exact`.
    pub test: &'static str,
    /// For McNemar: trials only the base / only the candidate solved.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discordant: Option<[u64; 2]>,
    /// One-sided p-value of "the candidate is worse".
    pub p_value: f64,
    /// Significance level of the test.
    pub alpha: f64,
    /// True when `p_value < alpha`: the candidate is significantly worse.
    pub regression: bool,
}

fn side(dir: &Path, exp: &Experiment, rows: &[TrialRecord]) -> Side {
    let valid: Vec<&TrialRecord> = rows.iter().filter(|r| !r.outcome.is_error()).collect();
    let n = valid.len() as u64;
    let successes = valid
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count() as u64;
    let (lo, hi) = wilson_interval(successes, n, Z_95);
    Side {
        dir: dir.display().to_string(),
        controller: exp.inputs.controller.clone(),
        n,
        successes,
        rate: rate(successes, n),
        rate_ci95: [lo, hi],
    }
}

/// Compares two finished batch directories; an unfinished one (no `summary.json`, fewer rows
/// than trials) is [`CompareError::Unfinished`] (see [`compare_allowing_partial`]).
pub fn compare(
    base_dir: &Path,
    cand_dir: &Path,
    alpha: f64,
    allow_different: bool,
) -> Result<Comparison, CompareError> {
    compare_batches(base_dir, cand_dir, alpha, allow_different, false)
}

/// [`compare`], also taking an unfinished batch (no `summary.json`, fewer rows than trials):
/// its finished trials are compared (`cpt-arena compare --allow-partial`).
pub fn compare_allowing_partial(
    base_dir: &Path,
    cand_dir: &Path,
    alpha: f64,
    allow_different: bool,
) -> Result<Comparison, CompareError> {
    compare_batches(base_dir, cand_dir, alpha, allow_different, true)
}

fn compare_batches(
    base_dir: &Path,
    cand_dir: &Path,
    alpha: f64,
    allow_different: bool,
    allow_partial: bool,
) -> Result<Comparison, CompareError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(CompareError::BadAlpha(alpha));
    }
    let (be, br) = read_batch(base_dir)?;
    let (ce, cr) = read_batch(cand_dir)?;
    for (dir, exp, rows) in [(base_dir, &be, &br), (cand_dir, &ce, &cr)] {
        if !allow_partial {
            let trials = exp.indices().count();
            let problem = if !dir.join("summary.json").is_file() {
                Some("no summary.json".to_string())
            } else if rows.len() < trials {
                Some(format!(
                    "{} of its {trials} trials in trials.jsonl",
                    rows.len()
                ))
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(CompareError::Unfinished {
                    dir: dir.to_path_buf(),
                    problem,
                });
            }
        }
        // Trials that ended in a numerical error are neither successes nor failures.
        if rows.iter().all(|r| r.outcome.is_error()) {
            return Err(CompareError::Empty(dir.display().to_string()));
        }
    }
    if !allow_different {
        if be.inputs.arena.sha256 != ce.inputs.arena.sha256 {
            return Err(CompareError::DifferentInputs(format!(
                "arena {} vs {}",
                be.inputs.arena.path, ce.inputs.arena.path
            )));
        }
        if let Some(d) = be.inputs.body_difference(&ce.inputs) {
            return Err(CompareError::DifferentInputs(d));
        }
    }
    let base = side(base_dir, &be, &br);
    let candidate = side(cand_dir, &ce, &cr);
    let same_seeds = be.master_seed == ce.master_seed
        && br.iter().map(|r| r.seeds).eq(cr.iter().map(|r| r.seeds));
    let (test, discordant, p_value) = if same_seeds {
        let cand: BTreeMap<u64, &TrialRecord> = cr.iter().map(|r| (r.index, r)).collect();
        let (mut base_only, mut cand_only) = (0, 0);
        for b in &br {
            let Some(c) = cand.get(&b.index) else {
                continue;
            };
            if b.outcome.is_error() || c.outcome.is_error() {
                continue;
            }
            match (b.outcome == Outcome::Success, c.outcome == Outcome::Success) {
                (true, false) => base_only += 1,
                (false, true) => cand_only += 1,
                _ => {}
            }
        }
        (
            "mcnemar_exact",
            Some([base_only, cand_only]),
            mcnemar_exact_worse(base_only, cand_only),
        )
    } else {
        let p = fisher_exact_worse(RateTable {
            base_successes: base.successes,
            base_n: base.n,
            cand_successes: candidate.successes,
            cand_n: candidate.n,
        });
        ("fisher_exact", None, p)
    };
    Ok(Comparison {
        base,
        candidate,
        test,
        discordant,
        p_value,
        alpha,
        regression: p_value < alpha,
    })
}
