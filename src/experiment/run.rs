//! One trial on its own, as `cpt-arena run` gives it: trial 0 of a master seed (as trial 0 of a
//! batch), with its trajectory, written as `trial.json`, `trajectory.csv` and `trajectory.svg`.
use std::path::Path;

use super::plume_map::mean_plume_under_paths;
use super::{Setup, TrialFile, TrialRun};
use crate::report::trajectory::{trajectory_csv, trajectory_figure, trial_path_to_end};
use crate::trial::TrialError;
use crate::util::{OutputDirError, WriteError, write_result};

/// Why a single trial could not be run and written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The output directory cannot take the files.
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// The trial could not start.
    #[error(transparent)]
    Trial(#[from] TrialError),
    /// An output file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Refuses a `dir` whose `trial.json` is of another run (other inputs or master seed): the same
/// run may be written again, another is never replaced.
fn refuse_other_run(dir: &Path, setup: &Setup, master: u64) -> Result<(), RunError> {
    let path = dir.join("trial.json");
    let Ok(text) = crate::util::read_input(&path) else {
        return Ok(());
    };
    let existing: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let inputs = serde_json::to_value(&setup.inputs).expect("serialisable");
    if existing.get("inputs") == Some(&inputs)
        && existing.get("master_seed").and_then(|v| v.as_u64()) == Some(master)
    {
        return Ok(());
    }
    Err(crate::util::OutputDirError {
        what: "directory",
        dir: dir.to_path_buf(),
        problem: "holds another run (trial.json of other inputs or another --seed); it is left untouched: choose another --out".into(),
    }
    .into())
}

/// Runs trial 0 of `setup` under master seed `master` (from the arena's first start pose, as
/// trial 0 of a batch) with its trajectory, after checking that `dir` can take the files, and
/// writes into `dir`:
/// - `trial.json` ([`TrialFile`]): program and version, the inputs with their SHA-256, the
///   master seed and the trial's record and poses;
/// - `trajectory.csv` ([`trajectory_csv`]): one row per sensor sample;
/// - `trajectory.svg`: the path over the trial's mean plume ([`trajectory_figure`] over [`mean_plume_under_paths`]);
/// - `replay.json` ([`super::replay::Replay`]): what `cpt-arena view` replays.
///
/// # Errors
/// An unwritable `dir`, a trial that cannot start, and a file that cannot be written.
pub fn run_one(setup: &Setup, master: u64, dir: &Path) -> Result<TrialRun, RunError> {
    // Before the trial: the directory takes files (trajectory CSV + SVG: a few MiB at most).
    crate::util::refuse_other_results(dir, "trial.json")?;
    refuse_other_run(dir, setup, master)?;
    crate::util::probe_output_dir(dir, 4 << 20)?;
    let (run, replay) = super::replay::record_trial(setup, master, 0)?;
    let file = TrialFile {
        inputs: &setup.inputs,
        master_seed: master,
        run: &run,
    };
    let mut json = serde_json::to_string_pretty(&file).expect("serialisable");
    json.push('\n');
    write_result(&dir.join("trial.json"), json.as_bytes())?;
    write_result(
        &dir.join("trajectory.csv"),
        &trajectory_csv(&run.result.trajectory),
    )?;
    let r = &run.result;
    let name = &setup.inputs.controller;
    let (grid, mean) = mean_plume_under_paths(&setup.arena, run.record.seeds.environment);
    let svg = trajectory_figure(
        &setup.arena,
        (&grid, &mean),
        &[trial_path_to_end(name.clone(), r)],
        &format!(
            "{name} in {}: {} after {:.1} s (trial {}, seed {})",
            setup.arena.name,
            r.outcome.as_str(),
            r.end_time_s,
            run.record.index,
            run.record.seeds.environment
        ),
    );
    write_result(&dir.join("trajectory.svg"), svg.as_bytes())?;
    write_result(
        &dir.join(super::replay::REPLAY_FILE),
        super::replay::replay_json(&replay).as_bytes(),
    )?;
    Ok(run)
}
