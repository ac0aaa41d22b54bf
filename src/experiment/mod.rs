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
    Gp,
    Pmoth,
    Casting,
    Random,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 4] = [
        ControllerKind::Gp,
        ControllerKind::Pmoth,
        ControllerKind::Casting,
        ControllerKind::Random,
    ];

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
    #[error(transparent)]
    Arena(#[from] crate::arena::ArenaError),
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("the displacement scale must be a positive number, got {0}")]
    BadScale(f64),
    #[error("{}: a model is only used by the gp controller, not by {controller}", path.display())]
    ModelNotUsed {
        controller: &'static str,
        path: PathBuf,
    },
    #[error("the gp controller needs a model (--model FILE)")]
    ModelMissing,
    #[error(transparent)]
    Model(#[from] crate::gp::GpError),
    #[error(
        "{}: the model takes {found} inputs, but the robot gives its controller {expected} sensor samples per control period (steps.control_s / steps.sensor_s in the arena): it does not match the robot's sensor",
        path.display()
    )]
    ModelInputs {
        path: PathBuf,
        found: usize,
        expected: usize,
    },
}

/// The inputs of one experiment, as recorded beside its results.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Inputs {
    pub arena: InputFile,
    pub robot_urdf: InputFile,
    pub robot_toml: InputFile,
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
    pub arena: Arena,
    pub robot: Robot,
    pub controller: ControllerKind,
    /// The GP model (GP controller only), shared read-only by every trial.
    pub model: Option<Arc<GpModel>>,
    /// A user's controller (see [`Setup::custom`]); when set it replaces `controller`.
    pub custom: Option<ControllerFactory>,
    pub displacement_scale: f64,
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
    pub index: u64,
    pub start_index: usize,
    pub seeds: TrialSeeds,
    #[serde(flatten)]
    pub result: TrialResult,
}

impl TrialRecord {
    pub fn is_success(&self) -> bool {
        self.result.outcome == Outcome::Success
    }
}
