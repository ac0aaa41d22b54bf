//! The plume-mapping experiment of `cpt-arena plume`: the synthetic plume of an arena with a
//! MiCS5524 at every cell of a grid and at each probe, mapping what the paper's figures 6c and
//! 11 show.
//!
//! Outputs (in the output directory, see [`outputs`]):
//! - `mean_map.csv` (`x_m,y_m,mean_volts,mean_ppm`) and `mean_map.svg`: the time-averaged sensor
//!   reading (sampled volts, noise and quantisation included) and concentration on the grid;
//! - `detection_rate.csv` (`x_m,y_m,edges,pulses,rate`) and `.svg`: detected rising edges over
//!   valve openings, capped at 1;
//! - `intermittency_map.csv` (`x_m,y_m,intermittency`): per grid cell the fraction of samples
//!   at least the detection rise (0.03 V, P-Moth's) above the sensor's clean-air output, the rule
//!   of a probe's `intermittency`;
//! - `probe.csv` (`time_s,probe,x_m,y_m,ppm,volts`): every sample at each probe;
//! - `snapshot.svg`: the field, obstacles, source, probes and the live filaments at the end;
//! - `plume.svg`: the figure: the snapshot beside the mean and intermittency maps;
//! - `probes.csv`, `probes.json`, `widths.csv`: each probe's statistics and the width table
//!   ([`outputs`]), from a run of the same seed that first lets the plume fill the field.
//!
//! The grid's maps are taken from t = 0, while the plume first fills the field; the probes'
//! statistics only after it has.
use std::path::{Path, PathBuf};

use crate::arena::FieldGrid;
use crate::arena::{Arena, ArenaError};
use crate::plume::Plume;
use crate::sensor::{Mics5524Params, SensorFileError};
use crate::util::OutputDirError;
use stats::{StatsOptions, survey, wind_frame_point};

use super::cost::{Work, simulation_cpu_s};
use super::limits::{LimitError, check_cost};

mod mean;
pub mod outputs;
mod simulate;
pub mod stats;

pub use mean::{
    UNDER_PATHS_CELLS, UNDER_PATHS_S, UNDER_PATHS_SAMPLE_S, mean_concentration_ppm,
    mean_plume_under_paths,
};

/// The longest plume map, s (a day).
pub const MAX_DURATION_S: f64 = 86_400.0;
/// The fewest and the most grid cells along the field's longer side.
pub const GRID_CELLS: std::ops::RangeInclusive<usize> = 2..=400;
/// The longest window of the edge detector's recent minimum, s.
pub const MAX_WINDOW_S: f64 = 60.0;

/// What to map, as given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct PlumeMapSpec {
    /// The arena file.
    pub arena: PathBuf,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Probe positions as typed, `"X,Y"` in metres; none: the arena's first start pose.
    pub probes: Vec<String>,
    /// Seed of the plume (stream 0) and of the sensors' noise (stream 1).
    pub seed: u64,
    /// Grid cells along the field's longer side (the other side gets cells of the same size).
    pub grid: usize,
    /// Rise above the recent minimum that counts as a detection, V.
    pub threshold_v: f64,
    /// Window of the edge detector's recent minimum, s.
    pub window_s: f64,
    /// Sensor parameters (TOML, the fields of a `[sensor]` table); None: docs/MODELS.md 5.
    pub sensor: Option<PathBuf>,
}

/// Why a plume map could not be made. Flags are named as the command line spells them.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlumeMapError {
    /// The arena file could not be read or is invalid.
    #[error(transparent)]
    Arena(#[from] ArenaError),
    /// `--duration` is not a positive number of seconds up to [`MAX_DURATION_S`]; holds it.
    #[error("--duration: must be a positive number of seconds up to 86400, got {0}")]
    Duration(f64),
    /// `--grid` is outside [`GRID_CELLS`]; holds it.
    #[error("--grid: must be 2..=400 cells, got {0}")]
    Grid(usize),
    /// `--threshold-v` is not a positive voltage; holds it.
    #[error("--threshold-v: must be a positive voltage, got {0}")]
    Threshold(f64),
    /// `--window-s` is not a positive time up to [`MAX_WINDOW_S`]; holds it.
    #[error("--window-s: must be a positive time up to 60 s, got {0}")]
    Window(f64),
    /// The sensor file could not be read or is invalid.
    #[error(transparent)]
    Sensor(#[from] SensorFileError),
    /// A `--probe` is not two numbers `X,Y`; holds it as typed.
    #[error("--probe {0:?}: expected two numbers in metres, \"X,Y\"")]
    ProbeSyntax(String),
    /// A `--probe` lies outside the field.
    #[error(
        "--probe {probe:?}: ({x}, {y}) lies outside the field of {} ({}..{} x {}..{} m)",
        arena.display(), field[0], field[1], field[2], field[3]
    )]
    ProbeOutside {
        /// The probe as typed.
        probe: String,
        /// Its x, m.
        x: f64,
        /// Its y, m.
        y: f64,
        /// The arena ([`Arena::display_origin`]).
        arena: PathBuf,
        /// The field: x min, x max, y min, y max, m.
        field: [f64; 4],
    },
    /// A `--probe` lies inside an obstacle.
    #[error("--probe {probe:?}: ({x}, {y}) lies inside obstacle[{obstacle}]")]
    ProbeInObstacle {
        /// The probe as typed.
        probe: String,
        /// Its x, m.
        x: f64,
        /// Its y, m.
        y: f64,
        /// The obstacle's index in the arena file.
        obstacle: usize,
    },
    /// The estimated cost is too much.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// The output directory cannot take the files.
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// An output file could not be written.
    #[error("{}: cannot write", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        cause: std::io::Error,
    },
}

/// A plume map whose flags and files are checked and whose cost is estimated, ready to run.
#[derive(Debug, Clone)]
pub struct PlumeMapPlan {
    arena: Arena,
    spec: PlumeMapSpec,
    sensor: Mics5524Params,
    probes: Vec<(f64, f64)>,
    warning: Option<String>,
}

/// What a plume map measured.
pub struct PlumeMap {
    /// The grid of sensors (cell centres).
    pub grid: FieldGrid,
    /// Mean sampled sensor output per grid cell, V.
    pub mean_v: Vec<f64>,
    /// Mean concentration per grid cell at the sample times, ppm.
    pub mean_ppm: Vec<f64>,
    /// Fraction of the samples above the detection level per grid cell (a probe's
    /// `intermittency`, [`stats`]).
    pub intermittency: Vec<f64>,
    /// Rising edges detected per grid cell.
    pub edges: Vec<u64>,
    /// Valve openings that started during the run.
    pub pulses: u64,
    /// Detected edges over valve openings per grid cell, capped at 1 (0 without openings).
    pub detection_rate: Vec<f64>,
    /// Every sample at each probe, in time order.
    pub probe_samples: Vec<ProbeSample>,
    /// The simulated duration, s (a whole number of plume steps).
    pub duration_s: f64,
    /// The plume at the end.
    pub plume: Plume,
}

/// One sensor sample at a probe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeSample {
    /// Simulated time of the sample, s.
    pub t_s: f64,
    /// The probe's index (in the order given).
    pub probe: usize,
    /// The probe's x, m.
    pub x_m: f64,
    /// The probe's y, m.
    pub y_m: f64,
    /// The concentration at the probe at the sample time, ppm.
    pub ppm: f64,
    /// The sampled sensor output, V.
    pub volts: f64,
}

/// What a plume map reports while it runs, for a progress bar. `()` reports nothing.
pub trait MapProgress {
    /// The run starts: `total_steps` plume steps to go.
    fn start(&mut self, total_steps: u64) {
        let _ = total_steps;
    }
    /// `steps_done` plume steps are done and `live_filaments` filaments are in the air (about
    /// 200 reports over a run).
    fn advanced(&mut self, steps_done: u64, live_filaments: usize) {
        let _ = (steps_done, live_filaments);
    }
    /// The run is over.
    fn finish(&mut self) {}
}

/// Reports nothing.
impl MapProgress for () {}

impl PlumeMapPlan {
    /// Loads the arena, checks the duration, grid, threshold and window, loads the sensor file,
    /// places the probes and estimates the cost (the plume alone, plus the map's sensors).
    ///
    /// # Errors
    /// An unreadable arena or sensor file, a flag out of range, a probe that is not two
    /// numbers or lies outside the field or in an obstacle, and refused work.
    pub fn new(spec: PlumeMapSpec) -> Result<PlumeMapPlan, PlumeMapError> {
        let arena = Arena::load(&spec.arena)?;
        let d = spec.duration_s;
        if !d.is_finite() || d <= 0.0 || d > MAX_DURATION_S {
            return Err(PlumeMapError::Duration(d));
        }
        if !GRID_CELLS.contains(&spec.grid) {
            return Err(PlumeMapError::Grid(spec.grid));
        }
        if !spec.threshold_v.is_finite() || spec.threshold_v <= 0.0 {
            return Err(PlumeMapError::Threshold(spec.threshold_v));
        }
        let w = spec.window_s;
        if !w.is_finite() || w <= 0.0 || w > MAX_WINDOW_S {
            return Err(PlumeMapError::Window(w));
        }
        let sensor = match &spec.sensor {
            None => Mics5524Params::default(),
            Some(path) => Mics5524Params::load(path)?,
        };
        let probes = place_probes(&spec.probes, &arena)?;
        let work = Work {
            cpu_s: simulation_cpu_s(&arena, spec.duration_s, false),
            jobs: 1,
        };
        let warning = check_cost(&work, &format!("{} s of plume", spec.duration_s))?;
        Ok(PlumeMapPlan {
            arena,
            spec,
            sensor,
            probes,
            warning,
        })
    }

    /// A line to show before running when the work will take long (with its estimate).
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// The arena whose plume is mapped.
    pub fn arena(&self) -> &crate::arena::Arena {
        &self.arena
    }

    /// The probes' positions (x, y), m.
    pub fn probes(&self) -> &[(f64, f64)] {
        &self.probes
    }

    /// Checks that `dir` can take the files, runs the plume with the sensors and writes every
    /// output into `dir` ([`outputs`]). `progress` hears how far the run is.
    ///
    /// # Errors
    /// An unwritable `dir` and an output that cannot be written.
    pub fn run(
        &self,
        dir: &Path,
        progress: &mut dyn MapProgress,
    ) -> Result<PlumeMap, PlumeMapError> {
        // Before the run: the directory takes files (maps, probe series and SVGs: a few MiB).
        crate::util::probe_output_dir(dir, 4 << 20)?;
        let grid = FieldGrid::new(&self.arena.field, self.spec.grid);
        // The probes' statistics and the intermittency map count a sample as "above" alike.
        let options = StatsOptions {
            sensor: self.sensor.clone(),
            ..StatsOptions::default()
        };
        let raw = simulate::simulate(
            &self.arena,
            &self.sensor,
            &options.detection,
            &grid,
            &self.probes,
            &self.spec,
            progress,
        );
        let samples = raw.samples.max(1) as f64;
        let pulses = count_pulses(&self.arena, raw.duration_s);
        let detection_rate = raw
            .edges
            .iter()
            .map(|&e| {
                if pulses == 0 {
                    0.0
                } else {
                    (e as f64 / pulses as f64).min(1.0)
                }
            })
            .collect();
        let map = PlumeMap {
            grid,
            mean_v: raw.sum_v.iter().map(|s| s / samples).collect(),
            mean_ppm: raw.sum_ppm.iter().map(|s| s / samples).collect(),
            intermittency: raw.above.iter().map(|&a| a as f64 / samples).collect(),
            edges: raw.edges,
            pulses,
            detection_rate,
            probe_samples: raw.probe_samples,
            duration_s: raw.duration_s,
            plume: raw.plume,
        };
        outputs::write_all(
            dir,
            &self.arena,
            &self.sensor,
            &options.detection,
            &self.probes,
            &map,
        )?;
        // What a sensor at each probe sees (issue 15's statistics) and the plume's width against
        // distance, from a run of the same seed that first lets the plume fill the field.
        let distances = width_distances(&self.arena);
        let survey = survey(
            &self.arena,
            self.spec.seed,
            &self.probes,
            &distances,
            self.spec.duration_s,
            &options,
        );
        outputs::write_survey(dir, &survey)?;
        Ok(map)
    }
}

/// Downwind distances of the width table: every 0.25 m (every 0.05 m in a field shorter than
/// 1 m) from the source while the point on the plume's axis stays in the field.
fn width_distances(arena: &Arena) -> Vec<f64> {
    let f = &arena.field;
    let step = if f.width_m().max(f.height_m()) >= 1.0 {
        0.25
    } else {
        0.05
    };
    (1..)
        .map(|k| k as f64 * step)
        .take_while(|&d| {
            let (x, y) = wind_frame_point(arena, d, 0.0);
            f.contains(x, y)
        })
        .take(64)
        .collect()
}

/// The probes from their `"X,Y"` texts, or the arena's first start pose when there are none.
fn place_probes(raw: &[String], arena: &Arena) -> Result<Vec<(f64, f64)>, PlumeMapError> {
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
            return Err(PlumeMapError::ProbeSyntax(r.clone()));
        };
        let f = &arena.field;
        if !f.contains(x, y) {
            return Err(PlumeMapError::ProbeOutside {
                probe: r.clone(),
                x,
                y,
                arena: arena.display_origin(),
                field: [f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m],
            });
        }
        if let Some(i) = arena.obstacles.iter().position(|o| o.contains(x, y)) {
            return Err(PlumeMapError::ProbeInObstacle {
                probe: r.clone(),
                x,
                y,
                obstacle: i,
            });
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
