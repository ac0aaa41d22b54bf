//! The built-in controllers by name, and the factory that makes a fresh one for each trial.
use std::str::FromStr;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{Casting, Controller, GpController, PMoth, RandomWalk, Upwind};
use crate::gp::GpModel;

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
    /// The blind upwind drive, a control: straight upwind whatever the sensor reads. What it
    /// reaches is reached without the odour.
    Upwind,
}

impl ControllerKind {
    /// Every built-in controller, in the order tables and summaries list them.
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::Gp,
        ControllerKind::Pmoth,
        ControllerKind::Casting,
        ControllerKind::Random,
        ControllerKind::Upwind,
    ];

    /// The name used on the command line (`--controller`) and in every output file.
    pub fn as_str(&self) -> &'static str {
        match self {
            ControllerKind::Gp => "gp",
            ControllerKind::Pmoth => "pmoth",
            ControllerKind::Casting => "casting",
            ControllerKind::Random => "random",
            ControllerKind::Upwind => "upwind",
        }
    }

    /// True for the controllers that need a GP model file (only [`ControllerKind::Gp`]).
    pub fn uses_model(&self) -> bool {
        matches!(self, ControllerKind::Gp)
    }

    /// A fresh controller of this kind, for one trial. `model` is the GP controller's model
    /// (shared read-only by every trial); the other kinds ignore it.
    ///
    /// # Errors
    /// [`NoModel`] when the kind is [`ControllerKind::Gp`] and `model` is `None`.
    pub fn make(&self, model: Option<&Arc<GpModel>>) -> Result<Box<dyn Controller>, NoModel> {
        Ok(match self {
            ControllerKind::Gp => Box::new(GpController::new(model.ok_or(NoModel)?.clone())),
            ControllerKind::Pmoth => Box::new(PMoth::default()),
            ControllerKind::Casting => Box::new(Casting::default()),
            ControllerKind::Random => Box::new(RandomWalk::default()),
            ControllerKind::Upwind => Box::new(Upwind::default()),
        })
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ControllerKind {
    type Err = String;
    /// Parses a name of [`ControllerKind::as_str`]; the error lists the names.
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

/// The GP controller was asked for without its model (from [`ControllerKind::make`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the gp controller needs a model (--model FILE)")]
pub struct NoModel;
