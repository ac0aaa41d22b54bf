//! `cpt-arena dataset synth`, `cpt-arena dataset build` and `cpt-arena train`: thin glue over
//! [`cpt_arena::dataset`] and [`cpt_arena::gp`].
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use cpt_arena::arena::Arena;
use cpt_arena::dataset::{self, BuildOptions, SynthOptions};
use cpt_arena::experiment::limits::check_work;
use cpt_arena::gp::{FitOptions, GpModel, io};

use super::flags::{BuildArgs, DatasetArgs, DatasetCommand, SynthArgs, TrainArgs};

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

fn print_rate(
    s: &dataset::SuccessRate,
    mean_speed_mps: f64,
) -> Result<(), super::output::StdoutError> {
    outln!(
        "moth success = {}/{} = {:.0} % (95 % Wilson {:.0}-{:.0} %), mean speed = {:.1} mm/s",
        s.successes,
        s.trials,
        100.0 * s.rate,
        100.0 * s.wilson_95.0,
        100.0 * s.wilson_95.1,
        1000.0 * mean_speed_mps
    )
}

/// The model's statistics: leave-one-out R^2 and its mean dy at steady inputs.
fn print_explains(e: &dataset::OdourExplains) -> Result<(), super::output::StdoutError> {
    outln!(
        "odour explains: signal fraction {:.3}; {} R^2 dx {:.3}, dy {:.3}, both {:.3}",
        e.signal_fraction,
        if e.loo_block == 2 {
            "leave-pair-out"
        } else {
            "leave-one-out"
        },
        e.loo_r2.outputs[0],
        e.loo_r2.outputs[1],
        e.loo_r2.total
    )?;
    let d = &e.steady_drift;
    let worst = d
        .mean_dy_m
        .iter()
        .zip(&d.inputs_v)
        .max_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
    if let Some((dy, c)) = worst {
        outln!(
            "side: largest mean dy at {} steady inputs {:+.3} mm per 0.2 s (at {:.3} V) = {:.1} % of sd(dx) {:.2} mm",
            d.inputs_v.len(),
            1000.0 * dy,
            c,
            100.0 * d.max_ratio,
            1000.0 * d.sd_dx_m
        )?;
    }
    Ok(())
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
            mirror: a.mirror,
            ..BuildOptions::default()
        },
        ..SynthOptions::default()
    };
    // Before any moth flies: the cost, then room for the recordings (about 1 MiB per trial, generously).
    let trials = (a.moths as u64).saturating_mul(a.trials_per_moth as u64);
    if let Some(warning) = check_work(&arena, trials, 1, &format!("{trials} moth trials"))? {
        errln!("{warning}");
    }
    cpt_arena::util::probe_output_dir(&a.out, trials.saturating_mul(1 << 20))?;
    let t0 = Instant::now();
    let s = dataset::synth(&arena, &a.arena, &a.out, &opts)
        .with_context(|| format!("dataset synth in {}", a.arena.display()))?;
    print_rate(&s.success, s.mean_speed_mps)?;
    outln!(
        "rows = {} of {} from {} selected trials -> {}",
        s.rows_kept,
        s.rows_total,
        s.selected_trials.len(),
        a.out.join("training.csv").display()
    )?;
    print_explains(&s.odour_explains)?;
    outln!("time = {:.1} s", t0.elapsed().as_secs_f64())?;
    Ok(ExitCode::SUCCESS)
}

fn build(a: BuildArgs) -> anyhow::Result<ExitCode> {
    let arena = Arena::load(&a.arena)?;
    cpt_arena::util::probe_output_file(&a.out, 16 << 20)?;
    let recs = dataset::read_recordings_dir(&a.recordings, &arena)?;
    let opts = BuildOptions {
        seed: a.seed,
        max_rows: a.max_rows,
        mirror: a.mirror,
        ..BuildOptions::default()
    };
    let b = dataset::build_training(&arena, &recs, &opts)
        .with_context(|| format!("the recordings in {}", a.recordings.display()))?;
    cpt_arena::util::write_atomic(&a.out, dataset::rows::training_csv(&b.rows).as_bytes())
        .with_context(|| format!("writing {}", a.out.display()))?;
    // Every recording read, so that a stray or stale CSV in the directory is seen.
    outln!(
        "{} recordings read from {}:",
        b.trials.len(),
        a.recordings.display()
    )?;
    outln!("  recording                        frames  duration s  success  selected  rows")?;
    for t in &b.trials {
        outln!(
            "  {:<31}  {:>6}  {:>10.1}  {:<7}  {:<8}  {:>4}",
            t.recording,
            t.frames,
            t.duration_s,
            if t.success { "yes" } else { "no" },
            if t.selected { "yes" } else { "no" },
            t.rows
        )?;
    }
    print_rate(&b.success, b.mean_speed_mps)?;
    outln!(
        "rows = {} of {} from {} selected trials -> {}",
        b.rows.len(),
        b.rows_total,
        b.trials.iter().filter(|t| t.selected).count(),
        a.out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}

/// The controller's model: scikit-learn's C*RBF+White, normalize_y, no restarts, fitted
/// sequentially so the file's bytes do not depend on the machine's core count.
pub fn train(a: TrainArgs) -> anyhow::Result<ExitCode> {
    if let Some(k) = a.bootstrap {
        return bootstrap(&a, k);
    }
    let t0 = Instant::now();
    let data = a
        .data
        .clone()
        .context("--data is required without --bootstrap")?;
    let (mut x, d, mut y) = io::read_training_csv(&data)?;
    cpt_arena::util::probe_output_file(&a.out, super::gp::MODEL_BYTES_ESTIMATE)?;
    let paired = |x: &[f64], y: &[f64]| {
        d == 4 && dataset::rows::are_mirror_pairs(&dataset::rows::rows_of(x, y))
    };
    if a.mirror {
        if paired(&x, &y) {
            anyhow::bail!(
                "{}: its rows are already pairs of a row and its mirror image (dataset synth or build with --mirror); train it without --mirror",
                data.display()
            );
        }
        (x, y) = mirrored(&x, d, &y);
    }
    let model = GpModel::fit(&x, d, &y, &FitOptions::default())
        .with_context(|| format!("fitting {}", data.display()))?;
    model.save(&a.out)?;
    let k = model.kernel();
    outln!(
        "rows = {}, kernel = {:.4} * RBF({:?}) + White({:.4}), LML = {:.2}, time = {:.1} s -> {}",
        model.n_train(),
        k.constant,
        k.length_scales,
        k.noise_level,
        model.log_marginal_likelihood(),
        t0.elapsed().as_secs_f64(),
        a.out.display()
    )?;
    if d == 4 {
        let explains = dataset::OdourExplains::of_model(&model, paired(&x, &y))?;
        print_explains(&explains)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Each row (inputs `x`, `d` per row; outputs `y`, two per row) followed by its mirror image.
fn mirrored(x: &[f64], d: usize, y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let xm = x.chunks_exact(d).flat_map(|r| [r, r]).flatten().copied();
    let ym = y.chunks_exact(2).flat_map(|o| [o[0], o[1], o[0], -o[1]]);
    (xm.collect(), ym.collect())
}

/// `train --bootstrap K --recordings DIR --out DIR`: K resamples of the recorded trials (with
/// replacement, [`dataset::bootstrap_recordings`]), each through `dataset build` (mirrored as
/// by default) and `train`, written as `DIR/modelKK.json`; prints each model's statistics.
fn bootstrap(a: &TrainArgs, count: usize) -> anyhow::Result<ExitCode> {
    if count == 0 || count > cpt_arena::experiment::draws::MAX_DRAWS {
        anyhow::bail!(
            "--bootstrap {count}: choose 1 to {}",
            cpt_arena::experiment::draws::MAX_DRAWS
        );
    }
    let recordings = a
        .recordings
        .as_ref()
        .context("--bootstrap needs --recordings DIR")?;
    let arena = Arena::load(&a.arena)?;
    let recs = dataset::read_recordings_dir(recordings, &arena)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    if a.mirror {
        anyhow::bail!("--bootstrap builds mirrored rows already; leave out --mirror");
    }
    outln!(
        "{count} bootstrap resamples of the {} recordings in {} (seed {}):",
        recs.len(),
        recordings.display(),
        a.seed
    )?;
    for k in 0..count {
        let sample = dataset::bootstrap_recordings(&recs, a.seed, k);
        let opts = BuildOptions {
            seed: cpt_arena::seeds::derive_seed(
                a.seed,
                k as u64,
                cpt_arena::seeds::PURPOSE_BOOTSTRAP,
            ),
            max_rows: a.max_rows,
            ..BuildOptions::default()
        };
        let b = dataset::build_training(&arena, &sample, &opts)
            .with_context(|| format!("bootstrap resample {k} of {}", recordings.display()))?;
        let x: Vec<f64> = b.rows.iter().flat_map(|r| r[..4].to_vec()).collect();
        let y: Vec<f64> = b.rows.iter().flat_map(|r| [r[4], r[5]]).collect();
        let model = GpModel::fit(&x, 4, &y, &FitOptions::default())
            .with_context(|| format!("fitting bootstrap resample {k}"))?;
        let path = a.out.join(format!("model{k:02}.json"));
        model.save(&path)?;
        let distinct = {
            let mut names: Vec<&str> = sample
                .iter()
                .map(|(n, _)| n.split('#').next().unwrap_or(n))
                .collect();
            names.sort();
            names.dedup();
            names.len()
        };
        let e = dataset::OdourExplains::of_model(&model, true)?;
        outln!(
            "  {}: {} distinct recordings of {}, {} rows, {}; LOO R^2 dx {:.3}, dy {:.3}; steady mean dy {:.1} % of sd(dx)",
            path.display(),
            distinct,
            sample.len(),
            model.n_train(),
            e.kernel,
            e.loo_r2.outputs[0],
            e.loo_r2.outputs[1],
            100.0 * e.steady_drift.max_ratio
        )?;
    }
    outln!(
        "Evaluate them with `cpt-arena tunnel --models {0}` or `cpt-arena rehearse --models {0}`.",
        a.out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}
