//! `cpt-arena run`: one closed-loop trial, written as `trial.json`, `trajectory.csv` and
//! `trajectory.svg`.
use std::process::ExitCode;

use cpt_arena::experiment::run::run_one;

use super::flags::RunArgs;

/// Runs `cpt-arena run`: loads the experiment, checks that `--out` can take the files, runs
/// trial 0 of master seed `--seed` (from the arena's first start pose, as trial 0 of a batch)
/// with its trajectory, and writes into `--out`:
/// - `trial.json`: program and version, the inputs with their SHA-256, the master seed and the
///   trial record (index, start pose index, seeds, outcome, metrics);
/// - `trajectory.csv` (`t_s,x_m,y_m,heading_rad,volts,state`): one row per sensor sample;
/// - `trajectory.svg`: the path over the trial's mean plume.
///
/// Prints a one-line result to standard output. Returns exit code 0 whatever the trial's outcome;
/// unreadable inputs, a trial that cannot start and unwritable files are errors.
pub fn run(args: RunArgs) -> anyhow::Result<ExitCode> {
    let controller = super::controller_spec(args.controller, &args.external)?;
    let setup = super::load_setup(
        &args.arena,
        &controller,
        &args.setup,
        args.agent.agent,
        args.scale.scale,
    )?;
    let record = run_one(&setup, args.seed, &args.out)?;
    let r = &record.result;
    outln!(
        "{}: {} after {:.1} s, path {:.2} m, sinuosity {:.2} (1 = straight), final distance {:.3} m -> {}",
        setup.inputs.controller,
        r.outcome.as_str(),
        r.end_time_s,
        r.path_length_m,
        r.sinuosity,
        r.final_distance_m,
        args.out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}
