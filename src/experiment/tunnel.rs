//! The paper's simulation experiment (section 5, figures 11-13): moth-scale point agents in the
//! 550 x 200 mm wind tunnel, environment A (open) and B (a cylinder at (250, 0) mm), from the
//! three starts (500, 0), (500, -100) and (500, 100) mm (the last two on the walls), GP, P-Moth
//! and Casting, 100 trials each, success within 50 mm in 300 s.
//!
//! Every (environment, start, controller) cell is a normal batch directory
//! (`DIR/ENV/startK/CONTROLLER`: resumable and comparable), all on the same master seed. The
//! agent senses, by default, the **replay** of a record of the tunnel's 9 x 5 array as long as
//! the arena's time limit [paper: 300 s]
//! (`DIR/ENV/array.csv`, the synthetic plume recorded once per environment, [`crate::odour`]);
//! `mean` senses that record's 300 s mean map, `live` the synthetic plume itself. Then the
//! figure 12/13 table: successes with the 95 % Wilson interval, the sinuosity's mean and sd, the
//! paper's figure where its text gives one, Fisher's exact test (two-sided) of GP against each
//! strategy and Student's t-test on the sinuosity (as the paper), written as `table.csv`,
//! `summary.json` and `tunnel.svg`.
//!
//! Why replay by default: the paper "used the sensor values measured ... over 300 s from a
//! 9 x 5 sensor array" (section 5.1), values over a span equal to the trial's time limit, and
//! the model's input is four successive values whose changes carry the odour's timing; figure
//! 11 shows their 300 s mean as a map, the summary of the record rather than the stimulus.
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::batch::{
    BatchError, BatchOptions, BatchProgress, Experiment, MergeError, ROW_BYTES_ESTIMATE, Shard,
    Summary, merge_shards, read_batch, run_batch,
};
use super::limits::{LimitError, check_jobs, check_trials};
use super::plume_map::mean_concentration_ppm;
use super::{BodySpec, ControllerKind, OdourInput, Setup, SetupError, SharedOdour};
use crate::arena::Arena;
use crate::arena::FieldGrid;
use crate::dataset::interp::InterpOptions;
use crate::dataset::{ArrayRecord, DatasetError};
use crate::odour::{MeanField, ReplayField, record_array};
use crate::report::tunnel::{TunnelCellBars, TunnelPanel, tunnel_figure};
use crate::seeds::{PURPOSE_RECORD, derive_seed};
use crate::stats::{
    RateTable, Z_95, fisher_exact_two_sided, mean_sd, student_t_test, wilson_interval,
};
use crate::trial::OdourField;
use crate::trial::PointAgent;
use crate::util::{InputFile, OutputDirError, WriteError, write_result};

/// The controllers of the experiment, in the order the paper reports them.
pub const CONTROLLERS: [ControllerKind; 3] = [
    ControllerKind::Gp,
    ControllerKind::Pmoth,
    ControllerKind::Casting,
];

/// The paper's figures its text gives [paper 5.2, figure 12a]: environment A, start
/// (500, 0) mm: (who, successes, trials). The moths are the 20 training trials.
pub const PAPER_TUNNEL: [(&str, u64, u64); 4] = [
    ("gp", 96, 100),
    ("pmoth", 78, 100),
    ("casting", 75, 100),
    ("moths", 16, 20),
];

/// Cells along the tunnel's length of the map under the example trajectories.
const MAP_CELLS: usize = 44;

/// An environment's odour (None: the live plume) and the map drawn under its trajectories.
type EnvOdour = (Option<(SharedOdour, OdourInput)>, Vec<f64>);

/// One environment's example trajectories and the map under them.
pub struct Example {
    /// The map's grid.
    pub grid: FieldGrid,
    /// The map: the record's mean volts (replay, mean) or the live plume's mean ppm.
    pub map: Vec<f64>,
    /// GP's trial 0 from each start, with its trajectory.
    pub paths: Vec<crate::trial::TrialResult>,
}

/// What the agent senses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OdourMode {
    /// The 300 s array record, frame by frame (the default).
    Replay,
    /// The record's 300 s mean map, static (figure 11).
    Mean,
    /// The synthetic plume through a MiCS5524 at the antennae.
    Live,
}

impl OdourMode {
    /// The name on the command line and in the outputs.
    pub fn as_str(&self) -> &'static str {
        match self {
            OdourMode::Replay => "replay",
            OdourMode::Mean => "mean",
            OdourMode::Live => "live",
        }
    }
}

impl std::str::FromStr for OdourMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [OdourMode::Replay, OdourMode::Mean, OdourMode::Live]
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| format!("unknown odour `{s}` (choose replay, mean or live)"))
    }
}

/// One environment of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct TunnelEnv {
    /// Its name in the outputs and directories (`open`, `obstacle`).
    pub name: String,
    /// The paper's letter for it (`A`, `B`).
    pub letter: String,
    /// Its arena file.
    pub arena: PathBuf,
    /// A real array record to replay instead of recording the synthetic plume.
    pub record: Option<PathBuf>,
}

impl TunnelEnv {
    /// The shipped environments: `open` (A, `arenas/tunnel-open.toml`) and `obstacle` (B,
    /// `arenas/tunnel-obstacle.toml`), in that order.
    pub fn shipped() -> Vec<TunnelEnv> {
        [("open", "A"), ("obstacle", "B")]
            .into_iter()
            .map(|(name, letter)| TunnelEnv {
                name: name.into(),
                letter: letter.into(),
                arena: PathBuf::from(format!("arenas/tunnel-{name}.toml")),
                record: None,
            })
            .collect()
    }
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct TunnelSpec {
    /// The environments.
    pub envs: Vec<TunnelEnv>,
    /// Trials per cell [paper: 100].
    pub trials: u64,
    /// What the agent senses.
    pub odour: OdourMode,
    /// The GP model file.
    pub model: PathBuf,
    /// The point agent.
    pub agent: PointAgent,
    /// The master seed (every cell's trials, and each environment's record).
    pub master_seed: u64,
    /// Worker threads (None: all cores).
    pub jobs: Option<usize>,
    /// Run only this shard of every cell (merge the shards' directories with
    /// [`TunnelPlan::merge_shards`], then run the whole experiment to write the table).
    pub shard: Shard,
    /// Where the shard came from when a job array gave it, in words (each cell's
    /// `experiment.json` `shard_from`).
    pub shard_from: Option<String>,
    /// The output directory.
    pub out: PathBuf,
}

/// Why the experiment could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TunnelError {
    /// The trial count or the thread count is out of range.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// A cell's experiment could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The odour record could not be read, written or interpolated.
    #[error(transparent)]
    Odour(#[from] DatasetError),
    /// The arena has no sensor array to record.
    #[error("{}: field `sensor_array`: the tunnel experiment records the arena's sensor array (see arenas/tunnel-open.toml)", .0.display())]
    NoArray(PathBuf),
    /// The output directory cannot take the rows.
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// A cell's batch failed or was interrupted ([`BatchError::Interrupted`]).
    #[error("the batch in {}", dir.display())]
    Batch {
        /// The cell's directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: BatchError,
    },
    /// A cell's shards could not be merged.
    #[error("merging the shards of {}", dir.display())]
    Merge {
        /// The merged cell's directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: MergeError,
    },
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl TunnelError {
    /// The batch error behind a failed or interrupted cell.
    pub fn batch_error(&self) -> Option<&BatchError> {
        match self {
            TunnelError::Batch { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// One (environment, start, controller) cell and its result.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The environment's name.
    pub env: String,
    /// The paper's letter of the environment.
    pub env_letter: String,
    /// The start pose's index in the arena.
    pub start: usize,
    /// The start position, m.
    pub start_xy_m: [f64; 2],
    /// The controller.
    pub controller: &'static str,
    /// The cell's batch directory.
    pub dir: PathBuf,
    /// Trials counted (numerical errors excluded).
    pub n: u64,
    /// Successes.
    pub successes: u64,
    /// Success rate, 0..1.
    pub rate: f64,
    /// Its 95 % Wilson interval.
    pub rate_ci95: [f64; 2],
    /// Mean and sample sd of the sinuosity index over the counted trials.
    pub sinuosity: Option<[f64; 2]>,
    /// The paper's figure for the cell, when its text gives one: (successes, trials).
    pub paper: Option<[u64; 2]>,
    /// GP against this strategy (None for GP itself).
    pub against_gp: Option<Against>,
    #[serde(skip)]
    sinuosities: Vec<f64>,
}

/// The paper's tests of GP against a strategy in one (environment, start).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Against {
    /// Fisher's exact test, two-sided, of the success counts.
    pub fisher_p: f64,
    /// Student's t (equal variances) of GP's sinuosity minus this strategy's, and its
    /// two-sided p; None when a side has fewer than two values.
    pub sinuosity_t: Option<[f64; 2]>,
}

/// What the experiment found.
#[derive(Debug, Clone, Serialize)]
pub struct TunnelResult {
    /// What the agent sensed.
    pub odour: OdourMode,
    /// Trials per cell.
    pub trials: u64,
    /// The master seed.
    pub master_seed: u64,
    /// Every cell, by environment, start and controller.
    pub cells: Vec<Cell>,
    /// The paper's figures (environment A, start 0): (who, successes, trials).
    pub paper: Vec<(String, u64, u64)>,
}

/// An experiment whose inputs are loaded and checked, ready to run.
pub struct TunnelPlan {
    spec: TunnelSpec,
    jobs: usize,
    arenas: Vec<Arena>,
    controllers: Vec<ControllerKind>,
}

impl TunnelPlan {
    /// Checks the counts and loads every environment's arena.
    ///
    /// # Errors
    /// A trial count of 0 or too large, `jobs` out of range, an unreadable arena or one
    /// without a sensor array.
    pub fn new(spec: TunnelSpec) -> Result<TunnelPlan, TunnelError> {
        check_trials(spec.trials)?;
        let jobs = check_jobs(spec.jobs)?;
        let mut arenas = Vec::new();
        for env in &spec.envs {
            let arena = Arena::load(&env.arena).map_err(SetupError::from)?;
            if arena.sensor_array.is_none() {
                return Err(TunnelError::NoArray(env.arena.clone()));
            }
            arenas.push(arena);
        }
        Ok(TunnelPlan {
            spec,
            jobs,
            arenas,
            controllers: CONTROLLERS.to_vec(),
        })
    }

    /// The same plan running the GP's cells only (P-Moth and Casting do not use the model: a
    /// run over several training draws runs them once).
    pub fn gp_only(mut self) -> Self {
        self.controllers = vec![ControllerKind::Gp];
        self
    }

    /// The loaded arenas, in the order of the spec's environments.
    pub fn arenas(&self) -> &[Arena] {
        &self.arenas
    }

    /// What the plan runs.
    pub fn spec(&self) -> &TunnelSpec {
        &self.spec
    }

    /// Trials in all.
    pub fn total_trials(&self) -> u64 {
        let cells: usize = self.arenas.iter().map(|a| a.starts.len()).sum();
        self.spec.trials * (cells * self.controllers.len()) as u64
    }

    /// A cell's directory under `root`: `ENV/startK/CONTROLLER`.
    fn cell_dir(root: &Path, env: &TunnelEnv, start: usize, kind: ControllerKind) -> PathBuf {
        root.join(&env.name)
            .join(format!("start{start}"))
            .join(kind.as_str())
    }

    /// Merges, cell by cell, the directories of the shards of one experiment (each written by
    /// a run with [`TunnelSpec::shard`]) into this plan's output directory; running the plan
    /// afterwards finds every cell complete and writes the table. A cell already in the output
    /// directory is kept, so a merge that stopped at an unfinished shard can be run again once
    /// the shard is finished.
    ///
    /// # Errors
    /// A shard directory that is missing a cell, is unfinished or belongs to another
    /// experiment (as [`merge_shards`] refuses it).
    pub fn merge_shards(&self, shard_roots: &[PathBuf]) -> Result<(), TunnelError> {
        for (env, arena) in self.spec.envs.iter().zip(&self.arenas) {
            for s in 0..arena.starts.len() {
                for &kind in &self.controllers {
                    let dirs: Vec<PathBuf> = shard_roots
                        .iter()
                        .map(|r| Self::cell_dir(r, env, s, kind))
                        .collect();
                    let out = Self::cell_dir(&self.spec.out, env, s, kind);
                    // Merged by an earlier run that stopped at a later cell: kept (the run
                    // checks it is this experiment's).
                    if out.join("experiment.json").exists() {
                        continue;
                    }
                    merge_shards(&dirs, &out).map_err(|source| TunnelError::Merge {
                        dir: out.clone(),
                        source,
                    })?;
                }
            }
        }
        Ok(())
    }

    /// The odour every cell of environment `k` senses, recorded (or read) and written to
    /// `DIR/ENV/array.csv`, and the map drawn under the example trajectories (the record's mean
    /// volts, or the live plume's mean ppm) on `grid`.
    fn odour(&self, k: usize, grid: &FieldGrid) -> Result<EnvOdour, TunnelError> {
        let env = &self.spec.envs[k];
        let arena = &self.arenas[k];
        let array = arena
            .sensor_array
            .as_ref()
            .expect("checked in new")
            .with_wall_rows([arena.field.y_min_m, arena.field.y_max_m]);
        if self.spec.odour == OdourMode::Live {
            let seed = derive_seed(self.spec.master_seed, k as u64, PURPOSE_RECORD);
            let map = mean_concentration_ppm(arena, seed, grid, 40.0, 0.1);
            return Ok((None, map));
        }
        let path = self.spec.out.join(&env.name).join("array.csv");
        let record = match &env.record {
            Some(file) => {
                let record = ArrayRecord::read_csv(file, array.len(), &arena.name)?;
                record.check_against(file, arena)?;
                record
            }
            None => {
                let seed = derive_seed(self.spec.master_seed, k as u64, PURPOSE_RECORD);
                record_array(arena, &array, seed, arena.time_limit_s)
            }
        };
        std::fs::create_dir_all(self.spec.out.join(&env.name))
            .map_err(|e| DatasetError::io(&path, e))?;
        record.write_csv(&path)?;
        let opts = InterpOptions::default();
        let positions = array.positions();
        let mean = MeanField::of(&positions, &record, &opts)?;
        let map = grid
            .points
            .iter()
            .map(|&(x, y)| mean.volts(0.0, x, y))
            .collect();
        let field: SharedOdour = match self.spec.odour {
            OdourMode::Replay => Arc::new(ReplayField::fit(&positions, &record, &opts)?),
            _ => Arc::new(mean),
        };
        let input = OdourInput {
            mode: self.spec.odour.as_str().into(),
            record: InputFile::hash(&path).map_err(|e| DatasetError::io(&path, e))?,
        };
        Ok((Some((field, input)), map))
    }

    /// Runs every cell (resuming finished ones), then the tests, and writes `table.csv`,
    /// `summary.json` and `tunnel.svg`. `progress` hears of each cell's batch in turn; `stop`
    /// interrupts (the finished trials are kept and the same command continues).
    ///
    /// # Errors
    /// An unwritable output, an odour that cannot be recorded or interpolated, a cell that
    /// cannot be set up, a failed or interrupted batch.
    pub fn run(
        &self,
        progress: &mut dyn FnMut(&str) -> Box<dyn BatchProgress>,
        stop: &AtomicBool,
    ) -> Result<TunnelResult, TunnelError> {
        self.run_with_examples(progress, stop)
            .map(|(result, _)| result)
    }

    /// [`Self::run`], also returning each environment's example trajectories and map.
    pub fn run_with_examples(
        &self,
        progress: &mut dyn FnMut(&str) -> Box<dyn BatchProgress>,
        stop: &AtomicBool,
    ) -> Result<(TunnelResult, Vec<Example>), TunnelError> {
        let spec = &self.spec;
        crate::util::probe_output_dir(
            &spec.out,
            self.total_trials().saturating_mul(ROW_BYTES_ESTIMATE),
        )?;
        let options = BatchOptions {
            jobs: self.jobs,
            resume: true,
            record: false,
        };
        let mut cells = Vec::new();
        let mut examples = Vec::new();
        let mut previous = Vec::new();
        for (k, env) in spec.envs.iter().enumerate() {
            let grid = FieldGrid::new(&self.arenas[k].field, MAP_CELLS);
            let (odour, map) = self.odour(k, &grid)?;
            let mut paths = Vec::new();
            let arena = &self.arenas[k];
            // One setup per controller (the GP model is loaded and prepared once), then one
            // copy per start.
            // The previous environment's GP setup lends its prepared model.
            let mut setups: Vec<Setup> = Vec::new();
            for (c, &kind) in self.controllers.iter().enumerate() {
                let model = kind.uses_model().then_some(spec.model.as_path());
                let mut setup = Setup::builder(&env.arena)
                    .body(BodySpec::Point(spec.agent.clone()))
                    .controller(kind)
                    .model(model)
                    .sharing_model_of(previous.get(c))
                    .build()?;
                if let Some((field, input)) = &odour {
                    setup = setup.with_odour(field.clone(), input.clone())?;
                }
                setups.push(setup);
            }
            for (s, start) in arena.starts.iter().enumerate() {
                let first = cells.len();
                for (&kind, base) in self.controllers.iter().zip(&setups) {
                    let setup = base.clone().with_start(s)?;
                    let dir = Self::cell_dir(&spec.out, env, s, kind);
                    let experiment = Experiment::new(
                        setup.inputs.clone(),
                        spec.master_seed,
                        spec.trials,
                        spec.shard,
                    )
                    .with_shard_from(spec.shard_from.clone());
                    let label = format!("{} start {s} {}", env.name, kind.as_str());
                    let mut bar = progress(&label);
                    let summary =
                        run_batch(&setup, &experiment, &dir, &options, bar.as_mut(), stop)
                            .map_err(|source| TunnelError::Batch {
                                dir: dir.clone(),
                                source,
                            })?;
                    if spec.shard != Shard::WHOLE {
                        continue;
                    }
                    let sinuosities = read_sinuosities(&dir)?;
                    cells.push(cell(
                        env,
                        s,
                        [start.x_m, start.y_m],
                        kind,
                        dir,
                        &summary,
                        sinuosities,
                    ));
                }
                if spec.shard != Shard::WHOLE {
                    continue;
                }
                let (gp, others) = cells[first..].split_at_mut(1);
                for other in others {
                    other.against_gp = Some(against(&gp[0], other));
                }
                // GP's trial 0 from this start, with its path (figures 12e, 13c).
                let gp_setup = setups[0].clone().with_start(s)?;
                paths.push(
                    gp_setup
                        .run(spec.master_seed, 0, true)
                        .map_err(SetupError::from)?
                        .result,
                );
            }
            examples.push(Example { grid, map, paths });
            previous = setups;
        }
        let result = TunnelResult {
            odour: spec.odour,
            trials: spec.trials,
            master_seed: spec.master_seed,
            cells,
            paper: PAPER_TUNNEL
                .iter()
                .map(|&(w, k, n)| (w.to_string(), k, n))
                .collect(),
        };
        // A shard's cells are parts of batches: the table waits for the merge.
        if spec.shard == Shard::WHOLE {
            self.write(&result, &examples)?;
        }
        Ok((result, examples))
    }

    /// The figure's panels, one per environment: its arena, the example trajectories and map of
    /// `examples`, and the bars `cells` gives for it.
    pub fn figure_panels<'a>(
        &'a self,
        examples: &'a [Example],
        mut cells: impl FnMut(&TunnelEnv) -> Vec<TunnelCellBars<'a>>,
    ) -> Vec<TunnelPanel<'a>> {
        self.spec
            .envs
            .iter()
            .zip(&self.arenas)
            .zip(examples)
            .map(|((env, arena), example)| TunnelPanel {
                name: &env.name,
                letter: &env.letter,
                arena,
                cells: cells(env),
                map: (&example.grid, &example.map),
                paths: &example.paths,
            })
            .collect()
    }

    /// `table.csv`, `summary.json` and `tunnel.svg`.
    fn write(&self, result: &TunnelResult, examples: &[Example]) -> Result<(), TunnelError> {
        let out = &self.spec.out;
        write_result(&out.join("table.csv"), &table_csv(result))?;
        let mut json = serde_json::to_string_pretty(result).expect("serialisable");
        json.push('\n');
        write_result(&out.join("summary.json"), json.as_bytes())?;
        let panels = self.figure_panels(examples, |env| {
            result
                .cells
                .iter()
                .filter(|c| c.env == env.name)
                .map(|c| TunnelCellBars {
                    start: c.start,
                    controller: c.controller,
                    rate: c.rate,
                    rate_ci95: c.rate_ci95,
                    paper: c.paper,
                    sinuosity: c.sinuosity,
                    draws: Vec::new(),
                })
                .collect()
        });
        let svg = tunnel_figure(result.trials, result.odour.as_str(), &panels);
        write_result(&out.join("tunnel.svg"), svg.as_bytes())?;
        Ok(())
    }
}

/// The sinuosity of every counted trial of a finished batch.
fn read_sinuosities(dir: &Path) -> Result<Vec<f64>, TunnelError> {
    let (_, rows) = read_batch(dir).map_err(|source| TunnelError::Batch {
        dir: dir.to_path_buf(),
        source,
    })?;
    Ok(rows
        .iter()
        .filter(|r| !r.outcome.is_error())
        .filter_map(|r| r.sinuosity)
        .collect())
}

fn cell(
    env: &TunnelEnv,
    start: usize,
    start_xy_m: [f64; 2],
    kind: ControllerKind,
    dir: PathBuf,
    s: &Summary,
    sinuosities: Vec<f64>,
) -> Cell {
    let paper = (env.letter == "A" && start == 0)
        .then(|| PAPER_TUNNEL.iter().find(|p| p.0 == kind.as_str()))
        .flatten()
        .map(|&(_, k, n)| [k, n]);
    Cell {
        env: env.name.clone(),
        env_letter: env.letter.clone(),
        start,
        start_xy_m,
        controller: kind.as_str(),
        dir,
        n: s.n,
        successes: s.successes,
        rate: s.rate,
        rate_ci95: s.rate_ci95,
        sinuosity: mean_sd(&sinuosities).map(|(m, sd)| [m, sd]),
        paper,
        against_gp: None,
        sinuosities,
    }
}

fn against(gp: &Cell, other: &Cell) -> Against {
    let fisher_p = fisher_exact_two_sided(RateTable {
        base_successes: gp.successes,
        base_n: gp.n,
        cand_successes: other.successes,
        cand_n: other.n,
    });
    Against {
        fisher_p,
        sinuosity_t: student_t_test(&gp.sinuosities, &other.sinuosities).map(|(t, p)| [t, p]),
    }
}

/// The table as CSV: one row per cell.
pub fn table_csv(result: &TunnelResult) -> Vec<u8> {
    let mut w = crate::util::CsvText::new([
        "env",
        "start",
        "x_m",
        "y_m",
        "controller",
        "trials",
        "successes",
        "rate",
        "ci_low",
        "ci_high",
        "sinuosity_mean",
        "sinuosity_sd",
        "paper_successes",
        "paper_trials",
        "paper_rate",
        "fisher_p_vs_gp",
        "sinuosity_t_vs_gp",
        "sinuosity_p_vs_gp",
    ]);
    let opt = |v: Option<f64>, prec: usize| v.map_or(String::new(), |v| format!("{v:.prec$}"));
    for c in &result.cells {
        let a = c.against_gp;
        let t = a.and_then(|a| a.sinuosity_t);
        w.row([
            c.env.clone(),
            c.start.to_string(),
            format!("{}", c.start_xy_m[0]),
            format!("{}", c.start_xy_m[1]),
            c.controller.to_string(),
            c.n.to_string(),
            c.successes.to_string(),
            format!("{:.4}", c.rate),
            format!("{:.4}", c.rate_ci95[0]),
            format!("{:.4}", c.rate_ci95[1]),
            opt(c.sinuosity.map(|s| s[0]), 4),
            opt(c.sinuosity.map(|s| s[1]), 4),
            c.paper.map_or(String::new(), |p| p[0].to_string()),
            c.paper.map_or(String::new(), |p| p[1].to_string()),
            opt(c.paper.map(|p| p[0] as f64 / p[1] as f64), 4),
            opt(a.map(|a| a.fisher_p), 6),
            opt(t.map(|t| t[0]), 4),
            opt(t.map(|t| t[1]), 6),
        ]);
    }
    w.into_bytes()
}

/// The paper's figure for a `who` (`gp`, `pmoth`, `casting`, `moths`) in environment A at
/// start 0, with its 95 % Wilson interval: (successes, trials, low, high).
pub fn paper_figure(who: &str) -> Option<(u64, u64, f64, f64)> {
    PAPER_TUNNEL.iter().find(|p| p.0 == who).map(|&(_, k, n)| {
        let (lo, hi) = wilson_interval(k, n, Z_95);
        (k, n, lo, hi)
    })
}
