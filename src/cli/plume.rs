//! `cpt-arena plume`: runs the synthetic plume of an arena with a MiCS5524 at every point of a
//! grid and at each probe, and writes what the paper's figures 6c and 11 show.
//!
//! Outputs (in `--out DIR`):
//! - `mean_map.csv` (`x_m,y_m,mean_volts,mean_ppm`) and `mean_map.svg`: the time-averaged sensor
//!   reading (sampled volts, noise and quantisation included) and concentration on the grid;
//! - `detection_rate.csv` (`x_m,y_m,edges,pulses,rate`) and `.svg`: detected rising edges over
//!   valve openings, capped at 1;
//! - `probe.csv` (`time_s,probe,x_m,y_m,ppm,volts`): every sample at each probe;
//! - `snapshot.svg`: the field, obstacles, source, probes and the live filaments at the end.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Args;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::arena::Arena;
use crate::plume::{FieldGrid, Plume};
use crate::report::svg;
use crate::sensor::{EdgeDetector, Mics5524, Mics5524Params, SampleClock};

/// Flags of `cpt-arena plume`.
#[derive(Debug, Clone, Args)]
pub struct PlumeArgs {
    /// Arena file (TOML).
    #[arg(long)]
    pub arena: PathBuf,
    /// Simulated duration, s.
    #[arg(long, allow_negative_numbers = true)]
    pub duration: f64,
    /// A probe position "X,Y" in metres (repeatable). Default: the arena's first start pose.
    #[arg(long = "probe", value_name = "X,Y", allow_negative_numbers = true)]
    pub probes: Vec<String>,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the plume and of the sensors' noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Grid cells along the field's longer side (the other side gets cells of the same size).
    #[arg(long, default_value_t = 24)]
    pub grid: usize,
    /// Rise above the recent minimum that counts as a detection, V.
    #[arg(long, default_value_t = 0.05)]
    pub threshold_v: f64,
    /// Window of the recent minimum of the edge detector, s.
    #[arg(long, default_value_t = 0.5)]
    pub window_s: f64,
    /// Sensor parameters (TOML, the fields of a `[sensor]` table); default MODELS.md 5.
    #[arg(long)]
    pub sensor: Option<PathBuf>,
}

/// Runs the command.
pub fn run(args: PlumeArgs) -> anyhow::Result<ExitCode> {
    let arena = Arena::load(&args.arena)?;
    if !args.duration.is_finite() || args.duration <= 0.0 || args.duration > 86_400.0 {
        bail!(
            "--duration: must be a positive number of seconds up to 86400, got {}",
            args.duration
        );
    }
    if args.grid < 2 || args.grid > 400 {
        bail!("--grid: must be 2..=400 cells, got {}", args.grid);
    }
    if !args.threshold_v.is_finite() || args.threshold_v <= 0.0 {
        bail!(
            "--threshold-v: must be a positive voltage, got {}",
            args.threshold_v
        );
    }
    if !args.window_s.is_finite() || args.window_s <= 0.0 || args.window_s > 60.0 {
        bail!(
            "--window-s: must be a positive time up to 60 s, got {}",
            args.window_s
        );
    }
    let params = match &args.sensor {
        None => Mics5524Params::default(),
        Some(path) => load_sensor(path)?,
    };
    let probes = parse_probes(&args.probes, &arena)?;
    // Before the run: the cost (the plume alone, plus the map's sensors), then the directory.
    let work = crate::experiment::cost::Work {
        cpu_s: crate::experiment::cost::simulation_cpu_s(&arena, args.duration, false),
        jobs: 1,
    };
    match work.check(&format!("{} s of plume", args.duration)) {
        Err(message) => anyhow::bail!(message),
        Ok(Some(warning)) => eprintln!("{warning}"),
        Ok(None) => {}
    }
    // Before the run: the directory takes files (maps, probe series and SVGs: a few MiB).
    crate::util::probe_output_dir(&args.out, 4 << 20)?;

    let grid = FieldGrid::new(&arena.field, args.grid);

    let dt = arena.steps.plume_s;
    let steps = (args.duration / dt).round().max(1.0) as u64;
    let mut plume = Plume::new(&arena, ChaCha8Rng::seed_from_u64(args.seed));
    let mut noise_rng = ChaCha8Rng::seed_from_u64(args.seed);
    noise_rng.set_stream(1);

    let all: Vec<(f64, f64)> = grid.points.iter().chain(probes.iter()).copied().collect();
    let n_grid = grid.points.len();
    let mut sensors: Vec<Mics5524> = (0..all.len())
        .map(|_| Mics5524::new(params.clone()))
        .collect();
    let window = ((args.window_s / params.sample_period_s).round() as usize).max(1);
    let mut detectors: Vec<EdgeDetector> = (0..n_grid)
        .map(|_| EdgeDetector::new(args.threshold_v, window))
        .collect();
    let mut sum_v = vec![0.0; n_grid];
    let mut sum_ppm = vec![0.0; n_grid];
    let mut ppm = vec![0.0; all.len()];
    let mut clock = SampleClock::new(params.sample_period_s);
    let mut probe_csv = String::from("time_s,probe,x_m,y_m,ppm,volts\n");

    let bar = indicatif::ProgressBar::new(steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template("plume {bar:40} {percent:>3}% {msg} eta {eta}")
            .expect("a valid template"),
    );
    let tick = (steps / 200).max(1);
    for k in 0..steps {
        let t = k as f64 * dt;
        // Sample what the sensors read now (before this step), then advance everything by dt.
        plume.concentrations_ppm(&all, &mut ppm);
        if clock.due_then_advance(dt) {
            for (g, s) in sensors.iter().enumerate() {
                let v = s.sample(&mut noise_rng);
                if g < n_grid {
                    sum_v[g] += v;
                    sum_ppm[g] += ppm[g];
                    detectors[g].push(v);
                } else {
                    let (px, py) = all[g];
                    let _ = writeln!(
                        probe_csv,
                        "{t:.3},{},{px},{py},{:.6},{v:.6}",
                        g - n_grid,
                        ppm[g]
                    );
                }
            }
        }
        for (s, c) in sensors.iter_mut().zip(&ppm) {
            s.step(dt, *c);
        }
        plume.step(dt);
        if k % tick == 0 {
            bar.set_position(k);
            bar.set_message(format!("{} filaments", plume.live_filaments()));
        }
    }
    bar.finish_and_clear();

    let samples = clock.samples().max(1) as f64;
    let pulses = count_pulses(&arena, steps as f64 * dt);
    let mean_v: Vec<f64> = sum_v.iter().map(|s| s / samples).collect();
    let mean_ppm: Vec<f64> = sum_ppm.iter().map(|s| s / samples).collect();
    let rate: Vec<f64> = detectors
        .iter()
        .map(|d| {
            if pulses == 0 {
                0.0
            } else {
                (d.edges() as f64 / pulses as f64).min(1.0)
            }
        })
        .collect();

    let mut mean_csv = String::from("x_m,y_m,mean_volts,mean_ppm\n");
    let mut det_csv = String::from("x_m,y_m,edges,pulses,rate\n");
    for (g, &(x, y)) in grid.points.iter().enumerate() {
        let _ = writeln!(
            mean_csv,
            "{x:.4},{y:.4},{:.6},{:.6}",
            mean_v[g], mean_ppm[g]
        );
        let _ = writeln!(
            det_csv,
            "{x:.4},{y:.4},{},{pulses},{:.4}",
            detectors[g].edges(),
            rate[g]
        );
    }
    let out = &args.out;
    write(out, "mean_map.csv", &mean_csv)?;
    write(out, "detection_rate.csv", &det_csv)?;
    write(out, "probe.csv", &probe_csv)?;
    let vmin = params
        .clean_air_volts()
        .min(mean_v.iter().copied().fold(f64::INFINITY, f64::min));
    let vmax = mean_v.iter().copied().fold(vmin + 0.01, f64::max);
    write(
        out,
        "mean_map.svg",
        &svg::heat_map_svg(
            &arena,
            (grid.nx, grid.ny),
            &mean_v,
            (vmin, vmax),
            &format!(
                "{}: mean sensor output over {:.0} s (V)",
                arena.name,
                steps as f64 * dt
            ),
            &probes,
        ),
    )?;
    write(
        out,
        "detection_rate.svg",
        &svg::heat_map_svg(
            &arena,
            (grid.nx, grid.ny),
            &rate,
            (0.0, 1.0),
            &format!("{}: detection rate of the {pulses} pulses", arena.name),
            &probes,
        ),
    )?;
    write(
        out,
        "snapshot.svg",
        &svg::snapshot_svg(&arena, &plume, &probes),
    )?;
    Ok(ExitCode::SUCCESS)
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let path = dir.join(name);
    crate::util::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))
}

fn load_sensor(path: &Path) -> anyhow::Result<Mics5524Params> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the sensor file", path.display()))?;
    let params: Mics5524Params = toml::from_str(&text).map_err(|e| {
        anyhow::anyhow!(
            "{}: not a valid sensor file: {}",
            path.display(),
            e.to_string().trim_end()
        )
    })?;
    params.validate().map_err(|(field, problem)| {
        anyhow::anyhow!("{}: field `{field}`: {problem}", path.display())
    })?;
    Ok(params)
}

fn parse_probes(raw: &[String], arena: &Arena) -> anyhow::Result<Vec<(f64, f64)>> {
    if raw.is_empty() {
        let s = &arena.starts[0];
        return Ok(vec![(s.x_m, s.y_m)]);
    }
    let mut out = Vec::with_capacity(raw.len());
    for r in raw {
        let parts: Vec<&str> = r.split(',').map(str::trim).collect();
        let parsed = match parts.as_slice() {
            [x, y] => x.parse::<f64>().ok().zip(y.parse::<f64>().ok()),
            _ => None,
        };
        let Some((x, y)) = parsed.filter(|(x, y)| x.is_finite() && y.is_finite()) else {
            bail!("--probe {r:?}: expected two numbers in metres, \"X,Y\"");
        };
        let f = &arena.field;
        if !f.contains(x, y) {
            bail!(
                "--probe {r:?}: ({x}, {y}) lies outside the field of {} ({}..{} x {}..{} m)",
                arena.display_origin().display(),
                f.x_min_m,
                f.x_max_m,
                f.y_min_m,
                f.y_max_m
            );
        }
        if let Some(i) = arena.obstacles.iter().position(|o| o.contains(x, y)) {
            bail!("--probe {r:?}: ({x}, {y}) lies inside obstacle[{i}]");
        }
        out.push((x, y));
    }
    Ok(out)
}

/// Valve openings that start within [0, duration).
fn count_pulses(arena: &Arena, duration_s: f64) -> u64 {
    let e = &arena.emission;
    if duration_s <= e.phase_s {
        return 0;
    }
    ((duration_s - e.phase_s) / e.period_s - 1e-9)
        .ceil()
        .max(0.0) as u64
}

// ---- SVG (hand-written: rectangles, circles and unmeasured text are all we need) ----
