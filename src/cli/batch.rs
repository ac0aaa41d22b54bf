//! `cpt-arena batch`: many trials of one experiment, in parallel, resumable and shardable.
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::bail;
use clap::Args;

use crate::experiment::batch::{BatchError, BatchOptions, Experiment, Shard, Summary, run_batch};

use super::drive::ExperimentArgs;

/// The most trials one command accepts (a 300 s trial takes about 0.3 s of CPU).
pub const MAX_TRIALS: u64 = 10_000_000;

#[derive(Debug, Args)]
pub struct BatchArgs {
    #[command(flatten)]
    pub experiment: ExperimentArgs,
    /// Number of trials (indices 0 .. N-1).
    #[arg(long)]
    pub trials: u64,
    /// Master seed: trial i's seeds derive from (seed, i) alone.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only trials I, I+K, I+2K, ... (shards numbered from 0); merge them with `merge`.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue an interrupted batch in --out: keep its finished trials, run the rest.
    #[arg(long)]
    pub resume: bool,
}

/// A stop flag raised by Ctrl-C (installed once per process).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // If a handler cannot be installed, Ctrl-C kills the process: finished rows are on disk.
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "\ninterrupt: finishing the running trials and flushing (Ctrl-C again to quit now)"
            );
        });
        flag
    })
    .clone()
}

pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

pub fn check_trials(trials: u64) -> anyhow::Result<()> {
    if trials == 0 {
        bail!("--trials must be at least 1");
    }
    if trials > MAX_TRIALS {
        bail!(
            "--trials {trials} is more than {MAX_TRIALS}; at about 0.3 s of CPU per 300 s trial that is {:.0} CPU-hours: split it into several batches",
            trials as f64 * 0.3 / 3600.0
        );
    }
    Ok(())
}

/// Refuses absurd work and warns about long work, with the estimated cost, before it starts.
pub fn check_work(
    arena: &crate::arena::Arena,
    trials: u64,
    jobs: usize,
    what: &str,
) -> anyhow::Result<()> {
    match crate::experiment::cost::Work::trials(arena, trials, jobs).check(what) {
        Err(message) => bail!(message),
        Ok(Some(warning)) => eprintln!("{warning}"),
        Ok(None) => {}
    }
    Ok(())
}

pub fn print_summary(label: &str, s: &Summary) {
    let t = s.time_to_source_s.as_ref().map_or("-".to_string(), |q| {
        format!("{:.1} s [{:.1}, {:.1}]", q.median, q.q1, q.q3)
    });
    eprintln!(
        "{label}: {}/{} successes, rate {:.1} % (95 % CI {:.1}-{:.1} %), time to source {t}, sinuosity {}",
        s.successes,
        s.n,
        100.0 * s.rate,
        100.0 * s.rate_ci95[0],
        100.0 * s.rate_ci95[1],
        s.sinuosity_mean.map_or("-".into(), |m| format!(
            "{m:.2} +- {:.2}",
            s.sinuosity_sd.unwrap_or(0.0)
        ))
    );
}

pub fn run(args: BatchArgs) -> anyhow::Result<ExitCode> {
    check_trials(args.trials)?;
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    if jobs == 0 || jobs > 1024 {
        bail!("--jobs must be between 1 and 1024, got {jobs}");
    }
    let setup = args.experiment.setup()?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let experiment = Experiment::new(setup.inputs.clone(), args.seed, args.trials, shard);
    let n = experiment.indices().count() as u64;
    check_work(&setup.arena, n, jobs, &format!("{n} trials"))?;
    let stop = interrupt_flag();
    let options = BatchOptions {
        jobs,
        resume: args.resume,
        progress: true,
    };
    match run_batch(&setup, &experiment, &args.out, &options, &stop) {
        Ok(summary) => {
            print_summary(
                &format!("{} ({})", setup.inputs.controller, args.out.display()),
                &summary,
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e @ BatchError::Interrupted { .. }) => {
            eprintln!("{e}");
            // 128 + SIGINT, as shells report an interrupted command.
            Ok(ExitCode::from(130))
        }
        Err(e) => Err(e.into()),
    }
}
