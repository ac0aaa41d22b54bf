//! An experiment loaded again from the inputs it recorded, to re-simulate its trials (a trial is
//! a pure function of its inputs and seeds): every input file checked against its recorded
//! SHA-256 first, the recorded odour of a point agent fitted again as the tunnel fitted it.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::arena::Arena;
use crate::dataset::ArrayRecord;
use crate::dataset::interp::InterpOptions;
use crate::odour::{MeanField, ReplayField};
use crate::util::InputFile;

use super::{BodySpec, ControllerKind, Inputs, OdourInput, Setup, SetupError, SharedOdour};

/// Why an experiment cannot be loaded again to re-simulate its trials.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RebuildError {
    /// Its inputs cannot be run again (a custom controller, a realtime program, a bad record).
    #[error("cannot re-simulate: {0}")]
    Cannot(String),
    /// An input file changed since the experiment ran.
    #[error(
        "{path}: changed since the experiment ran (SHA-256 {now}, recorded {then}); a trial cannot be re-simulated from other inputs"
    )]
    InputChanged {
        /// The file as recorded.
        path: String,
        /// Its digest now.
        now: String,
        /// Its digest as recorded.
        then: String,
    },
    /// An input file could not be read.
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The experiment could not be loaded.
    #[error(transparent)]
    Setup(#[from] SetupError),
}

/// Loads the experiment that `inputs` record, from the same files, refusing any that changed.
///
/// # Errors
/// A custom controller (not re-simulated here), a realtime external program, an unloadable
/// input, an input whose SHA-256 changed.
pub fn rebuild_setup(inputs: &Inputs, odours: &mut OdourCache) -> Result<Setup, RebuildError> {
    // An external program in lockstep is run again, as the batch ran it.
    let controller = match (
        &inputs.external,
        inputs.controller.parse::<ControllerKind>(),
    ) {
        (Some(e), _) if e.pacing == "lockstep" => {
            let mut spec = crate::controller::external::ExternalSpec::new(e.program.clone());
            spec.fresh_process = e.fresh_process;
            crate::experiment::ControllerSpec::External(spec)
        }
        (Some(_), _) => {
            return Err(RebuildError::Cannot(
                "a realtime run of an external program cannot be run again the same".into(),
            ));
        }
        (None, Ok(kind)) => crate::experiment::ControllerSpec::Builtin(kind),
        (None, Err(_)) => {
            return Err(RebuildError::Cannot(format!(
                "the controller `{}` is not a built-in one",
                inputs.controller
            )));
        }
    };
    let odour_record = inputs.odour.as_ref().map(|o| &o.record);
    for file in [
        Some(&inputs.arena),
        inputs.robot_urdf.as_ref(),
        inputs.robot_toml.as_ref(),
    ]
    .into_iter()
    .chain([inputs.model.as_ref(), odour_record])
    .flatten()
    {
        check_unchanged(file)?;
    }
    let scale: f64 = inputs.displacement_scale.parse().map_err(|_| {
        RebuildError::Cannot(format!(
            "displacement scale `{}` is not a number",
            inputs.displacement_scale
        ))
    })?;
    let body = match (&inputs.agent, &inputs.robot_urdf) {
        (Some(agent), _) => BodySpec::Point(agent.clone()),
        (None, Some(urdf)) => BodySpec::Robot(Path::new(&urdf.path)),
        (None, None) => return Err(RebuildError::Cannot("the inputs name no body".into())),
    };
    let model = inputs.model.as_ref().map(|m| PathBuf::from(&m.path));
    let mut setup = Setup::builder(Path::new(&inputs.arena.path))
        .body(body)
        .controller_spec(&controller)
        .model(model.as_deref())
        .scale(Some(scale))
        .build()?;
    if let Some(start) = inputs.start_index {
        setup = setup.with_start(start)?;
    }
    if let Some(odour) = &inputs.odour {
        let field = odours.field(&setup.arena, odour)?;
        setup = setup.with_odour(field, odour.clone())?;
    }
    if setup.inputs != *inputs {
        return Err(RebuildError::Cannot(
            "the inputs loaded again differ from the recorded ones".into(),
        ));
    }
    Ok(setup)
}

/// The fields of recorded odours fitted so far, by record and mode: the batches of one directory
/// that sense the same record share one fit. Owned by the caller (one per view, say), so no state
/// outlives it.
#[derive(Default)]
pub struct OdourCache {
    fitted: Vec<(String, String, SharedOdour)>,
}

impl OdourCache {
    /// An empty cache.
    pub fn new() -> OdourCache {
        OdourCache::default()
    }

    /// The field a point agent sensed: the tunnel's array record, replayed or as its mean, as
    /// `cpt-arena tunnel` made it (appendix A interpolation with the default options). Fitted
    /// once per record and mode.
    pub fn field(
        &mut self,
        arena: &Arena,
        odour: &OdourInput,
    ) -> Result<SharedOdour, RebuildError> {
        let key = (odour.record.sha256.clone(), odour.mode.clone());
        if let Some((_, _, field)) = self
            .fitted
            .iter()
            .find(|(s, m, _)| (s, m) == (&key.0, &key.1))
        {
            return Ok(field.clone());
        }
        let rebuild = |e: crate::dataset::DatasetError| RebuildError::Cannot(e.to_string());
        let array = arena
            .sensor_array
            .as_ref()
            .ok_or_else(|| {
                RebuildError::Cannot(format!(
                    "{}: a recorded odour, but the arena has no [sensor_array]",
                    arena.name
                ))
            })?
            .with_wall_rows([arena.field.y_min_m, arena.field.y_max_m]);
        let record = ArrayRecord::read_csv(Path::new(&odour.record.path), array.len(), &arena.name)
            .map_err(rebuild)?;
        let positions = array.positions();
        let opts = InterpOptions::default();
        let field: SharedOdour = match odour.mode.as_str() {
            "replay" => Arc::new(ReplayField::fit(&positions, &record, &opts).map_err(rebuild)?),
            "mean" => Arc::new(MeanField::of(&positions, &record, &opts).map_err(rebuild)?),
            other => {
                return Err(RebuildError::Cannot(format!(
                    "odour mode `{other}` is neither replay nor mean"
                )));
            }
        };
        self.fitted.push((key.0, key.1, field.clone()));
        Ok(field)
    }
}

fn check_unchanged(file: &InputFile) -> Result<(), RebuildError> {
    let now = InputFile::hash(Path::new(&file.path)).map_err(|cause| RebuildError::Io {
        path: PathBuf::from(&file.path),
        cause,
    })?;
    if now.sha256 != file.sha256 {
        return Err(RebuildError::InputChanged {
            path: file.path.clone(),
            now: now.sha256,
            then: file.sha256.clone(),
        });
    }
    Ok(())
}
