//! Experiments built on the trial runner: one configured experiment ([`Setup`]: arena, robot,
//! controller, scale), its trials indexed 0, 1, 2, ... with seeds derived from (master seed,
//! index) alone, and the statistics over them (docs/MODELS.md section 10).
//!
//! Every experiment a subcommand of `cpt-arena` runs is here, as a plan checked before any
//! work ([`limits`]: trial and thread counts, the [`cost`] estimate) and one call that runs it
//! and writes its files: [`run`] (one trial), [`batch`] (many, resumable, shardable),
//! [`sweep`], [`rehearse`] (the paper's robot experiment), [`plume_map`], [`plume_fit`];
//! [`compare`] is the regression gate. A finished trial is one [`TrialRecord`].
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::arena::{Arena, ValidArena};
use std::sync::atomic::AtomicBool;

use crate::controller::external::{
    ExternalController, ExternalInput, ExternalSpec, ProgramContext, StateLabels,
};
use crate::controller::{Controller, GP_INPUTS};
use crate::gp::GpModel;
use crate::robot::{Robot, ValidRobot};
use crate::sensor::Mics5524Params;
use crate::trial::{
    Episode, EpisodeSensing, Sensing, TrialError, TrialOptions, TrialResult, run_valid_point_trial,
    run_valid_trial,
};
use crate::trial::{Observer, OdourField, PointAgent};
use crate::util::InputFile;

pub mod batch;
pub mod compare;
pub mod cost;
pub mod draws;
pub mod limits;
pub mod plume_fit;
pub mod plume_map;
pub mod rebuild;
mod record;
pub mod reference;
pub mod rehearse;
pub mod replay;
pub mod robot_fit;
pub mod run;
pub mod sensor_fit;
pub mod sweep;
pub mod tunnel;

pub use crate::controller::ControllerKind;
pub use record::{NumericalErrorRow, RowInputs, TrialFile, TrialRecord, TrialRun};

/// The shipped robot (relative to the repository), used when no robot file is given.
pub const DEFAULT_ROBOT: &str = "robots/mecanum.urdf";
/// The shipped GP model (relative to the repository), used by the gp controller when no model
/// file is given.
pub const DEFAULT_MODEL: &str = "robots/moth-gp.json";

/// The model file `controller` uses: `given`, or for the gp controller the shipped
/// [`DEFAULT_MODEL`] when none is given; `None` for the other controllers without one.
pub fn model_or_default(controller: ControllerKind, given: Option<&Path>) -> Option<PathBuf> {
    match (controller, given) {
        (_, Some(m)) => Some(m.to_path_buf()),
        (ControllerKind::Gp, None) => Some(PathBuf::from(DEFAULT_MODEL)),
        _ => None,
    }
}

pub use crate::controller::{BadScale, check_scale};

/// Why an experiment could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// The arena file could not be read or is invalid.
    #[error(transparent)]
    Arena(#[from] crate::arena::ArenaError),
    /// The robot files (URDF and the TOML beside it) could not be read or are invalid.
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    /// An input file could not be read to record its SHA-256.
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The displacement scale is zero, negative or not finite.
    #[error("the displacement scale must be a positive number, got {0}")]
    BadScale(f64),
    /// A model file was given for a controller that does not use one.
    #[error("{}: a model is only used by the gp controller, not by {controller}", path.display())]
    ModelNotUsed {
        /// The controller that was asked for.
        controller: &'static str,
        /// The model file that would be ignored.
        path: PathBuf,
    },
    /// The external controller's program or flags are unusable.
    #[error("external controller: {0}")]
    External(String),
    /// The model file could not be read, is invalid, or its fast variance could not be prepared.
    #[error(transparent)]
    Model(#[from] crate::gp::GpError),
    /// The model loaded, but the fast variance the trials use could not be prepared from it
    /// (its kernel matrix's eigen-decomposition failed, say).
    #[error("{}: cannot prepare the model for trials", path.display())]
    ModelPreparation {
        /// The model file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: crate::gp::GpError,
    },
    /// The model's input dimension differs from the number of sensor samples per control period.
    #[error(
        "{}: the model takes {found} inputs, but the robot gives its controller {expected} sensor samples per control period (steps.control_s / steps.sensor_s in the arena): it does not match the robot's sensor",
        path.display()
    )]
    ModelInputs {
        /// The model file.
        path: PathBuf,
        /// Inputs the model takes.
        found: usize,
        /// Sensor samples per control period (`steps.control_s / steps.sensor_s`).
        expected: usize,
    },
    /// The point agent's parameters are invalid.
    #[error("point agent: field `{field}`: {problem}")]
    InvalidAgent {
        /// The field, e.g. `max_speed_mps`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// [`Setup::with_start`] named a start pose the arena does not have.
    #[error("{}: start index {index} does not exist (the arena has {count} start poses)", arena.display())]
    NoSuchStart {
        /// The arena.
        arena: PathBuf,
        /// The start index asked for.
        index: usize,
        /// How many start poses the arena has.
        count: usize,
    },
    /// A trial of the setup could not run (e.g. a start pose in an obstacle).
    #[error(transparent)]
    Trial(#[from] TrialError),
    /// A recorded odour was given to a robot setup (only the point agent senses one).
    #[error(
        "a recorded odour (replay or mean) is sensed by the point agent only, not by the robot"
    )]
    OdourNeedsPointAgent,
}

/// The inputs of one experiment, as recorded beside its results.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Inputs {
    /// The arena TOML file.
    pub arena: InputFile,
    /// The robot's URDF file (robot experiments only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_urdf: Option<InputFile>,
    /// The robot TOML beside the URDF: drive, sensor and calibration parameters (robot
    /// experiments only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_toml: Option<InputFile>,
    /// The controller's name: a built-in [`ControllerKind::as_str`] or a custom name.
    pub controller: String,
    /// The GP model file (GP controller only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<InputFile>,
    /// Displacement scale as a decimal string (exact, comparable).
    pub displacement_scale: String,
    /// The moth-scale point agent, when it replaces the robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agent: Option<PointAgent>,
    /// The one start pose every trial begins from (default: trial i from start i modulo the
    /// arena's starts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_index: Option<usize>,
    /// What a point agent senses when not the live plume.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odour: Option<OdourInput>,
    /// The external program and how it is run (`--controller external` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalInput>,
}

impl From<BadScale> for SetupError {
    fn from(e: BadScale) -> Self {
        SetupError::BadScale(e.0)
    }
}

impl Inputs {
    /// What differs between the bodies of two experiments' inputs, in words (the robot files,
    /// the point agent, the fixed start pose or the recorded odour), or None.
    pub fn body_difference(&self, other: &Inputs) -> Option<String> {
        let sha = |f: &Option<InputFile>| f.as_ref().map(|f| f.sha256.clone());
        if sha(&self.robot_urdf) != sha(&other.robot_urdf)
            || sha(&self.robot_toml) != sha(&other.robot_toml)
        {
            return Some("the robot files differ".into());
        }
        if self.agent != other.agent {
            return Some("the point agents differ".into());
        }
        if self.start_index != other.start_index {
            return Some("the start poses differ".into());
        }
        let odour = |i: &Inputs| {
            i.odour
                .as_ref()
                .map(|o| (o.mode.clone(), o.record.sha256.clone()))
        };
        if odour(self) != odour(other) {
            return Some("the recorded odours differ".into());
        }
        None
    }

    /// The hashes of these inputs, as every row of a batch repeats them.
    pub fn row_inputs(&self) -> RowInputs {
        let sha = |f: &Option<InputFile>| f.as_ref().map(|f| f.sha256.clone());
        RowInputs {
            arena: self.arena.sha256.clone(),
            robot_urdf: sha(&self.robot_urdf),
            robot_toml: sha(&self.robot_toml),
            odour_record: self.odour.as_ref().map(|o| o.record.sha256.clone()),
            model: self.model.as_ref().map(|m| m.sha256.clone()),
        }
    }
}

/// A recorded odour that point agents sense instead of the live plume ([`crate::odour`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OdourInput {
    /// How it is sensed: `replay` (the record, frame by frame) or `mean` (its mean map).
    pub mode: String,
    /// The array record (CSV) it comes from.
    pub record: InputFile,
}

/// A field of voltages shared read-only by every trial of a point-agent experiment.
pub type SharedOdour = Arc<dyn OdourField + Send + Sync>;

/// What an experiment moves.
#[derive(Debug, Clone)]
pub enum BodyChoice {
    /// The Mecanum robot (its URDF and TOML).
    Robot(Box<ValidRobot>),
    /// The moth-scale point agent: it senses with the arena's sensor model defaults
    /// ([`Mics5524Params::default`]) at its antennae.
    Point(PointAgent),
}

/// Which body to load for a setup.
#[derive(Debug, Clone)]
pub enum BodySpec<'a> {
    /// The robot of this URDF (with its TOML beside it) or TOML.
    Robot(&'a Path),
    /// The moth-scale point agent with these parameters; its displacement scale defaults to 1
    /// (moth metres).
    Point(PointAgent),
}

/// Makes a fresh controller for each trial (shared by the batch's threads).
pub type ControllerFactory = Arc<dyn Fn() -> Box<dyn Controller> + Send + Sync>;

/// The controller of an experiment: a built-in one by name, a user's own in Rust, or a user's
/// own program.
#[derive(Clone)]
pub enum ControllerChoice {
    /// A built-in controller; the gp controller's model is [`Setup::model`].
    Builtin(ControllerKind),
    /// A user's controller (see [`SetupBuilder::custom`]): the factory makes a fresh one per trial;
    /// its name is [`Inputs::controller`].
    Custom(ControllerFactory),
    /// An external program (see [`SetupBuilder::program`]).
    External {
        /// How to run it.
        spec: Arc<ExternalSpec>,
        /// The state labels its programs gave, shared by the experiment's controllers.
        labels: Arc<StateLabels>,
        /// Raised to fail a tick that waits on the program (Ctrl-C).
        stop: Option<Arc<AtomicBool>>,
    },
}

impl ControllerChoice {
    /// The built-in controller, or `None` for a custom one or a program.
    pub fn kind(&self) -> Option<ControllerKind> {
        match self {
            ControllerChoice::Builtin(kind) => Some(*kind),
            ControllerChoice::Custom(_) | ControllerChoice::External { .. } => None,
        }
    }
}

/// The name of the external controller in every output (`--controller external`).
pub const EXTERNAL: &str = "external";

/// A controller as a command line names it: a built-in one, or an external program.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerSpec {
    /// A built-in controller.
    Builtin(ControllerKind),
    /// An external program ([`SetupBuilder::program`]).
    External(ExternalSpec),
}

impl ControllerSpec {
    /// The name in every output: the built-in's name, or `external`.
    pub fn as_str(&self) -> &'static str {
        match self {
            ControllerSpec::Builtin(k) => k.as_str(),
            ControllerSpec::External(_) => EXTERNAL,
        }
    }
}

impl From<ControllerKind> for ControllerSpec {
    fn from(k: ControllerKind) -> Self {
        ControllerSpec::Builtin(k)
    }
}

/// One configured experiment: everything a trial needs except its index. Cloning shares the
/// model and the odour.
#[derive(Clone)]
pub struct Setup {
    /// The arena: geometry, plume, clocks and start poses, validated once when it was loaded.
    pub arena: ValidArena,
    /// The body: the robot (footprint, wheels, motors, sensor and calibration) or the point
    /// agent.
    pub body: BodyChoice,
    /// A recorded odour the point agent senses instead of the live plume.
    pub odour: Option<SharedOdour>,
    /// The controller: a built-in one or a user's own.
    pub controller: ControllerChoice,
    /// The GP model (GP controller only), shared read-only by every trial.
    pub model: Option<Arc<GpModel>>,
    /// The factor applied to every displacement the controller asks for (dimensionless).
    pub displacement_scale: f64,
    /// What was loaded, with SHA-256 digests, as written beside the results.
    pub inputs: Inputs,
}

fn hash(path: &Path) -> Result<InputFile, SetupError> {
    InputFile::hash(path).map_err(|cause| SetupError::Io {
        path: path.to_path_buf(),
        cause,
    })
}

/// Refuses a model whose input count does not fit the arena's clocks for this body.
fn check_model_inputs(
    model: &GpModel,
    path: &Path,
    arena: &Arena,
    body: &BodySpec<'_>,
) -> Result<(), SetupError> {
    let per_tick = (arena.steps.control_s / arena.steps.sensor_s).round() as usize;
    // The robot reads one control period's samples [paper 6.1]; the point agent a sliding
    // window of the last frames [paper 5.1], so it may sample less often.
    let fits = match body {
        BodySpec::Robot(_) => model.input_dim() == per_tick,
        BodySpec::Point(_) => per_tick <= model.input_dim(),
    };
    if !fits || model.input_dim() != GP_INPUTS {
        return Err(SetupError::ModelInputs {
            path: path.to_path_buf(),
            found: model.input_dim(),
            expected: per_tick,
        });
    }
    Ok(())
}

impl Setup {
    /// An external program's tick that waits when `stop` is raised fails at once (a batch
    /// raises it on Ctrl-C and does not write that trial). No effect on other controllers.
    pub fn with_interrupt(mut self, stop: Arc<AtomicBool>) -> Setup {
        if let ControllerChoice::External { stop: s, .. } = &mut self.controller {
            *s = Some(stop);
        }
        self
    }

    /// True when one controller should serve a worker's trials one after another (an external
    /// program reused through `reset`), false when each trial gets a fresh one.
    pub fn reuses_controller(&self) -> bool {
        matches!(&self.controller, ControllerChoice::External { spec, .. } if !spec.fresh_process)
    }

    /// Every trial begins from start pose `start_index` of the arena (recorded in the inputs).
    ///
    /// # Errors
    /// [`SetupError::NoSuchStart`] when the arena has no such start.
    pub fn with_start(mut self, start_index: usize) -> Result<Setup, SetupError> {
        if start_index >= self.arena.starts.len() {
            return Err(SetupError::NoSuchStart {
                arena: self.arena.display_origin(),
                index: start_index,
                count: self.arena.starts.len(),
            });
        }
        self.inputs.start_index = Some(start_index);
        Ok(self)
    }

    /// The point agent senses `odour` (recorded in the inputs as `input`) instead of the live
    /// plume.
    ///
    /// # Errors
    /// [`SetupError::OdourNeedsPointAgent`] for a robot setup.
    pub fn with_odour(
        mut self,
        odour: SharedOdour,
        input: OdourInput,
    ) -> Result<Setup, SetupError> {
        if !matches!(self.body, BodyChoice::Point(_)) {
            return Err(SetupError::OdourNeedsPointAgent);
        }
        self.odour = Some(odour);
        self.inputs.odour = Some(input);
        Ok(self)
    }

    /// The robot, for a robot setup.
    pub fn robot(&self) -> Option<&Robot> {
        match &self.body {
            BodyChoice::Robot(r) => Some(&***r),
            BodyChoice::Point(_) => None,
        }
    }

    /// A fresh controller for one trial.
    ///
    /// # Panics
    /// When the setup was assembled by hand with the gp controller and no [`Setup::model`]
    /// ([`SetupBuilder::build`] always gives the gp controller its model).
    pub fn make_controller(&self) -> Box<dyn Controller> {
        match &self.controller {
            ControllerChoice::Custom(factory) => factory(),
            ControllerChoice::External { spec, labels, stop } => {
                let sensor = match &self.body {
                    BodyChoice::Robot(r) => r.params.sensor.clone(),
                    BodyChoice::Point(_) => Mics5524Params::default(),
                };
                let body = match &self.body {
                    BodyChoice::Robot(_) => "robot",
                    BodyChoice::Point(_) => "point",
                };
                let context = ProgramContext::new(&self.arena.name, body, &sensor);
                Box::new(ExternalController::new(
                    spec.clone(),
                    context,
                    labels.clone(),
                    stop.clone(),
                ))
            }
            ControllerChoice::Builtin(kind) => kind
                .make(self.model.as_ref())
                .expect("a gp setup holds its model"),
        }
    }

    /// Runs trial `index` of the experiment with master seed `master`, keeping its trajectory
    /// when `record` is true.
    pub fn run(&self, master: u64, index: u64, record: bool) -> Result<TrialRun, TrialError> {
        self.run_observed(master, index, record, &mut [])
    }

    /// [`Setup::run`], with `observers` watching the trial as well (a replay's recorder, say):
    /// the same trial, since observers only read.
    pub fn run_observed(
        &self,
        master: u64,
        index: u64,
        record: bool,
        observers: &mut [&mut dyn Observer],
    ) -> Result<TrialRun, TrialError> {
        let mut controller = self.make_controller();
        self.run_with(controller.as_mut(), master, index, record, observers)
    }

    /// [`Setup::run_observed`] with a controller the caller keeps (a batch's worker reuses one
    /// external program across its trials: [`Setup::reuses_controller`]); it is reset first.
    pub fn run_with(
        &self,
        controller: &mut dyn Controller,
        master: u64,
        index: u64,
        record: bool,
        observers: &mut [&mut dyn Observer],
    ) -> Result<TrialRun, TrialError> {
        let seeds = crate::seeds::trial_seeds(master, index);
        let options = self.trial_options(index, record);
        controller.set_trial_index(index);
        let result = match &self.body {
            BodyChoice::Robot(robot) => {
                run_valid_trial(&self.arena, robot, controller, seeds, &options, observers)?
            }
            BodyChoice::Point(agent) => {
                let sensor = Mics5524Params::default();
                let sensing = match &self.odour {
                    Some(field) => Sensing::Field(field.as_ref()),
                    None => Sensing::Live(&sensor),
                };
                run_valid_point_trial(
                    &self.arena,
                    agent,
                    sensing,
                    controller,
                    seeds,
                    &options,
                    observers,
                )?
            }
        };
        let record = self.record_of(master, index, &result);
        Ok(TrialRun { record, result })
    }

    /// The options of trial `index`: its start pose (the setup's one, or `index` modulo the
    /// arena's starts) and the displacement scale.
    fn trial_options(&self, index: u64, record: bool) -> TrialOptions {
        TrialOptions {
            start_index: self
                .inputs
                .start_index
                .unwrap_or((index % self.arena.starts.len() as u64) as usize),
            displacement_scale: self.displacement_scale,
            record_trajectory: record,
        }
    }

    /// The record (the `trials.jsonl` row) of trial `index` of master seed `master` that ended
    /// with `result`.
    pub fn record_of(&self, master: u64, index: u64, result: &TrialResult) -> TrialRecord {
        let seeds = crate::seeds::trial_seeds(master, index);
        let start_index = self.trial_options(index, false).start_index;
        let mut record = TrialRecord::new(index, start_index, seeds, result, &self.inputs);
        if self.arena.start_region.is_some() {
            record.start = Some(result.start);
        }
        record
    }

    /// Trial `index` of master seed `master` as an [`Episode`] that its caller steps one
    /// control period at a time, deciding every command: built as [`Setup::run`] builds the
    /// trial (the same seeds, start, body, plume and sensor), keeping its trajectory when
    /// `record` is true. The setup's controller is not used; [`Setup::make_controller`] reset
    /// on [`Episode::setup`] and [`Episode::controller_stream`] answers as it would in the
    /// trial.
    ///
    /// # Errors
    /// As [`Setup::run`]: a start the body does not fit, no room in the start region.
    pub fn episode(&self, master: u64, index: u64, record: bool) -> Result<Episode, TrialError> {
        let seeds = crate::seeds::trial_seeds(master, index);
        let options = self.trial_options(index, record);
        match &self.body {
            BodyChoice::Robot(robot) => Episode::robot(&self.arena, robot, seeds, &options),
            BodyChoice::Point(agent) => {
                let sensor = Mics5524Params::default();
                let sensing = match &self.odour {
                    Some(field) => EpisodeSensing::Field(field.clone()),
                    None => EpisodeSensing::Live(&sensor),
                };
                Episode::point(&self.arena, agent, sensing, seeds, &options)
            }
        }
    }
}

/// What a [`SetupBuilder`] runs: a built-in controller, a program, or a user's own in Rust.
enum ControllerRequest {
    Builtin(ControllerKind),
    External(ExternalSpec),
    Custom {
        name: String,
        factory: ControllerFactory,
    },
}

/// The one way to make a [`Setup`]: name the arena file, then (each optional) the body, the
/// controller, its model and the displacement scale, then [`SetupBuilder::build`], which loads
/// and checks every file once. The defaults are the paper's robot experiment: the shipped robot
/// ([`DEFAULT_ROBOT`]), the gp controller with the shipped model ([`DEFAULT_MODEL`]), and the
/// robot file's displacement scale (1 for the point agent).
///
/// ```no_run
/// use std::path::Path;
/// use cpt_arena::experiment::{BodySpec, ControllerKind, Setup};
///
/// let setup = Setup::builder(Path::new("arenas/robot-open.toml"))
///     .body(BodySpec::Robot(Path::new("robots/mecanum.urdf")))
///     .controller(ControllerKind::Pmoth)
///     .scale(Some(20.0))
///     .build()?;
/// # Ok::<(), cpt_arena::experiment::SetupError>(())
/// ```
#[must_use = "a builder does nothing until `build` is called"]
pub struct SetupBuilder<'a> {
    arena: &'a Path,
    body: BodySpec<'a>,
    controller: ControllerRequest,
    model: Option<&'a Path>,
    scale: Option<f64>,
    sharing: Option<&'a Setup>,
}

impl Setup {
    /// A builder of a setup in the arena of `arena_path` ([`SetupBuilder`]).
    pub fn builder(arena_path: &Path) -> SetupBuilder<'_> {
        SetupBuilder {
            arena: arena_path,
            body: BodySpec::Robot(Path::new(DEFAULT_ROBOT)),
            controller: ControllerRequest::Builtin(ControllerKind::Gp),
            model: None,
            scale: None,
            sharing: None,
        }
    }
}

impl<'a> SetupBuilder<'a> {
    /// The body: the robot of a URDF (with its TOML beside it) or TOML, or the moth-scale point
    /// agent (which may run in any arena, the narrow wind tunnel included).
    pub fn body(mut self, body: BodySpec<'a>) -> Self {
        self.body = body;
        self
    }

    /// The robot of this URDF (with its TOML beside it) or TOML.
    pub fn robot(self, path: &'a Path) -> Self {
        self.body(BodySpec::Robot(path))
    }

    /// A built-in controller; the gp controller takes [`SetupBuilder::model`], or the shipped
    /// [`DEFAULT_MODEL`] when none is given.
    pub fn controller(mut self, kind: ControllerKind) -> Self {
        self.controller = ControllerRequest::Builtin(kind);
        self
    }

    /// The controller a command line names: a built-in one ([`SetupBuilder::controller`]) or
    /// a program ([`SetupBuilder::program`]).
    pub fn controller_spec(self, spec: &ControllerSpec) -> Self {
        match spec {
            ControllerSpec::Builtin(kind) => self.controller(*kind),
            ControllerSpec::External(program) => self.program(program.clone()),
        }
    }

    /// An external program as the controller (see [`crate::controller::external`]), which takes
    /// no model file: the program loads its own. Batches, sweeps, comparisons and seeds work as
    /// for the built-in controllers; with a program that uses only its `seed`, in lockstep, a
    /// trial is the same for any number of threads.
    pub fn program(mut self, spec: ExternalSpec) -> Self {
        self.controller = ControllerRequest::External(spec);
        self
    }

    /// Your own controller: `factory` makes a fresh one per trial; `name` identifies it in
    /// every output (and so in `compare`). Batches, sweeps, comparisons and seeds work exactly
    /// as for the built-in controllers.
    pub fn custom(
        mut self,
        name: &str,
        factory: impl Fn() -> Box<dyn Controller> + Send + Sync + 'static,
    ) -> Self {
        self.controller = ControllerRequest::Custom {
            name: name.to_string(),
            factory: Arc::new(factory),
        };
        self
    }

    /// The gp controller's model file (refused for the other controllers).
    pub fn model(mut self, path: Option<&'a Path>) -> Self {
        self.model = path;
        self
    }

    /// The displacement scale, overriding the robot file's (1 for the point agent) when given.
    pub fn scale(mut self, scale: Option<f64>) -> Self {
        self.scale = scale;
        self
    }

    /// Takes the GP model from `loaded` (a setup built from the same model file) instead of
    /// loading and preparing it again; it is still checked against this arena's clocks. The
    /// tunnel's two environments share one model this way.
    pub fn sharing_model_of(mut self, loaded: Option<&'a Setup>) -> Self {
        self.sharing = loaded;
        self
    }

    /// Loads and checks the arena, the body, the model and the scale, and hashes the inputs.
    ///
    /// # Errors
    /// [`SetupError::ModelNotUsed`] for a model file given to a controller that uses none;
    /// [`SetupError::External`] for a bad program spec (a timeout that is not positive, an
    /// unclosed quote, an address without a port); an unreadable or invalid arena, robot or
    /// model; a model whose inputs do not fit the arena's clocks; a bad point agent or scale.
    pub fn build(self) -> Result<Setup, SetupError> {
        match self.controller {
            ControllerRequest::Builtin(kind) => {
                let model = model_or_default(kind, self.model);
                if let (Some(m), false) = (&model, kind.uses_model()) {
                    return Err(SetupError::ModelNotUsed {
                        controller: kind.as_str(),
                        path: m.clone(),
                    });
                }
                let arena = ValidArena::load(self.arena)?;
                let model = match model {
                    Some(path) if kind.uses_model() => {
                        Some(load_model(&path, &arena, &self.body, self.sharing)?)
                    }
                    _ => None,
                };
                let files = Files {
                    arena,
                    arena_path: self.arena,
                    body: self.body,
                    scale: self.scale,
                };
                files.finish(ControllerChoice::Builtin(kind), kind.as_str(), model)
            }
            ControllerRequest::External(spec) => {
                if let Some(m) = self.model {
                    return Err(SetupError::ModelNotUsed {
                        controller: EXTERNAL,
                        path: m.to_path_buf(),
                    });
                }
                spec.validate().map_err(SetupError::External)?;
                let files = Files {
                    arena: ValidArena::load(self.arena)?,
                    arena_path: self.arena,
                    body: self.body,
                    scale: self.scale,
                };
                let choice = ControllerChoice::External {
                    spec: Arc::new(spec.clone()),
                    labels: Arc::default(),
                    stop: None,
                };
                let mut setup = files.finish(choice, EXTERNAL, None)?;
                setup.inputs.external = Some(spec.input());
                Ok(setup)
            }
            ControllerRequest::Custom { name, factory } => {
                if let Some(m) = self.model {
                    return Err(SetupError::ModelNotUsed {
                        controller: "a custom controller",
                        path: m.to_path_buf(),
                    });
                }
                let files = Files {
                    arena: ValidArena::load(self.arena)?,
                    arena_path: self.arena,
                    body: self.body,
                    scale: self.scale,
                };
                files.finish(ControllerChoice::Custom(factory), &name, None)
            }
        }
    }
}

/// How many parts the GP's fast-variance preparation is split into (faer's degree of
/// parallelism), whatever the thread pool's size: 2, the thread count the shipped results were
/// made with on a 2-core machine, so they stay as they were.
const FAST_VARIANCE_PARTS: usize = 2;

/// The GP model of `path`, checked against this arena's clocks for this body: taken from
/// `loaded` when that setup holds the same file, else loaded and prepared for fast variance.
fn load_model(
    path: &Path,
    arena: &Arena,
    body: &BodySpec<'_>,
    loaded: Option<&Setup>,
) -> Result<(Arc<GpModel>, InputFile), SetupError> {
    let shared = loaded.and_then(|s| {
        let file = s.inputs.model.as_ref()?;
        let model = s.model.clone()?;
        (Path::new(&file.path) == path).then(|| (model, file.clone()))
    });
    match shared {
        Some((model, file)) => {
            check_model_inputs(&model, path, arena, body)?;
            Ok((model, file))
        }
        None => {
            let mut model = GpModel::load(path)?;
            check_model_inputs(&model, path, arena, body)?;
            // The fast variance path (exact within 1e-3), prepared once for all trials. Its
            // eigendecomposition's bits depend on how many parts faer splits it into, so that
            // number is fixed (FAST_VARIANCE_PARTS), not the pool's size (`--jobs`): every GP
            // trial is then the same for any number of threads.
            model
                .prepare_fast_variance(1e-3, faer::Par::rayon(FAST_VARIANCE_PARTS))
                .map_err(|e| SetupError::ModelPreparation {
                    path: path.to_path_buf(),
                    source: e,
                })?;
            Ok((Arc::new(model), hash(path)?))
        }
    }
}

/// The files of a setup once the arena is loaded: the rest of the loading, shared by the
/// built-in and the custom controllers.
struct Files<'a> {
    arena: ValidArena,
    arena_path: &'a Path,
    body: BodySpec<'a>,
    scale: Option<f64>,
}

impl Files<'_> {
    /// Loads the body, fixes the scale and hashes the inputs.
    fn finish(
        self,
        controller: ControllerChoice,
        name: &str,
        model: Option<(Arc<GpModel>, InputFile)>,
    ) -> Result<Setup, SetupError> {
        let (body, default_scale, robot_urdf, robot_toml, agent) = match self.body {
            BodySpec::Robot(path) => {
                let robot = ValidRobot::load(path)?;
                let scale = robot.params.displacement_scale;
                let (urdf, toml) = (hash(&robot.urdf_path)?, hash(&robot.params_path)?);
                (
                    BodyChoice::Robot(Box::new(robot)),
                    scale,
                    Some(urdf),
                    Some(toml),
                    None,
                )
            }
            BodySpec::Point(agent) => {
                agent
                    .validate()
                    .map_err(|(field, problem)| SetupError::InvalidAgent { field, problem })?;
                (
                    BodyChoice::Point(agent.clone()),
                    1.0,
                    None,
                    None,
                    Some(agent),
                )
            }
        };
        let displacement_scale = check_scale(self.scale.unwrap_or(default_scale))?;
        let (model, model_file) = model.unzip();
        let inputs = Inputs {
            arena: hash(self.arena_path)?,
            robot_urdf,
            robot_toml,
            agent,
            start_index: None,
            odour: None,
            external: None,
            controller: name.to_string(),
            model: model_file,
            displacement_scale: format!("{displacement_scale}"),
        };
        Ok(Setup {
            arena: self.arena,
            body,
            odour: None,
            controller,
            model,
            displacement_scale,
            inputs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_is_a_finite_positive_number() {
        assert_eq!(check_scale(20.0), Ok(20.0));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = check_scale(bad).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with("the displacement scale must be a positive number")
            );
        }
        assert!(matches!(
            SetupError::from(BadScale(-2.0)),
            SetupError::BadScale(s) if s == -2.0
        ));
    }
}
