//! The paper's real-robot experiment rehearsed in simulation [paper 6.2]: GP, P-Moth and
//! Casting on the same seeds, one batch each, beside the paper's own results (GP 60 %, P-Moth
//! 40 %, 20 trials each), with intervals, McNemar's test between GP and P-Moth, and a figure.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::batch::{
    BatchError, BatchOptions, BatchProgress, Experiment, ROW_BYTES_ESTIMATE, Shard, Summary,
    run_batch,
};
use super::compare::{CompareError, Comparison, compare};
use super::limits::{LimitError, check_jobs, check_trials, check_work};
use super::plume_map::mean_plume_under_paths;
use super::{ControllerKind, Setup, SetupError, model_or_default};
use crate::controller::external::ExternalSpec;
use crate::report::rehearsal::{RehearsedController, rehearsal_figure};
use crate::stats::{Z_95, wilson_interval};
use crate::trial::TrialError;
use crate::util::{OutputDirError, WriteError, write_result};

/// The paper's real-robot results [paper 6.2, figure 15a]: (controller, successes, trials).
pub const PAPER_ROBOT: [(ControllerKind, u64, u64); 2] =
    [(ControllerKind::Gp, 12, 20), (ControllerKind::Pmoth, 8, 20)];

/// The controllers a rehearsal runs, in the order it reports them.
pub const REHEARSED: [ControllerKind; 3] = [
    ControllerKind::Gp,
    ControllerKind::Pmoth,
    ControllerKind::Casting,
];

/// What to rehearse.
#[derive(Debug, Clone, PartialEq)]
pub struct RehearsalSpec {
    /// The arena file.
    pub arena: PathBuf,
    /// The robot URDF (its TOML beside it) or robot TOML.
    pub robot: PathBuf,
    /// The GP controller's model file (None: the shipped [`super::DEFAULT_MODEL`]).
    pub model: Option<PathBuf>,
    /// Displacement scale (robot metres per moth metre); None: the robot file's.
    pub scale: Option<f64>,
    /// Trials per controller.
    pub trials: u64,
    /// The master seed: every controller faces the same plumes.
    pub master_seed: u64,
    /// Worker threads (None: all cores).
    pub jobs: Option<usize>,
    /// The output directory: one batch per controller inside (`gp`, `pmoth`, `casting`, and
    /// `external` with a program) and `rehearsal.svg`.
    pub out: PathBuf,
    /// An external program rehearsed as one more contender, after the built-in ones.
    pub external: Option<ExternalSpec>,
}

/// Why a rehearsal could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RehearsalError {
    /// The trial count or the thread count is out of range, or the work is too much.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// A controller's experiment could not be set up (its files, scale or model).
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The output directory cannot take the rows.
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// A controller's batch failed or was interrupted ([`BatchError::Interrupted`]).
    #[error("the {controller} batch in {}", dir.display())]
    Batch {
        /// The controller whose batch it was (`gp`, `pmoth`, `casting`, `external`).
        controller: &'static str,
        /// The batch directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<BatchError>,
    },
    /// The GP and P-Moth batches could not be compared.
    #[error(transparent)]
    Compare(#[from] CompareError),
    /// Trial 0 of a controller could not be run again for the figure.
    #[error(transparent)]
    Trial(#[from] TrialError),
    /// The figure could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl RehearsalError {
    /// The batch error behind a failed or interrupted controller's batch.
    pub fn batch_error(&self) -> Option<&BatchError> {
        match self {
            RehearsalError::Batch { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

/// A rehearsal whose inputs are loaded and checked, ready to run.
pub struct RehearsalPlan {
    spec: RehearsalSpec,
    jobs: usize,
    setups: Vec<Setup>,
    warning: Option<String>,
}

/// One controller's result beside the paper's.
#[derive(Debug, Clone)]
pub struct RehearsedResult {
    /// The controller: `gp`, `pmoth`, `casting` or `external`.
    pub controller: &'static str,
    /// Its batch's summary.
    pub summary: Summary,
    /// The paper's real-robot result for it (None when the paper did not run it).
    pub paper: Option<PaperResult>,
}

impl RehearsedResult {
    /// Whether the paper's real-robot rate lies inside the simulated rate's 95 % interval (None
    /// when the paper did not run this controller): the rehearsal agrees with the real robot.
    pub fn paper_inside(&self) -> Option<bool> {
        let [lo, hi] = self.summary.rate_ci95;
        self.paper.map(|p| (lo..=hi).contains(&p.rate))
    }
}

/// A success count of the paper with its rate and 95 % Wilson interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperResult {
    /// Successes.
    pub successes: u64,
    /// Trials.
    pub trials: u64,
    /// `successes / trials`, 0..1.
    pub rate: f64,
    /// 95 % Wilson interval of the rate, [low, high].
    pub rate_ci95: [f64; 2],
}

/// What a rehearsal found.
#[derive(Debug, Clone)]
pub struct Rehearsal {
    /// The arena's name.
    pub arena_name: String,
    /// The displacement scale every controller ran with, as recorded in the inputs.
    pub displacement_scale: String,
    /// One result per controller of [`REHEARSED`], in that order, then the external program's.
    pub results: Vec<RehearsedResult>,
    /// McNemar's exact one-sided test of "P-Moth succeeds less often than GP" on the same
    /// seeds (GP the base, P-Moth the candidate).
    pub gp_vs_pmoth: Comparison,
    /// The figure written: success bars beside trial 0 of each controller.
    pub figure: PathBuf,
}

impl RehearsalPlan {
    /// Checks the trial and thread counts, loads the arena and robot for each controller of
    /// [`REHEARSED`] (GP with the given or the shipped model) and estimates the cost.
    ///
    /// # Errors
    /// A trial count of 0 or above [`super::limits::MAX_TRIALS`], `jobs` outside 1 to
    /// [`super::limits::MAX_JOBS`], unreadable or invalid inputs, and refused work.
    pub fn new(spec: RehearsalSpec) -> Result<RehearsalPlan, RehearsalError> {
        check_trials(spec.trials)?;
        let jobs = check_jobs(spec.jobs)?;
        let mut setups = Vec::new();
        for kind in REHEARSED {
            let model = if kind.uses_model() {
                model_or_default(kind, spec.model.as_deref())
            } else {
                None
            };
            setups.push(
                Setup::builder(&spec.arena)
                    .robot(&spec.robot)
                    .controller(kind)
                    .model(model.as_deref())
                    .scale(spec.scale)
                    .build()?,
            );
        }
        if let Some(program) = &spec.external {
            setups.push(
                Setup::builder(&spec.arena)
                    .robot(&spec.robot)
                    .program(program.clone())
                    .scale(spec.scale)
                    .build()?,
            );
        }
        let rows = spec.trials.saturating_mul(setups.len() as u64);
        let warning = check_work(&setups[0].arena, rows, jobs, &format!("{rows} trials"))?;
        Ok(RehearsalPlan {
            spec,
            jobs,
            setups,
            warning,
        })
    }

    /// A line to show before running when the work will take long (with its estimate).
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// The batch directory of a controller (`gp`, `pmoth`, `casting`, `external`).
    pub fn batch_dir(&self, controller: &str) -> PathBuf {
        self.spec.out.join(controller)
    }

    /// An external program's tick that waits fails at once when `stop` is raised
    /// ([`Setup::with_interrupt`]); pass the flag given to [`RehearsalPlan::run`].
    pub fn with_interrupt(mut self, stop: std::sync::Arc<AtomicBool>) -> RehearsalPlan {
        self.setups = self
            .setups
            .into_iter()
            .map(|s| s.with_interrupt(stop.clone()))
            .collect();
        self
    }

    /// Checks that the output directory can take the rows, runs one batch per controller on the
    /// same seeds (always resuming, so finished batches are reused), compares GP with P-Moth,
    /// runs trial 0 of each again with its trajectory and writes `rehearsal.svg`. `progress`
    /// hears of each batch in turn; `stop` interrupts (the finished trials are kept).
    ///
    /// # Errors
    /// An unwritable output directory, a failed or interrupted batch (with the controller and
    /// its directory), a failed comparison or trial, and an unwritable figure.
    pub fn run(
        &self,
        progress: &mut dyn BatchProgress,
        stop: &AtomicBool,
    ) -> Result<Rehearsal, RehearsalError> {
        let spec = &self.spec;
        let rows = spec.trials.saturating_mul(self.setups.len() as u64);
        crate::util::probe_output_dir(&spec.out, rows.saturating_mul(ROW_BYTES_ESTIMATE))?;
        let options = BatchOptions {
            jobs: self.jobs,
            resume: true,
            record: false,
        };
        let mut results = Vec::new();
        for setup in &self.setups {
            let kind = setup.controller.kind();
            let controller = kind.map_or(super::EXTERNAL, |k| k.as_str());
            let dir = self.batch_dir(controller);
            let experiment = Experiment::new(
                setup.inputs.clone(),
                spec.master_seed,
                spec.trials,
                Shard::WHOLE,
            );
            let summary = run_batch(setup, &experiment, &dir, &options, progress, stop).map_err(
                |source| RehearsalError::Batch {
                    controller,
                    dir,
                    source: Box::new(source),
                },
            )?;
            results.push(RehearsedResult {
                controller,
                summary,
                paper: kind.and_then(paper_result),
            });
        }
        let gp_vs_pmoth = compare(
            &self.batch_dir(ControllerKind::Gp.as_str()),
            &self.batch_dir(ControllerKind::Pmoth.as_str()),
            0.05,
            false,
        )?;
        let figure = spec.out.join("rehearsal.svg");
        self.write_figure(&results, &figure)?;
        Ok(Rehearsal {
            arena_name: self.setups[0].arena.name.clone(),
            displacement_scale: self.setups[0].inputs.displacement_scale.clone(),
            results,
            gp_vs_pmoth,
            figure,
        })
    }

    /// Runs trial 0 of each controller with its trajectory and writes the figure to `path`.
    fn write_figure(&self, results: &[RehearsedResult], path: &Path) -> Result<(), RehearsalError> {
        let mut runs = Vec::new();
        for setup in &self.setups {
            runs.push(setup.run(self.spec.master_seed, 0, true)?);
        }
        let controllers: Vec<RehearsedController> = results
            .iter()
            .zip(&runs)
            .map(|(r, run)| RehearsedController {
                name: r.controller,
                rate: r.summary.rate,
                rate_ci95: r.summary.rate_ci95,
                paper_rate: r.paper.map(|p| p.rate),
                trial: &run.result,
            })
            .collect();
        let seed = runs.first().map_or(0, |r| r.record.seeds.environment);
        let arena = &self.setups[0].arena;
        let (grid, mean) = mean_plume_under_paths(arena, seed);
        let svg = rehearsal_figure(arena, (&grid, &mean), self.spec.trials, &controllers);
        write_result(path, svg.as_bytes())?;
        Ok(())
    }
}

/// The paper's real-robot result for `kind` ([`PAPER_ROBOT`]), with its interval.
pub fn paper_result(kind: ControllerKind) -> Option<PaperResult> {
    PAPER_ROBOT
        .iter()
        .find(|p| p.0 == kind)
        .map(|&(_, successes, trials)| {
            let (lo, hi) = wilson_interval(successes, trials, Z_95);
            PaperResult {
                successes,
                trials,
                rate: successes as f64 / trials as f64,
                rate_ci95: [lo, hi],
            }
        })
}
