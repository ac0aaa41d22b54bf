//! `cpt-arena rehearse`: the paper's real-robot experiment on the shipped defaults [paper 6.2]:
//! GP, P-Moth and Casting on the same seeds, beside the paper's own results (GP 60 %, P-Moth
//! 40 %, 20 trials each), with intervals, the test between GP and P-Moth, and a figure.
use std::process::ExitCode;

use cpt_arena::experiment::reference::Reference;
use cpt_arena::experiment::rehearse::{
    CONTROLS, NO_ODOUR_CONTROL, RehearsalError, RehearsalPlan, RehearsalSpec, RehearsedResult,
    Role, UPWIND_CONTROL,
};

use super::batch::{interrupt_flag, sinuosity, stopped_or_failed, warn};
use super::flags::RehearseArgs;
use super::progress::BatchBar;

/// Runs `cpt-arena rehearse`: loads the arena and robot for GP (with `--model` or the shipped
/// model), P-Moth and Casting, checks the cost and that `--out` can take the rows, then runs one
/// batch of `--trials` per controller in `--out/gp`, `--out/pmoth` and `--out/casting` on the
/// same seeds (always resuming, so finished batches are reused) ([`RehearsalPlan`]).
///
/// Prints to standard output each controller's success rate and 95 % Wilson interval beside the
/// paper's real-robot result, its sinuosity and median time to source, and McNemar's exact
/// one-sided test of GP against P-Moth; writes `--out/rehearsal.svg` (the success bars beside
/// trial 0 of each controller over the mean plume). Returns exit code 0, or 130 when Ctrl-C
/// stopped it (the finished trials are kept and the same command continues); `--jobs` outside
/// 1 to 1024, unreadable inputs, refused work, a failed batch and an unwritable figure are
/// errors.
pub fn run(args: RehearseArgs) -> anyhow::Result<ExitCode> {
    let b = &args.batch;
    let external = super::external_program(&args.external)?;
    let stop = interrupt_flag();
    let spec = RehearsalSpec {
        arena: args.arena.clone(),
        robot: b.setup.robot.clone(),
        model: b.setup.model.clone(),
        scale: args.scale.scale,
        trials: b.trials,
        master_seed: b.seed,
        jobs: b.jobs,
        out: args.out.clone(),
        external,
        controls: args.controls && args.training_draws.is_none() && args.models.is_none(),
        reference: args.reference.clone(),
    };
    if let Some(k) = args.training_draws {
        let (draws, what) =
            super::tunnel::synthesised_draws(&spec.out, spec.master_seed, k, args.mirror)?;
        return run_draws(spec, draws, what, stop);
    }
    if let Some(dir) = &args.models {
        let draws = cpt_arena::experiment::draws::draws_from_models(
            dir,
            &spec.out.join("draws"),
            spec.master_seed,
        )?;
        let what = format!("models of {}", dir.display());
        return run_draws(spec, draws, &what, stop);
    }
    let plan = RehearsalPlan::new(spec)?.with_interrupt(stop.clone());
    warn(plan.warning());
    warn(plan.scale_note());
    let rehearsal = match plan.run(&mut BatchBar::default(), &stop) {
        Ok(rehearsal) => rehearsal,
        // "interrupted after ... trials of the gp batch in DIR; ..."
        Err(e) => return stopped_or_failed(e, RehearsalError::batch_error),
    };
    outln!(
        "Rehearsal: {} ({}), {} trials per controller, master seed {}, scale {}",
        rehearsal.arena_name,
        args.arena.display(),
        b.trials,
        b.seed,
        rehearsal.displacement_scale
    )?;
    let papers = rehearsal.reference.as_ref() == Some(&Reference::paper());
    match (&rehearsal.reference, &args.reference) {
        (Some(r), Some(file)) => outln!("Reference: {} ({}).", r.name, file.display())?,
        (Some(_), None) => outln!(
            "Reference: the paper's real robot [paper 6.2, figure 15a], the default in the paper's arena; give your own real trials with --reference FILE."
        )?,
        (None, _) => outln!(
            "Reference: none (this is not the paper's arena, and no --reference FILE of your real trials was given; docs/FORMATS.md, \"Reference\")."
        )?,
    }
    outln!()?;
    outln!(
        "controller   simulated          95 % CI        reference (real)        in CI  sinuosity    time to source"
    )?;
    for r in &rehearsal.results {
        if r.role == Role::Control && r.controller == CONTROLS[0] {
            outln!("controls (no plume tracing; the same seeds):")?;
        }
        let s = &r.summary;
        let real = rehearsal
            .reference
            .as_ref()
            .and_then(|x| x.entry(r.controller));
        let paper =
            r.reference
                .map_or(not_run(r, rehearsal.reference.is_some()).to_string(), |p| {
                    format!(
                        "{}/{} = {:.0} % ({:.0}-{:.0} %)",
                        p.successes,
                        p.trials,
                        100.0 * p.rate,
                        100.0 * p.rate_ci95[0],
                        100.0 * p.rate_ci95[1]
                    )
                });
        let inside = match r.reference_inside() {
            Some(true) => "yes",
            Some(false) => "NO",
            None => "-",
        };
        outln!(
            "{:<11}  {:>3}/{:<3} = {:>5.1} %  {:>5.1}-{:<5.1} %   {:<22}  {:<5}  {:<11}  {}{}",
            r.controller,
            s.successes,
            s.n,
            100.0 * s.rate,
            100.0 * s.rate_ci95[0],
            100.0 * s.rate_ci95[1],
            paper,
            inside,
            sinuosity(s),
            s.time_to_source_s
                .as_ref()
                .map_or("-".into(), |q| format!("median {:.1} s", q.median)),
            real.and_then(|e| e.median_time_s())
                .map_or(String::new(), |t| format!(" (real {t:.1} s)"))
        )?;
    }
    outln!("{}", super::batch::SINUOSITY)?;
    let mut warned = false;
    for r in &rehearsal.results {
        if let (Some(false), Some(p), Some(reference)) =
            (r.reference_inside(), r.reference, &rehearsal.reference)
        {
            warned = true;
            let s = &r.summary;
            warn(Some(&format!(
                "warning: the real {} rate of {}, {:.0} %, lies outside the simulated 95 % interval ({:.1}-{:.1} %): here the rehearsal does not predict the real robot",
                r.controller,
                reference.name,
                100.0 * p.rate,
                100.0 * s.rate_ci95[0],
                100.0 * s.rate_ci95[1]
            )));
        }
    }
    if warned {
        warn(Some(
            "note: docs/FIDELITY.md, \"What the simulator does not reproduce\", gives the measured reasons; P-Moth's rate depends steeply on the sensor's noise (the robot TOML's [sensor] noise_v): measure your robot's in clean air (README, \"Guide: rehearse your own robot\", step 2)",
        ));
    }
    print_controls(&rehearsal)?;
    let c = &rehearsal.gp_vs_pmoth;
    outln!()?;
    outln!(
        "GP vs P-Moth on the same seeds: McNemar's exact test of \"P-Moth succeeds less often than GP\", one-sided p = {:.3} ({} trials solved by GP only, {} by P-Moth only).",
        c.p_value,
        c.discordant.map_or(0, |d| d[0]),
        c.discordant.map_or(0, |d| d[1])
    )?;
    if papers {
        outln!(
            "The paper (real robot): GP 12/20 against P-Moth 8/20, Fisher's exact test, not significant at 20 trials."
        )?;
    }
    outln!("Figure: {}", rehearsal.figure.display())?;
    Ok(ExitCode::SUCCESS)
}

/// The reference column of a row the reference did not run (or of every row without one).
fn not_run(r: &RehearsedResult, has_reference: bool) -> &'static str {
    match (r.role, r.controller) {
        (Role::Control, UPWIND_CONTROL) => "control: odour ignored",
        (Role::Control, _) => "control: source off",
        _ if has_reference => "not in the reference",
        _ => "-",
    }
}

/// What the controls say: how much of the GP's rate the odour earns (McNemar on the same
/// seeds), and which contenders do not beat a blind upwind drive.
fn print_controls(rehearsal: &cpt_arena::experiment::rehearse::Rehearsal) -> anyhow::Result<()> {
    let find = |name: &str| rehearsal.results.iter().find(|r| r.controller == name);
    let pct = |x: f64| 100.0 * x;
    if let Some(c) = &rehearsal.odour_earns {
        outln!()?;
        outln!(
            "What the odour earns: GP {:.1} % with odour, {:.1} % with the source off ({:+.1} points); McNemar's exact test of \"the GP succeeds less often without odour\", one-sided p = {:.3} ({} trials solved only with odour, {} only without).",
            pct(c.base.rate),
            pct(c.candidate.rate),
            pct(c.base.rate - c.candidate.rate),
            c.p_value,
            c.discordant.map_or(0, |d| d[0]),
            c.discordant.map_or(0, |d| d[1])
        )?;
    }
    let Some(upwind) = find(UPWIND_CONTROL) else {
        return Ok(());
    };
    let u = &upwind.summary;
    outln!(
        "A blind upwind drive reaches the source in {}/{} = {:.1} % ({:.1}-{:.1} %).",
        u.successes,
        u.n,
        pct(u.rate),
        pct(u.rate_ci95[0]),
        pct(u.rate_ci95[1])
    )?;
    let not_beaten: Vec<&str> = rehearsal
        .results
        .iter()
        .filter(|r| {
            u.successes > 0 && r.role == Role::Contender && r.summary.rate_ci95[0] <= u.rate
        })
        .map(|r| r.controller)
        .collect();
    if !not_beaten.is_empty() {
        super::batch::warn(Some(&format!(
            "note: {} {} not clearly ahead of the blind upwind drive (the drive's rate lies inside or above {} 95 % interval): from this start a rate alone does not show plume tracing; compare with `{}` and try a start off the wind axis",
            not_beaten.join(", "),
            if not_beaten.len() == 1 { "is" } else { "are" },
            if not_beaten.len() == 1 {
                "its"
            } else {
                "their"
            },
            NO_ODOUR_CONTROL
        )));
    }
    Ok(())
}

/// `rehearse --training-draws K`: the rehearsal with each of K models from K synthetic training
/// sets; prints every controller's spread over the draws and writes `table.csv`, `summary.json`.
fn run_draws(
    spec: RehearsalSpec,
    draws: Vec<cpt_arena::experiment::draws::Draw>,
    what: &str,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<ExitCode> {
    use cpt_arena::experiment::draws::{RehearsalDrawsError, run_rehearsal_draws};
    let out = spec.out.clone();
    let (result, rehearsals) =
        match run_rehearsal_draws(&spec, draws, &out, stop, &mut BatchBar::default()) {
            Ok(r) => r,
            Err(RehearsalDrawsError::Rehearsal(e)) => {
                return stopped_or_failed(e, RehearsalError::batch_error);
            }
            Err(e) => return Err(e.into()),
        };
    let name = rehearsals.first().map_or("", |r| r.arena_name.as_str());
    outln!(
        "Rehearsal over {} {}: {}, {} trials per controller and draw, master seed {}",
        result.draws.len(),
        what,
        name,
        result.trials,
        result.master_seed
    )?;
    outln!()?;
    super::tunnel::print_draw_models(&result.draws)?;
    outln!()?;
    outln!(
        "controller  median  quartiles      range          pooled (95 % CI)        paper  in range  per draw"
    )?;
    for c in &result.controllers {
        outln!(
            "{:<10}  {}  {:<5}  {:<8}  {}",
            c.controller,
            super::tunnel::spread_columns(&c.spread),
            c.paper_rate
                .map_or("-".into(), |p| format!("{:.0} %", 100.0 * p)),
            c.paper_in_range
                .map_or("-", |b| if b { "yes" } else { "no" }),
            c.spread
                .successes
                .iter()
                .zip(&c.spread.trials)
                .map(|(k, n)| format!("{k}/{n}"))
                .collect::<Vec<_>>()
                .join(" ")
        )?;
    }
    outln!(
        "Table: {}, {}; figure (one dot per draw): {}; each draw's rehearsal (batches and rehearsal.svg): {}",
        out.join("table.csv").display(),
        out.join("summary.json").display(),
        out.join("rehearsal.svg").display(),
        out.join("draws/drawK/rehearsal").display()
    )?;
    Ok(ExitCode::SUCCESS)
}
