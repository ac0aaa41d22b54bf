//! The paper's real-robot experiment rehearsed in simulation [paper 6.2]: GP, P-Moth and
//! Casting on the same seeds, one batch each, beside the paper's own results (GP 60 %, P-Moth
//! 40 %, 20 trials each), with intervals, McNemar's test between GP and P-Moth, and a figure.
//!
//! Beside the contenders run two controls on the same seeds ([`CONTROLS`]): a blind upwind
//! drive ([`ControllerKind::Upwind`]) and the GP controller in the same arena with the source
//! releasing nothing (`[plume] amount_ppm_m3 = 0`, written to `OUT/gp-no-odour/arena.toml`).
//! What the GP reaches without odour is not plume tracing, and where the blind drive succeeds
//! as often as a contender, the start, not the odour, earns the rate.
//!
//! The rates are held against a reference ([`super::reference`]): a lab's own real trials
//! (`--reference FILE`), or by default, only in the paper's arena, the paper's real robot.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::batch::{
    BatchError, BatchOptions, BatchProgress, Experiment, ROW_BYTES_ESTIMATE, Shard, Summary,
    run_batch,
};
use super::compare::{CompareError, Comparison, compare};
use super::limits::{LimitError, check_jobs, check_trials, check_work};
use super::plume_map::mean_plume_under_paths;
use super::reference::{Reference, ReferenceError, is_papers_arena};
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

/// The controls a rehearsal runs after the contenders, by their batch directory names: the
/// blind upwind drive, and the GP controller with a source that releases nothing.
pub const CONTROLS: [&str; 2] = [UPWIND_CONTROL, NO_ODOUR_CONTROL];

/// The blind upwind drive's batch directory (and controller) name.
pub const UPWIND_CONTROL: &str = "upwind";

/// The file of a rehearsal's directory that holds its reference (JSON: the [`Reference`], or
/// `null` when it had none), for `view`.
pub const REFERENCE_FILE: &str = "reference.json";

/// The GP-without-odour control's batch directory: the GP controller with the arena's source
/// amount set to zero (its arena file is written inside).
pub const NO_ODOUR_CONTROL: &str = "gp-no-odour";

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
    /// Run the [`CONTROLS`] beside the contenders (the default on the command line).
    pub controls: bool,
    /// A file of real trials to hold the rates against ([`Reference::load`]); None: the
    /// paper's real robot in the paper's arena ([`is_papers_arena`]), no reference elsewhere.
    pub reference: Option<PathBuf>,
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
    /// A file the rehearsal writes is one of its inputs: writing it would replace the input.
    #[error("{}: the rehearsal writes this file, which is its input {}; choose another --out", output.display(), input.display())]
    WouldReplace {
        /// The output.
        output: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// The reference file was refused, or names a controller the rehearsal does not run.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// The no-odour control's arena (the given arena with its source amount set to zero) could
    /// not be written.
    #[error("{}: cannot write the no-odour control's arena from {}: {problem}", path.display(), arena.display())]
    BlankArena {
        /// The arena it copies.
        arena: PathBuf,
        /// The file it was to be written to.
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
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
    /// Every batch: its directory name, its role, its setup.
    setups: Vec<(&'static str, Role, Setup)>,
    reference: Option<Reference>,
    warning: Option<String>,
    scale_note: Option<String>,
}

/// What a batch of a rehearsal is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A strategy under test (GP, P-Moth, Casting, an external program).
    Contender,
    /// A control that shows what a rate is worth ([`CONTROLS`]).
    Control,
}

/// One controller's result beside its reference's.
#[derive(Debug, Clone)]
pub struct RehearsedResult {
    /// The batch's name and directory: `gp`, `pmoth`, `casting` or `external` for a
    /// contender, `upwind` or `gp-no-odour` for a control.
    pub controller: &'static str,
    /// A contender or a control.
    pub role: Role,
    /// Its batch's summary.
    pub summary: Summary,
    /// The reference's real result for it (None without a reference, or when the reference
    /// did not run it).
    pub reference: Option<PaperResult>,
}

impl RehearsedResult {
    /// Whether the reference's real rate lies inside the simulated rate's 95 % interval (None
    /// when the reference did not run this controller): the rehearsal agrees with the real robot.
    pub fn reference_inside(&self) -> Option<bool> {
        let [lo, hi] = self.summary.rate_ci95;
        self.reference.map(|p| (lo..=hi).contains(&p.rate))
    }
}

/// A reference's success count with its rate and 95 % Wilson interval.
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
    /// What the rates are held against (None: no reference; see [`RehearsalSpec::reference`]).
    pub reference: Option<Reference>,
    /// The displacement scale every controller ran with, as recorded in the inputs.
    pub displacement_scale: String,
    /// One result per controller of [`REHEARSED`], in that order, then the external program's.
    pub results: Vec<RehearsedResult>,
    /// McNemar's exact one-sided test of "P-Moth succeeds less often than GP" on the same
    /// seeds (GP the base, P-Moth the candidate).
    pub gp_vs_pmoth: Comparison,
    /// With the controls: McNemar's exact one-sided test of "the GP succeeds less often
    /// without odour" on the same seeds (GP the base, the no-odour control the candidate).
    pub odour_earns: Option<Comparison>,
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
        // The robot must fit the arena before anything about a controller is worth saying (a
        // wind tunnel's clocks do not suit the robot's model either, but its walls come first).
        {
            let arena = crate::arena::Arena::load(&spec.arena).map_err(SetupError::from)?;
            let robot = crate::robot::Robot::load(&spec.robot).map_err(SetupError::from)?;
            for &start in &arena.starts {
                crate::world::World::new(&arena, &robot, start)
                    .map_err(|e| RehearsalError::Trial(TrialError::World(e)))?;
            }
            // No file the rehearsal writes beside its batches may be one of its inputs.
            let inputs = [
                Some(spec.arena.clone()),
                Some(robot.urdf_path.clone()),
                Some(robot.params_path.clone()),
                spec.model.clone(),
                spec.reference.clone(),
            ];
            let outputs = [
                spec.out.join(NO_ODOUR_CONTROL).join("arena.toml"),
                spec.out.join(REFERENCE_FILE),
                spec.out.join("rehearsal.svg"),
            ];
            for output in &outputs {
                if let Some(input) = inputs
                    .iter()
                    .flatten()
                    .find(|i| crate::util::same_file(output, i))
                {
                    return Err(RehearsalError::WouldReplace {
                        output: output.clone(),
                        input: input.clone(),
                    });
                }
            }
        }
        let mut setups: Vec<(&'static str, Role, Setup)> = Vec::new();
        for kind in REHEARSED {
            let model = if kind.uses_model() {
                model_or_default(kind, spec.model.as_deref())
            } else {
                None
            };
            let setup = Setup::builder(&spec.arena)
                .robot(&spec.robot)
                .controller(kind)
                .model(model.as_deref())
                .scale(spec.scale)
                .build()?;
            setups.push((kind.as_str(), Role::Contender, setup));
        }
        if let Some(program) = &spec.external {
            let setup = Setup::builder(&spec.arena)
                .robot(&spec.robot)
                .program(program.clone())
                .scale(spec.scale)
                .build()?;
            setups.push((super::EXTERNAL, Role::Contender, setup));
        }
        if spec.controls {
            let upwind = Setup::builder(&spec.arena)
                .robot(&spec.robot)
                .controller(ControllerKind::Upwind)
                .scale(spec.scale)
                .build()?;
            setups.push((UPWIND_CONTROL, Role::Control, upwind));
        }
        // The no-odour control's setup is built by `run`, once its arena file may be written.
        let batches = setups.len() + usize::from(spec.controls);
        let rows = spec.trials.saturating_mul(batches as u64);
        let reference = match &spec.reference {
            Some(path) => {
                let reference = Reference::load(path)?;
                let names: Vec<&str> = setups
                    .iter()
                    .map(|s| s.0)
                    .chain(spec.controls.then_some(NO_ODOUR_CONTROL))
                    .collect();
                if let Some(c) = reference
                    .controllers
                    .iter()
                    .find(|c| !names.contains(&c.name.as_str()))
                {
                    return Err(ReferenceError::Field {
                        path: path.clone(),
                        controller: c.name.clone(),
                        problem: format!(
                            "this rehearsal runs no such batch (it runs {})",
                            names.join(", ")
                        ),
                    }
                    .into());
                }
                Some(reference)
            }
            None => is_papers_arena(&setups[0].2.arena).then(Reference::paper),
        };
        let warning = check_work(&setups[0].2.arena, rows, jobs, &format!("{rows} trials"))?;
        let scale_note = match (spec.scale, setups[0].2.robot()) {
            (None, Some(robot)) => {
                let given = robot.params.displacement_scale;
                let derived = crate::trial::derived_displacement_scale(
                    robot,
                    setups[0].2.arena.steps.control_s,
                );
                ((given - derived).abs() > 0.01 * derived).then(|| {
                    format!(
                        "note: the robot file's displacement scale, {given}, is not the one derived from its top speed and the moth's, {derived:.1} (docs/MODELS.md section 9): the rehearsal uses {given}; `--scale {derived:.1}` runs the derived one, and `cpt-arena sweep --scale ...` compares scales ({})",
                        robot.params_path.display()
                    )
                })
            }
            _ => None,
        };
        Ok(RehearsalPlan {
            spec,
            jobs,
            setups,
            reference,
            warning,
            scale_note,
        })
    }

    /// What the rates will be held against (None: nothing; see [`RehearsalSpec::reference`]).
    pub fn reference(&self) -> Option<&Reference> {
        self.reference.as_ref()
    }

    /// A line to show when the robot file's displacement scale is not the derived one (and no
    /// `--scale` was given): the rehearsal runs the file's, which may be a mistake.
    pub fn scale_note(&self) -> Option<&str> {
        self.scale_note.as_deref()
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
            .map(|(name, role, s)| (name, role, s.with_interrupt(stop.clone())))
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
        let batches = self.setups.len() + usize::from(spec.controls);
        let rows = spec.trials.saturating_mul(batches as u64);
        crate::util::probe_output_dir(&spec.out, rows.saturating_mul(ROW_BYTES_ESTIMATE))?;
        let no_odour = if spec.controls {
            let blank = write_blank_arena(&spec.arena, &self.batch_dir(NO_ODOUR_CONTROL))?;
            let model = model_or_default(ControllerKind::Gp, spec.model.as_deref());
            let setup = Setup::builder(&blank)
                .robot(&spec.robot)
                .controller(ControllerKind::Gp)
                .model(model.as_deref())
                .sharing_model_of(Some(&self.setups[0].2))
                .scale(spec.scale)
                .build()?;
            Some((NO_ODOUR_CONTROL, Role::Control, setup))
        } else {
            None
        };
        let options = BatchOptions {
            jobs: self.jobs,
            resume: true,
            record: false,
        };
        let mut results = Vec::new();
        for &(controller, role, ref setup) in self.setups.iter().chain(&no_odour) {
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
            let reference = self
                .reference
                .as_ref()
                .and_then(|r| r.entry(controller))
                .map(|e| PaperResult {
                    successes: e.successes,
                    trials: e.trials,
                    rate: e.rate(),
                    rate_ci95: e.rate_ci95(),
                });
            results.push(RehearsedResult {
                controller,
                role,
                summary,
                reference,
            });
        }
        let gp_vs_pmoth = compare(
            &self.batch_dir(ControllerKind::Gp.as_str()),
            &self.batch_dir(ControllerKind::Pmoth.as_str()),
            0.05,
            false,
        )?;
        // The same seeds, the same wind; only the source differs (so the arenas' hashes do).
        let odour_earns = if spec.controls {
            Some(compare(
                &self.batch_dir(ControllerKind::Gp.as_str()),
                &self.batch_dir(NO_ODOUR_CONTROL),
                0.05,
                true,
            )?)
        } else {
            None
        };
        let figure = spec.out.join("rehearsal.svg");
        self.write_figure(&results, &figure)?;
        // What `view` marks beside each batch: the reference as the rehearsal used it.
        let json = serde_json::to_string_pretty(&self.reference).expect("a reference serialises");
        write_result(
            &spec.out.join(REFERENCE_FILE),
            format!("{json}\n").as_bytes(),
        )?;
        Ok(Rehearsal {
            arena_name: self.setups[0].2.arena.name.clone(),
            reference: self.reference.clone(),
            displacement_scale: self.setups[0].2.inputs.displacement_scale.clone(),
            results,
            gp_vs_pmoth,
            odour_earns,
            figure,
        })
    }

    /// Runs trial 0 of each contender with its trajectory and writes the figure to `path`
    /// (the controls as bars only).
    fn write_figure(&self, results: &[RehearsedResult], path: &Path) -> Result<(), RehearsalError> {
        let mut runs = Vec::new();
        for (_, role, setup) in &self.setups {
            if *role == Role::Contender {
                runs.push(Some(setup.run(self.spec.master_seed, 0, true)?));
            } else {
                runs.push(None);
            }
        }
        // The no-odour control, built by `run`, is a bar only.
        runs.resize_with(results.len(), || None);
        let controllers: Vec<RehearsedController> = results
            .iter()
            .zip(&runs)
            .map(|(r, run)| RehearsedController {
                name: r.controller,
                control: r.role == Role::Control,
                rate: r.summary.rate,
                rate_ci95: r.summary.rate_ci95,
                paper_rate: r.reference.map(|p| p.rate),
                reference_word: if self.reference == Some(Reference::paper()) {
                    "paper"
                } else {
                    "real"
                },
                trial: run.as_ref().map(|run| &run.result),
            })
            .collect();
        let seed = runs
            .first()
            .and_then(|r| r.as_ref())
            .map_or(0, |r| r.record.seeds.environment);
        let arena = &self.setups[0].2.arena;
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

/// Writes `arena` with its source amount set to zero (`[plume] amount_ppm_m3 = 0.0`, every
/// other key as it is) to `dir/arena.toml` and returns that path: the no-odour control's arena.
/// The wind, its meander and the trial seeds stay those of the original, so trials pair.
fn write_blank_arena(arena: &Path, dir: &Path) -> Result<PathBuf, RehearsalError> {
    let path = dir.join("arena.toml");
    let fail = |problem: String| RehearsalError::BlankArena {
        arena: arena.to_path_buf(),
        path: path.clone(),
        problem,
    };
    let text = crate::util::read_input(arena).map_err(|e| fail(e.to_string()))?;
    let mut table: toml::Table = text.parse().map_err(|e| fail(format!("{e}")))?;
    let plume = table
        .entry("plume".to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()
        .ok_or_else(|| fail("`plume` is not a table".into()))?;
    plume.insert("amount_ppm_m3".into(), toml::Value::Float(0.0));
    let out = format!(
        "# The no-odour control of a rehearsal: {} with its source releasing nothing.\n{}",
        arena.display(),
        toml::to_string_pretty(&table).map_err(|e| fail(e.to_string()))?
    );
    std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    crate::util::write_atomic(&path, out.as_bytes()).map_err(|e| fail(e.to_string()))?;
    Ok(path)
}
