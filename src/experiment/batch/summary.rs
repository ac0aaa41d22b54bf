//! `summary.json`: what a batch's finished trials add up to (docs/MODELS.md section 10).
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::Experiment;
use crate::experiment::TrialRecord;
use crate::stats::{Z_95, mean_sd, quartiles, rate, wilson_interval};

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Trials counted (numerical and controller errors excluded).
    pub n: u64,
    /// Trials that reached the source.
    pub successes: u64,
    /// `successes / n` (0 when `n` is 0).
    pub rate: f64,
    /// 95 % Wilson score interval of the rate.
    pub rate_ci95: [f64; 2],
    /// Counts by outcome (`numerical_error` and `controller_error` kept apart from successes
    /// and failures).
    pub outcomes: BTreeMap<String, u64>,
    /// Median and quartiles of the time to source over successes, s.
    pub time_to_source_s: Option<Quartiles>,
    /// Mean sinuosity over the trials that have one (numerical errors excluded).
    pub sinuosity_mean: Option<f64>,
    /// Sample standard deviation of the sinuosity.
    pub sinuosity_sd: Option<f64>,
    /// The experiment summarised.
    pub experiment: Experiment,
}

/// First quartile, median and third quartile of a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quartiles {
    /// First quartile (25 %).
    pub q1: f64,
    /// Median (50 %).
    pub median: f64,
    /// Third quartile (75 %).
    pub q3: f64,
}

impl Summary {
    /// Summarises rows (numerical errors count in `n` but neither as success nor failure of the
    /// strategy; they are reported apart).
    pub fn of(rows: &[TrialRecord], experiment: &Experiment) -> Summary {
        let mut outcomes = BTreeMap::new();
        for r in rows {
            *outcomes.entry(r.outcome.as_str().to_string()).or_insert(0) += 1;
        }
        let successes = outcomes.get("success").copied().unwrap_or(0);
        let errors = rows.iter().filter(|r| r.outcome.is_error()).count() as u64;
        let n = rows.len() as u64 - errors;
        let times: Vec<f64> = rows.iter().filter_map(|r| r.time_to_source_s).collect();
        // A numerically failed trial's path stops at the error: not a path of the strategy.
        let sin: Vec<f64> = rows
            .iter()
            .filter(|r| !r.outcome.is_error())
            .filter_map(|r| r.sinuosity)
            .collect();
        let (lo, hi) = wilson_interval(successes, n, Z_95);
        let ms = mean_sd(&sin);
        Summary {
            n,
            successes,
            rate: rate(successes, n),
            rate_ci95: [lo, hi],
            outcomes,
            time_to_source_s: quartiles(&times).map(|[q1, median, q3]| Quartiles {
                q1,
                median,
                q3,
            }),
            sinuosity_mean: ms.map(|m| m.0),
            sinuosity_sd: ms.map(|m| m.1),
            experiment: experiment.clone(),
        }
    }
}
