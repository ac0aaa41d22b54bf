//! Experiments built on the trial runner: one configured experiment ([`Setup`]: arena, robot,
//! controller, scale), its trials indexed 0, 1, 2, ... with seeds derived from (master seed,
//! index) alone, and the statistics over them (MODELS.md section 10).
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::arena::Arena;
use std::sync::Arc;

use crate::controller::{Casting, Controller, GP_INPUTS, GpController, PMoth, RandomWalk};
use crate::gp::GpModel;
use crate::robot::Robot;
use crate::trial::{Outcome, TrialError, TrialOptions, TrialResult, TrialSeeds, run_trial};
use crate::util::{InputFile, derive_seed};

pub mod batch;
pub mod compare;
pub mod cost;
pub mod stats;
pub mod sweep;

/// The built-in controllers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The paper's data-driven controller: a displacement drawn from the GP model's predictive
    /// distribution given the last four sensor samples (needs a model file).
    Gp,
    /// P-Moth, the programmed silkworm moth: surge on a hit, then zigzag, then loop until the
    /// next hit.
    Pmoth,
    /// Casting: upwind at an angle to the wind while in the plume, crosswind back once it is lost.
    Casting,
    /// The random walk, the floor every strategy must beat.
    Random,
}

impl ControllerKind {
    /// Every built-in controller, in the order tables and summaries list them.
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::Gp,
        ControllerKind::Pmoth,
        ControllerKind::Casting,
        ControllerKind::Random,
    ];

    /// The name used on the command line (`--controller`) and in every output file.
    pub fn as_str(&self) -> &'static str {
        match self {
            ControllerKind::Gp => "gp",
            ControllerKind::Pmoth => "pmoth",
            ControllerKind::Casting => "casting",
            ControllerKind::Random => "random",
        }
    }
}

impl FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ControllerKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                format!(
                    "unknown controller `{s}` (choose one of {})",
                    ControllerKind::ALL.map(|k| k.as_str()).join(", ")
                )
            })
    }
}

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
    /// The GP controller was asked for without a model file.
    #[error("the gp controller needs a model (--model FILE)")]
    ModelMissing,
    /// The model file could not be read, is invalid, or its fast variance could not be prepared.
    #[error(transparent)]
    Model(#[from] crate::gp::GpError),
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
}

/// The inputs of one experiment, as recorded beside its results.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Inputs {
    /// The arena TOML file.
    pub arena: InputFile,
    /// The robot's URDF file.
    pub robot_urdf: InputFile,
    /// The robot TOML beside the URDF (drive, sensor and calibration parameters).
    pub robot_toml: InputFile,
    /// The controller's name: a built-in [`ControllerKind::as_str`] or a custom name.
    pub controller: String,
    /// The GP model file (GP controller only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<InputFile>,
    /// Displacement scale as a decimal string (exact, comparable).
    pub displacement_scale: String,
}

/// Makes a fresh controller for each trial (shared by the batch's threads).
pub type ControllerFactory = Arc<dyn Fn() -> Box<dyn Controller> + Send + Sync>;

/// One configured experiment: everything a trial needs except its index.
pub struct Setup {
    /// The arena: geometry, plume, clocks and start poses.
    pub arena: Arena,
    /// The robot: footprint, wheels, motors, sensor and calibration.
    pub robot: Robot,
    /// The built-in controller (ignored when `custom` is set).
    pub controller: ControllerKind,
    /// The GP model (GP controller only), shared read-only by every trial.
    pub model: Option<Arc<GpModel>>,
    /// A user's controller (see [`Setup::custom`]); when set it replaces `controller`.
    pub custom: Option<ControllerFactory>,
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

impl Setup {
    /// Loads the files and fixes the scale (the robot file's unless `scale` overrides it).
    pub fn load(
        arena_path: &Path,
        robot_path: &Path,
        controller: ControllerKind,
        scale: Option<f64>,
    ) -> Result<Setup, SetupError> {
        Self::load_with_model(arena_path, robot_path, controller, None, scale)
    }

    /// As [`Setup::load`], with the GP model file for the GP controller.
    pub fn load_with_model(
        arena_path: &Path,
        robot_path: &Path,
        controller: ControllerKind,
        model_path: Option<&Path>,
        scale: Option<f64>,
    ) -> Result<Setup, SetupError> {
        if let (Some(m), false) = (model_path, controller == ControllerKind::Gp) {
            return Err(SetupError::ModelNotUsed {
                controller: controller.as_str(),
                path: m.to_path_buf(),
            });
        }
        let arena = Arena::load(arena_path)?;
        let (model, model_file) = match (controller, model_path) {
            (ControllerKind::Gp, None) => return Err(SetupError::ModelMissing),
            (ControllerKind::Gp, Some(path)) => {
                let mut model = GpModel::load(path)?;
                let per_tick = (arena.steps.control_s / arena.steps.sensor_s).round() as usize;
                if model.input_dim() != per_tick || model.input_dim() != GP_INPUTS {
                    return Err(SetupError::ModelInputs {
                        path: path.to_path_buf(),
                        found: model.input_dim(),
                        expected: per_tick,
                    });
                }
                // The fast variance path (exact within 1e-3), prepared once for all trials.
                model.prepare_fast_variance(1e-3, faer::Par::rayon(0))?;
                (Some(Arc::new(model)), Some(hash(path)?))
            }
            _ => (None, None),
        };
        let robot = Robot::load(robot_path)?;
        let displacement_scale = scale.unwrap_or(robot.params.displacement_scale);
        if !(displacement_scale.is_finite() && displacement_scale > 0.0) {
            return Err(SetupError::BadScale(displacement_scale));
        }
        let inputs = Inputs {
            arena: hash(arena_path)?,
            robot_urdf: hash(&robot.urdf_path)?,
            robot_toml: hash(&robot.params_path)?,
            controller: controller.as_str().to_string(),
            model: model_file,
            displacement_scale: format!("{displacement_scale}"),
        };
        Ok(Setup {
            arena,
            robot,
            controller,
            model,
            custom: None,
            displacement_scale,
            inputs,
        })
    }

    /// An experiment with your own controller: `factory` makes a fresh one per trial; `name`
    /// identifies it in every output (and so in `compare`). Batches, sweeps, comparisons and
    /// seeds work exactly as for the built-in controllers.
    pub fn custom(
        arena_path: &Path,
        robot_path: &Path,
        name: &str,
        scale: Option<f64>,
        factory: impl Fn() -> Box<dyn Controller> + Send + Sync + 'static,
    ) -> Result<Setup, SetupError> {
        let mut setup = Self::load(arena_path, robot_path, ControllerKind::Random, scale)?;
        setup.inputs.controller = name.to_string();
        setup.custom = Some(Arc::new(factory));
        Ok(setup)
    }

    /// A fresh controller for one trial.
    pub fn make_controller(&self) -> Box<dyn Controller> {
        if let Some(factory) = &self.custom {
            return factory();
        }
        match self.controller {
            ControllerKind::Gp => Box::new(GpController::new(
                self.model.clone().expect("a gp setup holds its model"),
            )),
            ControllerKind::Pmoth => Box::new(PMoth::default()),
            ControllerKind::Casting => Box::new(Casting::default()),
            ControllerKind::Random => Box::new(RandomWalk::default()),
        }
    }

    /// Runs trial `index` of the experiment with master seed `master`.
    pub fn run(&self, master: u64, index: u64, record: bool) -> Result<TrialRecord, TrialError> {
        let seeds = trial_seeds(master, index);
        let start_index = (index % self.arena.starts.len() as u64) as usize;
        let options = TrialOptions {
            start_index,
            displacement_scale: self.displacement_scale,
            record_trajectory: record,
        };
        let mut controller = self.make_controller();
        let result = run_trial(
            &self.arena,
            &self.robot,
            controller.as_mut(),
            seeds,
            &options,
        )?;
        Ok(TrialRecord {
            index,
            start_index,
            seeds,
            result,
        })
    }
}

/// Seeds of trial `index` under `master`: environment and controller streams derived from
/// (master, index) alone.
pub fn trial_seeds(master: u64, index: u64) -> TrialSeeds {
    TrialSeeds {
        environment: derive_seed(master, index, 0),
        controller: derive_seed(master, index, 1),
    }
}

/// One finished trial of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialRecord {
    /// The trial's index in the experiment (0, 1, 2, ...).
    pub index: u64,
    /// Which of the arena's `[[start]]` poses it began from (`index` modulo their count).
    pub start_index: usize,
    /// The seeds derived from (master seed, index) by [`trial_seeds`].
    pub seeds: TrialSeeds,
    /// Outcome and metrics of the trial.
    #[serde(flatten)]
    pub result: TrialResult,
}

impl TrialRecord {
    /// True when the robot reached the source (its centre within the arena's success radius,
    /// 250 mm in the shipped arenas) before the time limit.
    pub fn is_success(&self) -> bool {
        self.result.outcome == Outcome::Success
    }
}
