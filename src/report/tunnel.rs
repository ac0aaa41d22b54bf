//! The tunnel experiment's figure (figures 12a-d and 13a-b, with example trajectories as 12e
//! and 13c): per environment, the success bars of every (start, controller) cell with their
//! 95 % Wilson intervals and the paper's figure as a marker where its text gives one, the
//! sinuosity index (mean +- sd), and GP's trial 0 from each start.
use crate::arena::{Arena, FieldGrid};
use crate::trial::TrialResult;

use super::svg::{RateBar, rate_bars_svg, side_by_side, trajectory_svg, value_bars_svg};
use super::trajectory::trial_path_to_end;

/// One (start, controller) cell of an environment's bars.
pub struct TunnelCellBars<'a> {
    /// The start pose's index in the arena.
    pub start: usize,
    /// The controller's name.
    pub controller: &'a str,
    /// Success rate, 0..1.
    pub rate: f64,
    /// Its 95 % Wilson interval, [low, high].
    pub rate_ci95: [f64; 2],
    /// The paper's figure for the cell, when its text gives one: (successes, trials).
    pub paper: Option<[u64; 2]>,
    /// Mean and sample sd of the sinuosity index.
    pub sinuosity: Option<[f64; 2]>,
    /// The rate of each training draw, drawn as dots (empty for one model).
    pub draws: Vec<f64>,
}

/// One environment of the figure.
pub struct TunnelPanel<'a> {
    /// Its name in the outputs (`open`, `obstacle`).
    pub name: &'a str,
    /// The paper's letter for it (`A`, `B`).
    pub letter: &'a str,
    /// Its arena.
    pub arena: &'a Arena,
    /// Its cells, in the order the bars are drawn.
    pub cells: Vec<TunnelCellBars<'a>>,
    /// The map drawn under the example trajectories: its grid and one value per cell.
    pub map: (&'a FieldGrid, &'a [f64]),
    /// GP's trial 0 from each start, with its trajectory.
    pub paths: &'a [TrialResult],
}

/// The figure (SVG text) of `panels`: `trials` per cell, the odour sensed named `odour`.
pub fn tunnel_figure(trials: u64, odour: &str, panels: &[TunnelPanel<'_>]) -> String {
    let mut parts = Vec::new();
    for env in panels {
        let bars: Vec<RateBar> = env
            .cells
            .iter()
            .map(|c| RateBar {
                label: format!("s{} {}", c.start, c.controller),
                rate: c.rate,
                low: c.rate_ci95[0],
                high: c.rate_ci95[1],
                reference: c
                    .paper
                    .map(|p| ("paper".to_string(), p[0] as f64 / p[1] as f64)),
                dots: c.draws.clone(),
            })
            .collect();
        parts.push(rate_bars_svg(
            &format!(
                "environment {} ({}): success within the radius, {} trials per cell, odour {} (95 % Wilson)",
                env.letter, env.name, trials, odour
            ),
            &bars,
        ));
        let sinuosity: Vec<RateBar> = env
            .cells
            .iter()
            .map(|c| {
                let [mean, sd] = c.sinuosity.unwrap_or([0.0, 0.0]);
                RateBar {
                    label: format!("s{} {}", c.start, c.controller),
                    rate: mean,
                    low: (mean - sd).max(0.0),
                    high: mean + sd,
                    reference: None,
                    dots: Vec::new(),
                }
            })
            .collect();
        let top = sinuosity.iter().map(|b| b.high).fold(1.0, f64::max).ceil();
        parts.push(value_bars_svg(
            &format!(
                "environment {}: sinuosity index, mean +- sd (figures 12c-d, 13b)",
                env.letter
            ),
            &sinuosity,
            top,
            &|v| format!("{v:.1}"),
        ));
        let paths: Vec<_> = env
            .paths
            .iter()
            .enumerate()
            .map(|(s, r)| {
                trial_path_to_end(format!("gp from start {s}: {}", r.outcome.as_str()), r)
            })
            .collect();
        parts.push(trajectory_svg(
            env.arena,
            Some(env.map),
            &paths,
            &format!(
                "environment {}: GP's trial 0 from each start over the odour's mean map",
                env.letter
            ),
        ));
    }
    side_by_side(&parts)
}
