//! Progress bars on standard error (indicatif), fed by the library's progress events.
use indicatif::{ProgressBar, ProgressStyle};

use cpt_arena::experiment::batch::BatchProgress;
use cpt_arena::experiment::plume_fit::{FitParameter, FitProgress};
use cpt_arena::experiment::plume_map::MapProgress;

/// A bar per batch: trials done out of the batch's, successes so far, elapsed time and ETA.
#[derive(Default)]
pub struct BatchBar {
    bar: Option<ProgressBar>,
    label: Option<String>,
}

impl BatchBar {
    /// A bar that names its batch in front (one bar per cell of an experiment).
    pub fn labelled(label: &str) -> BatchBar {
        BatchBar {
            bar: None,
            label: Some(label.to_string()),
        }
    }
}

impl BatchProgress for BatchBar {
    fn start(&mut self, done: u64, total: u64) {
        let bar = ProgressBar::new(total);
        let template = match &self.label {
            Some(_) => {
                "{prefix:26} {bar:30} {pos}/{len} trials  {msg}  [{elapsed_precise} < {eta_precise}]"
            }
            None => {
                "{bar:30} {pos}/{len} trials  {msg}  [{elapsed_precise} < {eta_precise}, {per_sec}]"
            }
        };
        bar.set_style(ProgressStyle::with_template(template).expect("valid template"));
        if let Some(label) = &self.label {
            bar.set_prefix(label.clone());
        }
        bar.set_position(done);
        self.bar = Some(bar);
    }

    fn trial_finished(&mut self, finished: u64, successes: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(finished);
            bar.set_message(format!(
                "{successes} successes ({:.0} %)",
                100.0 * successes as f64 / finished as f64
            ));
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish();
        }
    }
}

/// The plume map's bar: plume steps done, live filaments, ETA; cleared at the end.
#[derive(Default)]
pub struct PlumeBar {
    bar: Option<ProgressBar>,
}

impl MapProgress for PlumeBar {
    fn start(&mut self, total_steps: u64) {
        let bar = ProgressBar::new(total_steps);
        bar.set_style(
            ProgressStyle::with_template("plume {bar:40} {percent:>3}% {msg} eta {eta}")
                .expect("a valid template"),
        );
        self.bar = Some(bar);
    }

    fn advanced(&mut self, steps_done: u64, live_filaments: usize) {
        if let Some(bar) = &self.bar {
            bar.set_position(steps_done);
            bar.set_message(format!("{live_filaments} filaments"));
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// The plume fit's bar: evaluations done out of the most, the best objective and its
/// parameters, ETA; cleared at the end.
#[derive(Default)]
pub struct FitBar {
    bar: Option<ProgressBar>,
}

impl FitProgress for FitBar {
    fn start(&mut self, max_evaluations: usize) {
        let bar = ProgressBar::new(max_evaluations as u64);
        bar.set_style(
            ProgressStyle::with_template("fit {bar:30} {pos}/{len} evaluations  {msg}  eta {eta}")
                .expect("a valid template"),
        );
        self.bar = Some(bar);
    }

    fn evaluated(&mut self, evaluations: usize, objective: f64, values: &[(FitParameter, f64)]) {
        if let Some(bar) = &self.bar {
            bar.set_position(evaluations as u64);
            let values: Vec<String> = values
                .iter()
                .map(|(p, v)| format!("{} {v:.4}", p.name()))
                .collect();
            bar.set_message(format!("best {objective:.4} at {}", values.join(", ")));
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
