//! `cpt-arena tunnel`: the paper's simulation experiment (section 5, figures 11-13).
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use cpt_arena::experiment::DEFAULT_MODEL;

/// The wind tunnel the training draws are synthesised in (the paper's environment A).
const TRAINING_ARENA: &str = "arenas/tunnel-open.toml";
use cpt_arena::dataset::SynthOptions;
use cpt_arena::experiment::batch::{BatchProgress, Shard};
use cpt_arena::experiment::draws::{Draw, DrawsError, Spread, make_draws, run_tunnel_draws};
use cpt_arena::experiment::tunnel::{
    OdourMode, TunnelEnv, TunnelError, TunnelPlan, TunnelSpec, paper_figure,
};
use cpt_arena::trial::PointAgent;

use super::batch::{interrupt_flag, stopped_or_failed};
use super::flags::{PaceFlag, TunnelArgs, TunnelEnvFlag};
use super::progress::BatchBar;
use cpt_arena::controller::Pace;

/// Runs `cpt-arena tunnel`: every (environment, start, controller) cell of the paper's
/// simulation experiment as a batch of `--trials` in `--out/ENV/startK/CONTROLLER` (always
/// resuming), the agent sensing the `--odour`; prints the table of figures 12-13 (successes with
/// 95 % Wilson intervals, sinuosity, the paper's figure, Fisher's exact test and Student's
/// t-test of GP against each strategy) and writes `table.csv`, `summary.json` and `tunnel.svg`.
/// Returns 0, or 130 when Ctrl-C stopped it (the same command continues).
pub fn run(args: TunnelArgs) -> anyhow::Result<ExitCode> {
    let mut envs: Vec<TunnelEnv> = TunnelEnv::shipped()
        .into_iter()
        .filter(|e| match args.env {
            TunnelEnvFlag::Open => e.name == "open",
            TunnelEnvFlag::Obstacle => e.name == "obstacle",
            TunnelEnvFlag::Both => true,
        })
        .collect();
    for r in &args.records {
        let Some((name, file)) = r.split_once('=') else {
            bail!("--record {r:?}: expected ENV=FILE, for example open=array.csv");
        };
        let Some(env) = envs.iter_mut().find(|e| e.name == name) else {
            bail!("--record {r:?}: `{name}` is not an environment of this run (open, obstacle)");
        };
        if args.odour == OdourMode::Live {
            bail!(
                "--record {r:?}: a record is replayed (--odour replay or mean), not with --odour live"
            );
        }
        env.record = Some(PathBuf::from(file));
    }
    // A task of a SLURM job array runs its shard even without --shard; a merge, training
    // draws and a folder of models are whole experiments.
    let whole = !args.merge.is_empty() || args.training_draws.is_some() || args.models.is_some();
    let (shard, shard_from) = if args.shard.is_some() || !whole {
        super::resolve_shard(args.shard)?
    } else {
        (Shard::WHOLE, None)
    };
    let plan = TunnelPlan::new(TunnelSpec {
        envs,
        trials: args.trials,
        odour: args.odour,
        model: args.model.unwrap_or_else(|| PathBuf::from(DEFAULT_MODEL)),
        agent: PointAgent {
            pace: match args.pace {
                PaceFlag::MothSpeed => Pace::MothSpeed,
                PaceFlag::PerControlPeriod => Pace::PerControlPeriod,
            },
            ..PointAgent::default()
        },
        master_seed: args.seed,
        jobs: args.jobs,
        shard,
        shard_from,
        out: args.out.clone(),
    })?;
    if let Some(k) = args.training_draws {
        let (draws, what) = synthesised_draws(&args.out, plan.spec().master_seed, k, args.mirror)?;
        return run_draws(plan, draws, what, &args.out);
    }
    if let Some(dir) = &args.models {
        let spec = plan.spec().clone();
        let draws = cpt_arena::experiment::draws::draws_from_models(
            dir,
            &args.out.join("draws"),
            spec.master_seed,
        )?;
        let what = format!("models of {}", dir.display());
        return run_draws(plan, draws, &what, &args.out);
    }
    if !args.merge.is_empty() {
        if args.shard.is_some() {
            bail!("--merge writes the whole experiment: leave out --shard");
        }
        plan.merge_shards(&args.merge)?;
    }
    let stop = interrupt_flag();
    let mut bars = |label: &str| -> Box<dyn BatchProgress> { Box::new(BatchBar::labelled(label)) };
    let result = match plan.run(&mut bars, &stop) {
        Ok(result) => result,
        Err(e) => return stopped_or_failed(e, TunnelError::batch_error),
    };
    if shard != Shard::WHOLE {
        errln!(
            "shard {shard} of every cell done in {}; when every shard is, run the same command with --merge DIR... (the shards' directories) and without --shard",
            args.out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    outln!(
        "The paper's simulation experiment: {} trials per cell, odour {}, master seed {} ({})",
        result.trials,
        result.odour.as_str(),
        result.master_seed,
        args.out.display()
    )?;
    outln!()?;
    outln!(
        "env  start           controller  successes   rate     95 % CI        sinuosity      paper            GP vs: Fisher p  t (p)"
    )?;
    for c in &result.cells {
        let paper = c.paper.map_or("-".to_string(), |[k, n]| {
            format!("{k}/{n} = {:.0} %", 100.0 * k as f64 / n as f64)
        });
        let tests = c.against_gp.map_or(String::new(), |a| {
            let t = a
                .sinuosity_t
                .map_or("-".into(), |[t, p]| format!("{t:+.2} ({p:.3})"));
            format!("{:.4}  {t}", a.fisher_p)
        });
        outln!(
            "{}    ({:+.2}, {:+.2})  {:<10}  {:>4}/{:<4}  {:>5.1} %  {:>5.1}-{:<5.1} %  {:<13}  {:<15}  {}",
            c.env_letter,
            c.start_xy_m[0],
            c.start_xy_m[1],
            c.controller,
            c.successes,
            c.n,
            100.0 * c.rate,
            100.0 * c.rate_ci95[0],
            100.0 * c.rate_ci95[1],
            c.sinuosity
                .map_or("-".into(), |[m, sd]| format!("{m:.2} +- {sd:.2}")),
            paper,
            tests
        )?;
    }
    outln!("{}", super::batch::SINUOSITY)?;
    if let Some((k, n, lo, hi)) = paper_figure("moths") {
        outln!()?;
        outln!(
            "The paper's moths (environment A, start (0.50, 0)): {k}/{n} = {:.0} % ({:.0}-{:.0} %).",
            100.0 * k as f64 / n as f64,
            100.0 * lo,
            100.0 * hi
        )?;
    }
    outln!(
        "Table: {}, {}; figure: {}",
        args.out.join("table.csv").display(),
        args.out.join("summary.json").display(),
        args.out.join("tunnel.svg").display()
    )?;
    Ok(ExitCode::SUCCESS)
}

/// `tunnel --training-draws K`: K models from K synthetic training sets, every cell run with
/// each; prints the table over the draws and writes `table.csv`, `summary.json`, `tunnel.svg`.
/// `--training-draws K`: the K draws under `out/draws` (made, or found from an earlier run)
/// through the paper's pipeline in the training arena, and how the table names them.
pub(super) fn synthesised_draws(
    out: &std::path::Path,
    master_seed: u64,
    count: usize,
    mirror: bool,
) -> anyhow::Result<(Vec<cpt_arena::experiment::draws::Draw>, &'static str)> {
    let mut base = SynthOptions::default();
    base.build.mirror = mirror;
    let mut bar = BatchBar::labelled("training draws (dataset synth + train)");
    let draws = make_draws(
        std::path::Path::new(TRAINING_ARENA),
        &out.join("draws"),
        master_seed,
        count,
        &base,
        &mut bar,
    )?;
    let what = if mirror {
        "training draws (mirrored rows)"
    } else {
        "training draws (literal rows)"
    };
    Ok((draws, what))
}

fn run_draws(
    plan: TunnelPlan,
    draws: Vec<cpt_arena::experiment::draws::Draw>,
    what: &str,
    out: &std::path::Path,
) -> anyhow::Result<ExitCode> {
    let spec = plan.spec().clone();
    let stop = interrupt_flag();
    let mut bars = |label: &str| -> Box<dyn BatchProgress> { Box::new(BatchBar::labelled(label)) };
    let result = match run_tunnel_draws(&spec, draws, out, &mut bars, &stop) {
        Ok(result) => result,
        Err(DrawsError::Tunnel(e)) => return stopped_or_failed(e, TunnelError::batch_error),
        Err(e) => return Err(e.into()),
    };
    outln!(
        "The paper's simulation experiment over {} {}: {} trials per cell and draw, odour {}, master seed {} ({})",
        result.draws.len(),
        what,
        result.trials,
        result.odour.as_str(),
        result.master_seed,
        out.display()
    )?;
    outln!()?;
    print_draw_models(&result.draws)?;
    outln!()?;
    outln!(
        "env  start           controller  median  quartiles      range          pooled (95 % CI)        paper  in range  GP above both"
    )?;
    for c in &result.cells {
        outln!(
            "{}    ({:+.2}, {:+.2})  {:<10}  {}  {:<5}  {:<8}  {}",
            c.env_letter,
            c.start_xy_m[0],
            c.start_xy_m[1],
            c.controller,
            spread_columns(&c.spread),
            c.paper.map_or("-".into(), |[k, n]| format!(
                "{:.0} %",
                100.0 * k as f64 / n as f64
            )),
            c.paper_in_range
                .map_or("-", |b| if b { "yes" } else { "no" }),
            c.above_strategies_in.map_or("-".into(), |k| format!(
                "{k} of {}",
                c.spread.successes.len()
            )),
        )?;
    }
    outln!("(P-Moth and Casting do not use the model: they ran once, with draw 0.)")?;
    outln!(
        "Table: {}, {}; figure: {}",
        out.join("table.csv").display(),
        out.join("summary.json").display(),
        out.join("tunnel.svg").display()
    )?;
    Ok(ExitCode::SUCCESS)
}

/// Each draw's seed and its model's own statistics, one line each.
pub(super) fn print_draw_models(draws: &[Draw]) -> Result<(), super::output::StdoutError> {
    for d in draws {
        let e = &d.explains;
        let origin = d
            .meta
            .model_file
            .clone()
            .unwrap_or_else(|| format!("dataset synth --seed {}", d.meta.seed));
        outln!(
            "draw {} ({origin}): {}; LOO R^2 dx {:.3}, dy {:.3}; steady mean dy {:.1} % of sd(dx)",
            d.meta.index,
            e.kernel,
            e.loo_r2.outputs[0],
            e.loo_r2.outputs[1],
            100.0 * e.steady_drift.max_ratio
        )?;
    }
    Ok(())
}

/// The median, quartiles, range and pooled rate of a spread, as the draws' tables print them
/// (under "median  quartiles      range          pooled (95 % CI)").
pub(super) fn spread_columns(s: &Spread) -> String {
    let pct = |v: f64| format!("{:.0}", 100.0 * v);
    format!(
        "{:>4} %  {:>3}-{:<3} %      {:>3}-{:<3} %      {:>5.1} % ({:.1}-{:.1})",
        pct(s.rate_median),
        pct(s.rate_q1),
        pct(s.rate_q3),
        pct(s.rate_min),
        pct(s.rate_max),
        100.0 * s.pooled_rate,
        100.0 * s.pooled_ci95[0],
        100.0 * s.pooled_ci95[1]
    )
}
