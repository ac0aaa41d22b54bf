//! `cpt-arena dataset synth`, `cpt-arena dataset build` and `cpt-arena train`: thin glue over
//! [`crate::dataset`] and [`crate::gp`].
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::arena::Arena;
use crate::dataset::{self, BuildOptions, SynthOptions, pipeline::DEFAULT_MAX_ROWS};
use crate::gp::{FitOptions, GpModel, io};

/// The paper's training pipeline: synthetic moths in the wind tunnel, or real recordings.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// The step to run: `synth` or `build`.
    #[command(subcommand)]
    pub command: DatasetCommand,
}

/// The subcommands of `cpt-arena dataset`.
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Run synthetic moths in a wind tunnel; write recordings, training.csv and summary.json.
    Synth(SynthArgs),
    /// Build training.csv (appendices A and B) from recordings made elsewhere.
    Build(BuildArgs),
}

/// Flags of `cpt-arena dataset synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Wind-tunnel arena with a `[sensor_array]` table (arenas/tunnel-open.toml).
    #[arg(long)]
    pub arena: PathBuf,
    /// Output directory: recordings/*.csv (+ .json), training.csv, summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Moths [paper: 10].
    #[arg(long, default_value_t = 10)]
    pub moths: usize,
    /// Trials per moth [paper: 2].
    #[arg(long, default_value_t = 2)]
    pub trials_per_moth: usize,
    /// Master seed (moths, plumes, sensor noise, trial choice, row cap).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training rows kept at most (a seeded subsample beyond; the GP fit is O(N^3)).
    #[arg(long, default_value_t = DEFAULT_MAX_ROWS)]
    pub max_rows: usize,
}

/// Flags of `cpt-arena dataset build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Directory of recording CSVs (frame,t_s,x_m,y_m,heading_rad,s00..; see the README).
    #[arg(long)]
    pub recordings: PathBuf,
    /// The arena the recordings were made in (its `[sensor_array]` gives the sensor positions).
    #[arg(long)]
    pub arena: PathBuf,
    /// Training CSV to write (c0,c1,c2,c3,dx,dy).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the trial choice and of the row cap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training rows kept at most.
    #[arg(long, default_value_t = DEFAULT_MAX_ROWS)]
    pub max_rows: usize,
}

/// Train the controller's GP model from a training CSV.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Training CSV with header c0,c1,c2,c3,dx,dy (from `dataset synth` or `dataset build`).
    #[arg(long)]
    pub data: PathBuf,
    /// Model file to write (JSON, the `gp` module's format).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs a `dataset` subcommand and returns exit code 0.
///
/// `synth` checks the cost of `--moths` x `--trials-per-moth` trials and that `--out` can take
/// about 1 MiB per trial, flies the synthetic moths in the wind tunnel ([`dataset::synth`]) and
/// writes `recordings/*.csv` (+ `.json`), `training.csv` and `summary.json` into `--out`.
/// `build` reads every recording CSV of `--recordings`, lists them (frames, duration, success,
/// whether selected, rows given) and writes the training CSV `--out`
/// ([`dataset::build_training`]). Both print to standard output the moths' success rate (95 %
/// Wilson interval), their mean speed in mm/s and the training rows kept out of the rows of the
/// selected trials. An unreadable arena (or one without a `[sensor_array]`), refused work, an
/// unwritable output and a malformed recording are errors.
pub fn run(args: DatasetArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        DatasetCommand::Synth(a) => synth(a),
        DatasetCommand::Build(a) => build(a),
    }
}

fn print_rate(s: &dataset::SuccessRate, mean_speed_mps: f64) {
    println!(
        "moth success = {}/{} = {:.0} % (95 % Wilson {:.0}-{:.0} %), mean speed = {:.1} mm/s",
        s.successes,
        s.trials,
        100.0 * s.rate,
        100.0 * s.wilson_95.0,
        100.0 * s.wilson_95.1,
        1000.0 * mean_speed_mps
    );
}

fn synth(a: SynthArgs) -> anyhow::Result<ExitCode> {
    let arena = Arena::load(&a.arena)?;
    let opts = SynthOptions {
        moths: a.moths,
        trials_per_moth: a.trials_per_moth,
        seed: a.seed,
        build: BuildOptions {
            seed: a.seed,
            max_rows: a.max_rows,
            ..BuildOptions::default()
        },
        ..SynthOptions::default()
    };
    // Before any moth flies: the cost, then room for the recordings (about 1 MiB per trial, generously).
    let trials = (a.moths as u64).saturating_mul(a.trials_per_moth as u64);
    super::batch::check_work(&arena, trials, 1, &format!("{trials} moth trials"))?;
    crate::util::probe_output_dir(&a.out, trials.saturating_mul(1 << 20))?;
    let t0 = Instant::now();
    let s = dataset::synth(&arena, &a.arena, &a.out, &opts)
        .with_context(|| format!("dataset synth in {}", a.arena.display()))?;
    print_rate(&s.success, s.mean_speed_mps);
    println!(
        "rows = {} of {} from {} selected trials -> {}",
        s.rows_kept,
        s.rows_total,
        s.selected_trials.len(),
        a.out.join("training.csv").display()
    );
    println!("time = {:.1} s", t0.elapsed().as_secs_f64());
    Ok(ExitCode::SUCCESS)
}

fn build(a: BuildArgs) -> anyhow::Result<ExitCode> {
    let arena = Arena::load(&a.arena)?;
    let recs = dataset::read_recordings_dir(&a.recordings, &arena)?;
    let opts = BuildOptions {
        seed: a.seed,
        max_rows: a.max_rows,
        ..BuildOptions::default()
    };
    let b = dataset::build_training(&arena, &recs, &opts)?;
    crate::util::write_atomic(&a.out, dataset::rows::training_csv(&b.rows).as_bytes())
        .with_context(|| format!("writing {}", a.out.display()))?;
    // Every recording read, so that a stray or stale CSV in the directory is seen.
    println!(
        "{} recordings read from {}:",
        b.trials.len(),
        a.recordings.display()
    );
    println!("  recording                        frames  duration s  success  selected  rows");
    for t in &b.trials {
        println!(
            "  {:<31}  {:>6}  {:>10.1}  {:<7}  {:<8}  {:>4}",
            t.recording,
            t.frames,
            t.duration_s,
            if t.success { "yes" } else { "no" },
            if t.selected { "yes" } else { "no" },
            t.rows
        );
    }
    print_rate(&b.success, b.mean_speed_mps);
    println!(
        "rows = {} of {} from {} selected trials -> {}",
        b.rows.len(),
        b.rows_total,
        b.trials.iter().filter(|t| t.selected).count(),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The controller's model: scikit-learn's C*RBF+White, normalize_y, no restarts, fitted
/// sequentially so the file's bytes do not depend on the machine's core count.
pub fn train(a: TrainArgs) -> anyhow::Result<ExitCode> {
    let t0 = Instant::now();
    let (x, d, y) = io::read_training_csv(&a.data)?;
    let model = GpModel::fit(&x, d, &y, &FitOptions::default())
        .with_context(|| format!("fitting {}", a.data.display()))?;
    model.save(&a.out)?;
    let k = model.kernel();
    println!(
        "rows = {}, kernel = {:.4} * RBF({:?}) + White({:.4}), LML = {:.2}, time = {:.1} s -> {}",
        model.n_train(),
        k.constant,
        k.length_scales,
        k.noise_level,
        model.log_marginal_likelihood(),
        t0.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
