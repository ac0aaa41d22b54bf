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

use crate::arena::{Arena, Obstacle};
use crate::plume::Plume;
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

struct Grid {
    nx: usize,
    ny: usize,
    points: Vec<(f64, f64)>,
    cell_m: f64,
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
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;

    let f = &arena.field;
    let longer = f.width_m().max(f.height_m());
    let cell_m = longer / args.grid as f64;
    let nx = ((f.width_m() / cell_m).round() as usize).max(1);
    let ny = ((f.height_m() / cell_m).round() as usize).max(1);
    let (cx, cy) = (f.width_m() / nx as f64, f.height_m() / ny as f64);
    let mut points = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            points.push((
                f.x_min_m + (i as f64 + 0.5) * cx,
                f.y_min_m + (j as f64 + 0.5) * cy,
            ));
        }
    }
    let grid = Grid {
        nx,
        ny,
        points,
        cell_m,
    };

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
        &heat_map_svg(
            &arena,
            &grid,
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
        &heat_map_svg(
            &arena,
            &grid,
            &rate,
            (0.0, 1.0),
            &format!("{}: detection rate of the {pulses} pulses", arena.name),
            &probes,
        ),
    )?;
    write(out, "snapshot.svg", &snapshot_svg(&arena, &plume, &probes))?;
    Ok(ExitCode::SUCCESS)
}

fn write(dir: &Path, name: &str, text: &str) -> anyhow::Result<()> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("{}: cannot write", path.display()))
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

const PX_PER_M_TARGET: f64 = 640.0;
const MARGIN_PX: f64 = 50.0;

struct Frame {
    scale: f64,
    x0: f64,
    y1: f64,
    w: f64,
    h: f64,
}

impl Frame {
    fn new(arena: &Arena) -> Frame {
        let f = &arena.field;
        let scale = PX_PER_M_TARGET / f.width_m().max(f.height_m());
        Frame {
            scale,
            x0: f.x_min_m,
            y1: f.y_max_m,
            w: f.width_m() * scale,
            h: f.height_m() * scale,
        }
    }
    fn px(&self, x: f64) -> f64 {
        MARGIN_PX + (x - self.x0) * self.scale
    }
    fn py(&self, y: f64) -> f64 {
        MARGIN_PX + (self.y1 - y) * self.scale
    }
    fn header(&self, out: &mut String, title: &str, extra_w: f64) {
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" font-family="sans-serif" font-size="12">"#,
            self.w + 2.0 * MARGIN_PX + extra_w,
            self.h + 2.0 * MARGIN_PX
        );
        let _ = writeln!(
            out,
            r#"<rect width="100%" height="100%" fill="white"/><text x="{MARGIN_PX}" y="20">{}</text>"#,
            escape(title)
        );
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Viridis-like colour ramp, t in [0, 1].
fn colour(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * 4.0;
    let i = (s.floor() as usize).min(3);
    let u = s - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * u).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

fn draw_geometry(out: &mut String, fr: &Frame, arena: &Arena, probes: &[(f64, f64)]) {
    let _ = writeln!(
        out,
        r#"<rect x="{MARGIN_PX}" y="{MARGIN_PX}" width="{:.1}" height="{:.1}" fill="none" stroke="black" stroke-width="{}"/>"#,
        fr.w,
        fr.h,
        if arena.field.boundary == crate::arena::Boundary::Walls {
            3
        } else {
            1
        }
    );
    for o in &arena.obstacles {
        match *o {
            Obstacle::Circle { x_m, y_m, radius_m } => {
                let _ = writeln!(
                    out,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#888" stroke="black"/>"##,
                    fr.px(x_m),
                    fr.py(y_m),
                    radius_m * fr.scale
                );
            }
            Obstacle::Box {
                x_m,
                y_m,
                size_x_m,
                size_y_m,
                angle_rad,
            } => {
                let (s, c) = angle_rad.sin_cos();
                let mut pts = String::new();
                for (lx, ly) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let (lx, ly) = (0.5 * lx * size_x_m, 0.5 * ly * size_y_m);
                    let _ = write!(
                        pts,
                        "{:.1},{:.1} ",
                        fr.px(x_m + c * lx - s * ly),
                        fr.py(y_m + s * lx + c * ly)
                    );
                }
                let _ = writeln!(
                    out,
                    r##"<polygon points="{}" fill="#888" stroke="black"/>"##,
                    pts.trim_end()
                );
            }
        }
    }
    let _ = writeln!(
        out,
        r#"<circle cx="{:.1}" cy="{:.1}" r="5" fill="red" stroke="white"/>"#,
        fr.px(arena.source.x_m),
        fr.py(arena.source.y_m)
    );
    for (i, &(x, y)) in probes.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<rect x="{:.1}" y="{:.1}" width="8" height="8" fill="white" stroke="black"/><text x="{:.1}" y="{:.1}">P{i}</text>"#,
            fr.px(x) - 4.0,
            fr.py(y) - 4.0,
            fr.px(x) + 6.0,
            fr.py(y) - 6.0
        );
    }
    // Wind arrow and axis labels.
    let (dx, dy) = arena.wind.downwind();
    let (ax, ay) = (MARGIN_PX + 20.0, MARGIN_PX + fr.h + 30.0);
    let _ = writeln!(
        out,
        r#"<line x1="{ax:.1}" y1="{ay:.1}" x2="{:.1}" y2="{:.1}" stroke="black" stroke-width="2"/><circle cx="{:.1}" cy="{:.1}" r="3"/><text x="{:.1}" y="{:.1}">wind {:.2} m/s</text>"#,
        ax + 20.0 * dx,
        ay - 20.0 * dy,
        ax + 20.0 * dx,
        ay - 20.0 * dy,
        ax + 30.0,
        ay + 4.0,
        arena.wind.speed_mps
    );
    let f = &arena.field;
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}">x {:.2}..{:.2} m, y {:.2}..{:.2} m</text>"#,
        MARGIN_PX + fr.w - 220.0,
        MARGIN_PX + fr.h + 34.0,
        f.x_min_m,
        f.x_max_m,
        f.y_min_m,
        f.y_max_m
    );
}

fn heat_map_svg(
    arena: &Arena,
    grid: &Grid,
    values: &[f64],
    (lo, hi): (f64, f64),
    title: &str,
    probes: &[(f64, f64)],
) -> String {
    let fr = Frame::new(arena);
    let mut out = String::new();
    fr.header(&mut out, title, 90.0);
    let f = &arena.field;
    let (cw, ch) = (
        f.width_m() / grid.nx as f64 * fr.scale,
        f.height_m() / grid.ny as f64 * fr.scale,
    );
    let _ = grid.cell_m;
    let span = (hi - lo).max(1e-12);
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let v = values[j * grid.nx + i];
            let _ = writeln!(
                out,
                r#"<rect x="{:.2}" y="{:.2}" width="{:.2}" height="{:.2}" fill="{}"/>"#,
                MARGIN_PX + i as f64 * cw,
                MARGIN_PX + fr.h - (j + 1) as f64 * ch,
                cw + 0.3,
                ch + 0.3,
                colour((v - lo) / span)
            );
        }
    }
    draw_geometry(&mut out, &fr, arena, probes);
    // Colour bar.
    let bx = MARGIN_PX + fr.w + 20.0;
    for k in 0..50 {
        let t = k as f64 / 49.0;
        let _ = writeln!(
            out,
            r#"<rect x="{bx:.1}" y="{:.2}" width="16" height="{:.2}" fill="{}"/>"#,
            MARGIN_PX + fr.h * (1.0 - (k + 1) as f64 / 50.0),
            fr.h / 50.0 + 0.3,
            colour(t)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}">{hi:.3}</text><text x="{:.1}" y="{:.1}">{lo:.3}</text>"#,
        bx + 20.0,
        MARGIN_PX + 10.0,
        bx + 20.0,
        MARGIN_PX + fr.h
    );
    out.push_str("</svg>\n");
    out
}

fn snapshot_svg(arena: &Arena, plume: &Plume, probes: &[(f64, f64)]) -> String {
    let fr = Frame::new(arena);
    let mut out = String::new();
    fr.header(
        &mut out,
        &format!(
            "{}: {} live filaments at t = {:.2} s",
            arena.name,
            plume.live_filaments(),
            plume.time_s()
        ),
        0.0,
    );
    let fil = plume.filaments();
    for i in 0..fil.x_m.len() {
        let _ = writeln!(
            out,
            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="#2a7fff" fill-opacity="0.25"/>"##,
            fr.px(fil.x_m[i]),
            fr.py(fil.y_m[i]),
            (fil.r2_m2[i].sqrt() * fr.scale).max(0.8)
        );
    }
    draw_geometry(&mut out, &fr, arena, probes);
    out.push_str("</svg>\n");
    out
}
