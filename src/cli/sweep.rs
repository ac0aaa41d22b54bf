//! `cpt-arena sweep`: one batch per point of a grid of displacement scales (and optionally one
//! file parameter), every point on the same seeds; `sweep.csv`, `sweep.svg`, and the best point.
use std::process::ExitCode;

use cpt_arena::experiment::sweep::{BEST_FILE, SweepError, SweepPlan, SweepSpec, mcnemar_between};

use cpt_arena::experiment::batch::Shard;

use super::batch::{interrupt_flag, interrupted_batch, warn};
use super::flags::{AgentKind, SweepArgs};
use super::progress::BatchBar;
use cpt_arena::trial::PointAgent;

/// Runs `cpt-arena sweep`: one batch of `--trials` per point, the points being every
/// `--scale` (or the robot file's scale) times every value of `--param`, all on master seed
/// `--seed`, in `--out/points/pNNN` ([`SweepPlan`]; finished points are reused).
///
/// Writes `--out/sweep.csv` (one row per point: scale, parameter and value, trials, successes,
/// rate, 95 % Wilson interval, median time to source in s) and `--out/sweep.svg` (the rate
/// against the scale, one line per parameter value; against the parameter when it is numeric
/// and at most one scale is swept), and prints the table and the best point to standard output.
/// With `--shard` it runs only that shard of every point and writes no table; `--merge DIR...`
/// merges the shards' points into `--out` first ([`SweepPlan::merge_shards`]), and the sweep
/// then finds every point finished.
/// Returns exit code 0, or 130 when Ctrl-C stopped it (the finished trials are kept and the
/// same command continues the sweep); a scale that is not a positive number, `--jobs` outside
/// 1 to 1024, unreadable inputs, refused work and a failed batch are errors.
pub fn run(args: SweepArgs) -> anyhow::Result<ExitCode> {
    let b = args.batch;
    let controller = super::controller_spec(args.controller, &args.external)?;
    let stop = interrupt_flag();
    // A task of a SLURM job array runs its shard even without --shard; a merge is the whole.
    let (shard, shard_from) = if args.merge.is_empty() {
        super::resolve_shard(args.shard)?
    } else {
        (Shard::WHOLE, None)
    };
    let plan = SweepPlan::new(SweepSpec {
        arena: args.arena,
        robot: b.setup.robot,
        agent: (args.agent.agent == AgentKind::Point).then(PointAgent::default),
        controller,
        model: b.setup.model,
        scales: args.scale,
        param: args.param,
        trials: b.trials,
        master_seed: b.seed,
        jobs: b.jobs,
        objective: args.objective,
        shard,
        shard_from,
    })?
    .with_interrupt(stop.clone());
    warn(plan.warning());
    if !args.merge.is_empty() {
        plan.merge_shards(&args.out, &args.merge)?;
    }
    let sweep = match plan.run(&args.out, &mut BatchBar::default(), &stop) {
        Ok(sweep) => sweep,
        Err(SweepError::Batch(e)) => {
            let what = format!("the sweep in {}", args.out.display());
            match interrupted_batch(&e, &what) {
                Some(code) => return Ok(code),
                None => return Err(e.into()),
            }
        }
        Err(e) => return Err(e.into()),
    };
    if shard != Shard::WHOLE {
        errln!(
            "shard {shard} of every point done in {}; when every shard is, run the same command with --merge DIR... (the shards' directories) and without --shard",
            args.out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }

    outln!(
        "point  {:<40} successes   rate    95 % CI        time to source   vs previous (McNemar)",
        "setting"
    )?;
    for (k, p) in sweep.points.iter().enumerate() {
        let s = &p.summary;
        let paired = k.checked_sub(1).map_or(String::new(), |j| {
            let (a, b, p_value) = mcnemar_between(&sweep.points[j], p);
            format!("{a} vs {b}, p = {p_value:.3}")
        });
        outln!(
            "{k:>5}  {:<40} {:>4}/{:<4}  {:>5.1} %  {:>5.1}-{:<5.1} %  {:<15}  {}",
            sweep.label(p),
            s.successes,
            s.n,
            100.0 * s.rate,
            100.0 * s.rate_ci95[0],
            100.0 * s.rate_ci95[1],
            s.time_to_source_s
                .as_ref()
                .map_or("-".into(), |q| format!("median {:.1} s", q.median)),
            paired
        )?;
    }
    outln!(
        "(vs previous: trials only the previous point solved vs only this one, on the same seeds; two-sided exact p)"
    )?;
    let Some(choice) = sweep.choose(args.objective) else {
        return Ok(ExitCode::SUCCESS);
    };
    let best = &sweep.points[choice.best];
    outln!(
        "best by {}: {} at {:.1} % ({:.1}-{:.1} %){}: {}",
        choice.objective.as_str(),
        sweep.label(best),
        100.0 * best.summary.rate,
        100.0 * best.summary.rate_ci95[0],
        100.0 * best.summary.rate_ci95[1],
        best.summary
            .time_to_source_s
            .as_ref()
            .map_or(String::new(), |q| format!(
                ", median time to source {:.1} s",
                q.median
            )),
        choice.why
    )?;
    if let Some(rank) = sweep.ranking()
        && let Some(next) = rank.next.map(|k| &sweep.points[k])
        && rank.intervals_overlap
    {
        outln!(
            "the best rate's interval overlaps the next best's ({}, {:.1} %): run more trials to separate them",
            sweep.label(next),
            100.0 * next.summary.rate
        )?;
    }
    outln!("apply: {}", plan.apply_line(&sweep, best))?;
    outln!(
        "Written: {}, {}, {}",
        args.out.join("sweep.csv").display(),
        args.out.join("sweep.svg").display(),
        args.out.join(BEST_FILE).display()
    )?;
    Ok(ExitCode::SUCCESS)
}
