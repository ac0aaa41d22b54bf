//! The rehearsal's figure: success bars beside one example trajectory per controller.
use crate::arena::{Arena, FieldGrid};
use crate::trial::TrialResult;

use super::svg::{RateBar, rate_bars_svg, side_by_side};
use super::trajectory::{trajectory_figure, trial_path};

/// One controller in the rehearsal figure.
pub struct RehearsedController<'a> {
    /// The controller's name.
    pub name: &'a str,
    /// A control (the blind upwind drive, the GP without odour): labelled so.
    pub control: bool,
    /// Its simulated success rate, 0..1.
    pub rate: f64,
    /// The rate's 95 % interval, [low, high], 0..1.
    pub rate_ci95: [f64; 2],
    /// The paper's rate for it, 0..1, drawn as a marker (None when the paper did not run it).
    pub paper_rate: Option<f64>,
    /// The word written beside the reference marker (`paper`, or `real` for a lab's trials).
    pub reference_word: &'a str,
    /// Its trial 0, with the trajectory, drawn on the map (None: bar only).
    pub trial: Option<&'a TrialResult>,
}

/// The success bars of `controllers` (`trials` each, 95 % Wilson intervals, the paper's rates
/// as markers) beside their trials 0 over `mean`, the mean plume of their trials 0 (a grid and
/// its mean concentration per cell, ppm: the same plume for every controller), coloured by
/// controller state. SVG text.
pub fn rehearsal_figure(
    arena: &Arena,
    mean: (&FieldGrid, &[f64]),
    trials: u64,
    controllers: &[RehearsedController<'_>],
) -> String {
    let bars: Vec<RateBar> = controllers
        .iter()
        .map(|c| RateBar {
            label: if c.control {
                format!("{}\n(control)", c.name)
            } else {
                c.name.to_string()
            },
            rate: c.rate,
            low: c.rate_ci95[0],
            high: c.rate_ci95[1],
            reference: c.paper_rate.map(|r| (c.reference_word.to_string(), r)),
            dots: Vec::new(),
        })
        .collect();
    let bars_svg = rate_bars_svg(
        &format!("success rate, {trials} trials each (95 % Wilson)"),
        &bars,
    );
    let paths: Vec<_> = controllers
        .iter()
        .filter_map(|c| {
            let trial = c.trial?;
            Some(trial_path(
                format!("{}: {}", c.name, trial.outcome.as_str()),
                trial,
            ))
        })
        .collect();
    let map = trajectory_figure(
        arena,
        mean,
        &paths,
        "trial 0 of each controller (same plume), coloured by controller state",
    );
    side_by_side(&[bars_svg, map])
}
