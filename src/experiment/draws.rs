//! The training draw as a distribution (`tunnel --training-draws K`): K training sets synthesised
//! through the paper's pipeline ([`crate::dataset::synth`], mirrored by default) with seeds
//! derived from the master seed ([`PURPOSE_TRAINING_DRAW`]), K models fitted as `train` fits
//! them, and the tunnel experiment run with each model on the same trial seeds. P-Moth and
//! Casting do not use the model, so they run once (with draw 0's directory).
//!
//! Layout under the output directory: `draws/drawK/` holds the draw's `recordings/`,
//! `training.csv`, `summary.json`, `model.json` and `draw.json` (its seed and what made it),
//! and `draws/drawK/tunnel/` the draw's tunnel experiment (normal batch directories). The
//! top-level `table.csv`, `summary.json` and `tunnel.svg` give, per cell, the median rate, the
//! quartiles and the range over draws beside the pooled Wilson interval, and whether the paper's
//! figure lies inside the draws' range. A re-run resumes: a draw whose `model.json` and
//! `draw.json` are there is not synthesised again, and finished cells are not run again.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use serde::{Deserialize, Serialize};

use super::batch::BatchProgress;
use super::tunnel::{Example, OdourMode, TunnelError, TunnelPlan, TunnelResult, TunnelSpec};
use crate::arena::Arena;
use crate::dataset::{self, DatasetError, SynthOptions};
use crate::gp::{FitOptions, GpError, GpModel};
use crate::report::tunnel::{TunnelCellBars, tunnel_figure};
use crate::seeds::{PURPOSE_TRAINING_DRAW, derive_seed};
use crate::stats::{Z_95, wilson_interval};
use crate::util::{InputFile, WriteError, write_atomic, write_result};

/// Training draws at most (each is a synthetic experiment and a GP fit).
pub const MAX_DRAWS: usize = 100;

/// Why the draws could not be made or run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DrawsError {
    /// `--training-draws` out of range.
    #[error("--training-draws {0}: choose 1 to {MAX_DRAWS}")]
    Count(usize),
    /// A draw's synthetic experiment failed.
    #[error("training draw {index} (dataset synth --seed {seed})")]
    Synth {
        /// The draw.
        index: usize,
        /// Its `dataset synth` seed.
        seed: u64,
        /// What went wrong.
        #[source]
        source: DatasetError,
    },
    /// A draw's model could not be fitted, written or read.
    #[error("training draw {index}: the model {}", path.display())]
    Model {
        /// The draw.
        index: usize,
        /// The model file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: GpError,
    },
    /// `--models DIR` is not a folder of model files.
    #[error("--models {}: {problem}", dir.display())]
    Models {
        /// The folder.
        dir: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A draw's directory holds a draw made with other settings.
    #[error("{}: made with other settings ({found}); use another --out, or remove it", path.display())]
    Stale {
        /// Its `draw.json`.
        path: PathBuf,
        /// What differs.
        found: String,
    },
    /// A file of a draw could not be read or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// The tunnel experiment of a draw failed or was interrupted.
    #[error(transparent)]
    Tunnel(#[from] TunnelError),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// `draw.json`: what made a training draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawMeta {
    /// The draw's index (0-based).
    pub index: usize,
    /// The run's master seed.
    pub master_seed: u64,
    /// The draw's `dataset synth` seed, derived from the master seed.
    pub seed: u64,
    /// The training arena's SHA-256.
    pub arena_sha256: String,
    /// Whether the rows were mirrored.
    pub mirrored: bool,
    /// Training rows kept at most.
    pub max_rows: usize,
    /// The model file given (`--models DIR`), when the draw was not synthesised.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_file: Option<String>,
}

/// One training draw, made.
#[derive(Debug, Clone, Serialize)]
pub struct Draw {
    /// What made it.
    pub meta: DrawMeta,
    /// Its directory.
    pub dir: PathBuf,
    /// Its model file.
    pub model: PathBuf,
    /// The model's own statistics (leave-one-out R^2, steady drift).
    pub explains: dataset::OdourExplains,
}

/// The `dataset synth` seed of draw `index`.
pub fn draw_seed(master_seed: u64, index: usize) -> u64 {
    derive_seed(master_seed, index as u64, PURPOSE_TRAINING_DRAW)
}

/// Makes (or finds, when an earlier run made them) `count` training draws under `dir`:
/// `dir/drawK/` with the synthetic experiment's files and `model.json`. `base` gives every
/// option but the seed. Draws run in parallel; every file is the same for any thread count.
/// `progress` counts finished draws.
pub fn make_draws(
    arena_path: &Path,
    dir: &Path,
    master_seed: u64,
    count: usize,
    base: &SynthOptions,
    progress: &mut dyn BatchProgress,
) -> Result<Vec<Draw>, DrawsError> {
    if count == 0 || count > MAX_DRAWS {
        return Err(DrawsError::Count(count));
    }
    let arena = Arena::load(arena_path).map_err(|e| DrawsError::Synth {
        index: 0,
        seed: draw_seed(master_seed, 0),
        source: DatasetError::InvalidOption {
            field: "arena",
            problem: e.to_string(),
        },
    })?;
    let arena_sha256 = InputFile::hash(arena_path)
        .map_err(|cause| DrawsError::Io {
            path: arena_path.to_path_buf(),
            cause,
        })?
        .sha256;
    let metas: Vec<DrawMeta> = (0..count)
        .map(|index| DrawMeta {
            index,
            master_seed,
            seed: draw_seed(master_seed, index),
            arena_sha256: arena_sha256.clone(),
            mirrored: base.build.mirror,
            max_rows: base.build.max_rows,
            model_file: None,
        })
        .collect();
    let done = metas
        .iter()
        .map(|m| finished(&dir.join(format!("draw{}", m.index)), m))
        .collect::<Result<Vec<bool>, _>>()?;
    let mut finished_draws = done.iter().filter(|&&d| d).count() as u64;
    progress.start(finished_draws, count as u64);
    let mut draws = Vec::with_capacity(count);
    // One draw after another: each synthetic experiment runs its trials in parallel.
    for (meta, done) in metas.into_iter().zip(done) {
        let d = dir.join(format!("draw{}", meta.index));
        let draw = if done {
            load_draw(&d, meta)
        } else {
            make_draw(&arena, arena_path, &d, meta, base)
        };
        let draw = match draw {
            Ok(draw) => draw,
            Err(e) => {
                progress.finish();
                return Err(e);
            }
        };
        if !done {
            finished_draws += 1;
            progress.trial_finished(finished_draws, 0);
        }
        draws.push(draw);
    }
    progress.finish();
    Ok(draws)
}

/// Whether `d` holds the finished draw `meta` (its `model.json` and a matching `draw.json`).
fn finished(d: &Path, meta: &DrawMeta) -> Result<bool, DrawsError> {
    let path = d.join("draw.json");
    if !d.join("model.json").is_file() || !path.is_file() {
        return Ok(false);
    }
    let text = std::fs::read_to_string(&path).map_err(|cause| DrawsError::Io {
        path: path.clone(),
        cause,
    })?;
    let found: DrawMeta = serde_json::from_str(&text).map_err(|e| DrawsError::Stale {
        path: path.clone(),
        found: format!("unreadable: {e}"),
    })?;
    if &found != meta {
        return Err(DrawsError::Stale {
            path,
            found: format!(
                "master seed {}, seed {}, mirrored {}, max rows {}, arena {}",
                found.master_seed,
                found.seed,
                found.mirrored,
                found.max_rows,
                &found.arena_sha256[..found.arena_sha256.len().min(12)]
            ),
        });
    }
    Ok(true)
}

fn load_draw(d: &Path, meta: DrawMeta) -> Result<Draw, DrawsError> {
    let model_path = d.join("model.json");
    let model = GpModel::load(&model_path).map_err(|source| DrawsError::Model {
        index: meta.index,
        path: model_path.clone(),
        source,
    })?;
    explained(d, meta, model_path, &model)
}

/// The models of `models` (every `*.json` in it, in name order) as draws to evaluate: draw K
/// runs in `out/drawK/`. Any set of models works (bootstrap resamples of real recordings, your
/// own training runs); each one's statistics are measured from its file.
///
/// # Errors
/// A folder that cannot be read or holds no model, more than [`MAX_DRAWS`] models, and a model
/// that does not load (with its file).
pub fn draws_from_models(
    models: &Path,
    out: &Path,
    master_seed: u64,
) -> Result<Vec<Draw>, DrawsError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(models)
        .map_err(|cause| DrawsError::Models {
            dir: models.to_path_buf(),
            problem: cause.to_string(),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() || files.len() > MAX_DRAWS {
        return Err(DrawsError::Models {
            dir: models.to_path_buf(),
            problem: format!(
                "{} model files (*.json): give 1 to {MAX_DRAWS}",
                files.len()
            ),
        });
    }
    files
        .into_iter()
        .enumerate()
        .map(|(index, path)| {
            let model = GpModel::load(&path).map_err(|source| DrawsError::Model {
                index,
                path: path.clone(),
                source,
            })?;
            let rows = dataset::rows::rows_of(model.train_inputs(), model.train_outputs());
            let meta = DrawMeta {
                index,
                master_seed,
                seed: 0,
                arena_sha256: String::new(),
                mirrored: dataset::rows::are_mirror_pairs(&rows),
                max_rows: model.train_outputs().len() / 2,
                model_file: Some(path.display().to_string()),
            };
            explained(&out.join(format!("draw{index}")), meta, path, &model)
        })
        .collect()
}

/// A found draw with its model's statistics measured again from the model file.
fn explained(d: &Path, meta: DrawMeta, model: PathBuf, m: &GpModel) -> Result<Draw, DrawsError> {
    let rows = dataset::rows::rows_of(m.train_inputs(), m.train_outputs());
    let explains = dataset::OdourExplains::of_model(m, dataset::rows::are_mirror_pairs(&rows))
        .map_err(|source| DrawsError::Synth {
            index: meta.index,
            seed: meta.seed,
            source,
        })?;
    Ok(Draw {
        meta,
        dir: d.to_path_buf(),
        model,
        explains,
    })
}

/// One draw: `dataset synth` with the draw's seed, then `train` on its `training.csv`; the
/// model and `draw.json` written last, so an interrupted draw is made again.
fn make_draw(
    arena: &Arena,
    arena_path: &Path,
    d: &Path,
    meta: DrawMeta,
    base: &SynthOptions,
) -> Result<Draw, DrawsError> {
    let mut opts = base.clone();
    opts.seed = meta.seed;
    opts.build.seed = meta.seed;
    let synth_err = |source| DrawsError::Synth {
        index: meta.index,
        seed: meta.seed,
        source,
    };
    // synth's summary already measures the model `train` fits (the same rows, the same fit)
    let summary = dataset::synth(arena, arena_path, d, &opts).map_err(synth_err)?;
    let training = d.join("training.csv");
    let model_path = d.join("model.json");
    let model_err = |source| DrawsError::Model {
        index: meta.index,
        path: model_path.clone(),
        source,
    };
    let (x, dim, y) = crate::gp::io::read_training_csv(&training).map_err(model_err)?;
    let model = GpModel::fit(&x, dim, &y, &FitOptions::default()).map_err(model_err)?;
    model.save(&model_path).map_err(model_err)?;
    let path = d.join("draw.json");
    let mut text = serde_json::to_string_pretty(&meta).expect("serialisable");
    text.push('\n');
    write_atomic(&path, text.as_bytes()).map_err(|cause| DrawsError::Io {
        path: path.clone(),
        cause,
    })?;
    Ok(Draw {
        meta,
        dir: d.to_path_buf(),
        model: model_path,
        explains: summary.odour_explains,
    })
}

/// One (environment, start, controller) cell over the draws.
#[derive(Debug, Clone, Serialize)]
pub struct DrawCell {
    /// The environment's name.
    pub env: String,
    /// The paper's letter of the environment.
    pub env_letter: String,
    /// The start pose's index.
    pub start: usize,
    /// The start position, m.
    pub start_xy_m: [f64; 2],
    /// The controller.
    pub controller: String,
    /// Whether the controller uses the model (else it ran once, not once per draw).
    pub uses_model: bool,
    /// The rates over the draws (one draw for a controller that does not use the model).
    #[serde(flatten)]
    pub spread: Spread,
    /// The paper's figure for the cell, when its text gives one: (successes, trials).
    pub paper: Option<[u64; 2]>,
    /// Whether the paper's rate lies within the draws' range.
    pub paper_in_range: Option<bool>,
    /// For the GP: in how many draws its rate is above every other strategy's in this cell.
    pub above_strategies_in: Option<usize>,
    /// Mean and sd of the sinuosity index in the first draw.
    pub sinuosity_first_draw: Option<[f64; 2]>,
}

/// What the draws found.
#[derive(Debug, Clone, Serialize)]
pub struct DrawsResult {
    /// Always `cpt-arena-tunnel-draws`.
    pub format: &'static str,
    /// What the agent sensed.
    pub odour: OdourMode,
    /// Trials per cell and draw.
    pub trials: u64,
    /// The master seed.
    pub master_seed: u64,
    /// Every draw, with its model's own statistics.
    pub draws: Vec<Draw>,
    /// Every cell over the draws.
    pub cells: Vec<DrawCell>,
}

/// The `q`-quantile of sorted values, linear between order statistics (type 7).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Runs the tunnel experiment `spec` with each draw's model (`spec.model` and `spec.out` are
/// replaced per draw: `DRAW/tunnel/`), the model-free strategies only with the first, and
/// writes the table over the draws into `out`.
pub fn run_tunnel_draws(
    spec: &TunnelSpec,
    draws: Vec<Draw>,
    out: &Path,
    progress: &mut dyn FnMut(&str) -> Box<dyn BatchProgress>,
    stop: &AtomicBool,
) -> Result<DrawsResult, DrawsError> {
    let mut results: Vec<TunnelResult> = Vec::new();
    let mut first: Option<(TunnelPlan, Vec<Example>)> = None;
    for draw in &draws {
        let mut s = spec.clone();
        s.model = draw.model.clone();
        s.out = draw.dir.join("tunnel");
        let plan = TunnelPlan::new(s)?;
        let plan = if draw.meta.index == 0 {
            plan
        } else {
            plan.gp_only()
        };
        let mut labelled = |label: &str| progress(&format!("draw {} {label}", draw.meta.index));
        let (result, examples) = plan.run_with_examples(&mut labelled, stop)?;
        results.push(result);
        if first.is_none() {
            first = Some((plan, examples));
        }
    }
    let cells = aggregate(&results);
    let result = DrawsResult {
        format: "cpt-arena-tunnel-draws",
        odour: spec.odour,
        trials: spec.trials,
        master_seed: spec.master_seed,
        draws,
        cells,
    };
    write_result(&out.join("table.csv"), &draws_csv(&result))?;
    let mut json = serde_json::to_string_pretty(&result).expect("serialisable");
    json.push('\n');
    write_result(&out.join("summary.json"), json.as_bytes())?;
    if let Some((plan, examples)) = &first {
        let svg = draws_figure(&result, plan, examples);
        write_result(&out.join("tunnel.svg"), svg.as_bytes())?;
    }
    Ok(result)
}

/// Per cell (in draw 0's order): every draw's successes, their quantiles, the pooled rate.
fn aggregate(results: &[TunnelResult]) -> Vec<DrawCell> {
    let Some(base) = results.first() else {
        return Vec::new();
    };
    let mut cells: Vec<DrawCell> = base
        .cells
        .iter()
        .map(|c| {
            let same = |r: &&crate::experiment::tunnel::Cell| {
                r.env == c.env && r.start == c.start && r.controller == c.controller
            };
            let per: Vec<(u64, u64)> = results
                .iter()
                .filter_map(|r| r.cells.iter().find(same))
                .map(|r| (r.successes, r.n))
                .collect();
            let spread = Spread::of(&per);
            DrawCell {
                env: c.env.clone(),
                env_letter: c.env_letter.clone(),
                start: c.start,
                start_xy_m: c.start_xy_m,
                controller: c.controller.to_string(),
                uses_model: c.controller == "gp",
                paper: c.paper,
                paper_in_range: c
                    .paper
                    .map(|[pk, pn]| spread.contains(pk as f64 / pn as f64)),
                above_strategies_in: None,
                sinuosity_first_draw: c.sinuosity,
                spread,
            }
        })
        .collect();
    // The GP against every other strategy of its (environment, start), draw by draw.
    let others: Vec<(String, usize, f64)> = cells
        .iter()
        .filter(|c| !c.uses_model)
        .map(|c| (c.env.clone(), c.start, c.spread.rate(0)))
        .collect();
    for c in cells.iter_mut().filter(|c| c.uses_model) {
        let best_other = others
            .iter()
            .filter(|o| o.0 == c.env && o.1 == c.start)
            .map(|o| o.2)
            .fold(f64::NEG_INFINITY, f64::max);
        let above = (0..c.spread.successes.len())
            .filter(|&d| c.spread.rate(d) > best_other)
            .count();
        c.above_strategies_in = Some(above);
    }
    cells
}

/// `table.csv` over the draws: one row per cell (rates 0..1).
pub fn draws_csv(result: &DrawsResult) -> Vec<u8> {
    let head = ["env", "start", "x_m", "y_m", "controller"];
    let tail = [
        "paper_rate",
        "paper_in_range",
        "above_strategies_in",
        "successes_per_draw",
    ];
    let mut csv = crate::util::CsvText::new(head.into_iter().chain(SPREAD_COLUMNS).chain(tail));
    for c in &result.cells {
        let mut row = vec![
            c.env.clone(),
            c.start.to_string(),
            c.start_xy_m[0].to_string(),
            c.start_xy_m[1].to_string(),
            c.controller.clone(),
        ];
        row.extend(c.spread.csv_fields(result.trials));
        row.extend([
            c.paper.map_or(String::new(), |[k, n]| {
                format!("{:.4}", k as f64 / n as f64)
            }),
            c.paper_in_range.map_or(String::new(), |b| b.to_string()),
            c.above_strategies_in
                .map_or(String::new(), |k| k.to_string()),
            c.spread.per_draw(),
        ]);
        csv.row(row);
    }
    csv.into_string().into_bytes()
}

/// The figure: the pooled rate with its interval as the bar, one dot per draw, the paper's
/// figure as a marker; the map and paths of the first draw.
fn draws_figure(result: &DrawsResult, plan: &TunnelPlan, examples: &[Example]) -> String {
    let panels = plan.figure_panels(examples, |env| {
        result
            .cells
            .iter()
            .filter(|c| c.env == env.name)
            .map(|c| TunnelCellBars {
                start: c.start,
                controller: &c.controller,
                rate: c.spread.pooled_rate,
                rate_ci95: c.spread.pooled_ci95,
                paper: c.paper,
                sinuosity: c.sinuosity_first_draw,
                draws: (0..c.spread.successes.len())
                    .map(|d| c.spread.rate(d))
                    .collect(),
            })
            .collect()
    });
    tunnel_figure(
        result.trials,
        &format!(
            "{}; {} training draws (dots), pooled",
            result.odour.as_str(),
            result.draws.len()
        ),
        &panels,
    )
}

/// One controller of a rehearsal over the draws.
#[derive(Debug, Clone, Serialize)]
pub struct RehearsedDraws {
    /// The controller: `gp`, `pmoth`, `casting` or `external`.
    pub controller: String,
    /// The rates over the draws.
    #[serde(flatten)]
    pub spread: Spread,
    /// The paper's real-robot rate, when it ran this controller.
    pub paper_rate: Option<f64>,
    /// Whether the paper's rate lies within the draws' range.
    pub paper_in_range: Option<bool>,
}

/// A rehearsal over the draws: `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RehearsalDrawsResult {
    /// Always `cpt-arena-rehearsal-draws`.
    pub format: &'static str,
    /// Trials per controller and draw.
    pub trials: u64,
    /// The master seed.
    pub master_seed: u64,
    /// Every draw, with its model's own statistics.
    pub draws: Vec<Draw>,
    /// Every controller over the draws.
    pub controllers: Vec<RehearsedDraws>,
}

/// Rates over the draws: each draw's successes and trials, their quantiles and the pooled rate
/// (flattened into the cell's JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spread {
    /// Successes in each draw.
    pub successes: Vec<u64>,
    /// Trials counted in each draw.
    pub trials: Vec<u64>,
    /// Median rate over the draws.
    pub rate_median: f64,
    /// First quartile (linear between order statistics).
    pub rate_q1: f64,
    /// Third quartile.
    pub rate_q3: f64,
    /// Smallest rate.
    pub rate_min: f64,
    /// Largest rate.
    pub rate_max: f64,
    /// All draws' successes over all their trials.
    pub pooled_rate: f64,
    /// Its 95 % Wilson interval.
    pub pooled_ci95: [f64; 2],
}

impl Spread {
    /// The spread of `(successes, trials)` per draw.
    pub fn of(per: &[(u64, u64)]) -> Spread {
        let mut rates: Vec<f64> = per
            .iter()
            .map(|&(k, n)| if n > 0 { k as f64 / n as f64 } else { 0.0 })
            .collect();
        rates.sort_by(f64::total_cmp);
        let (k, n) = per.iter().fold((0, 0), |(a, b), &(k, n)| (a + k, b + n));
        let (lo, hi) = wilson_interval(k, n, Z_95);
        Spread {
            successes: per.iter().map(|p| p.0).collect(),
            trials: per.iter().map(|p| p.1).collect(),
            rate_median: quantile(&rates, 0.5),
            rate_q1: quantile(&rates, 0.25),
            rate_q3: quantile(&rates, 0.75),
            rate_min: rates.first().copied().unwrap_or(f64::NAN),
            rate_max: rates.last().copied().unwrap_or(f64::NAN),
            pooled_rate: if n > 0 { k as f64 / n as f64 } else { 0.0 },
            pooled_ci95: [lo, hi],
        }
    }

    /// Draw `d`'s rate.
    pub fn rate(&self, d: usize) -> f64 {
        if self.trials[d] > 0 {
            self.successes[d] as f64 / self.trials[d] as f64
        } else {
            0.0
        }
    }

    /// Whether `rate` lies within the draws' range.
    pub fn contains(&self, rate: f64) -> bool {
        (self.rate_min..=self.rate_max).contains(&rate)
    }

    /// The CSV columns of [`SPREAD_COLUMNS`].
    fn csv_fields(&self, trials_per_draw: u64) -> Vec<String> {
        let f4 = |v: f64| format!("{v:.4}");
        vec![
            self.successes.len().to_string(),
            trials_per_draw.to_string(),
            f4(self.rate_median),
            f4(self.rate_q1),
            f4(self.rate_q3),
            f4(self.rate_min),
            f4(self.rate_max),
            self.successes.iter().sum::<u64>().to_string(),
            self.trials.iter().sum::<u64>().to_string(),
            f4(self.pooled_rate),
            f4(self.pooled_ci95[0]),
            f4(self.pooled_ci95[1]),
        ]
    }

    /// Successes per draw, space-separated (the last CSV column).
    fn per_draw(&self) -> String {
        self.successes
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// The CSV columns a [`Spread`] writes, in order.
const SPREAD_COLUMNS: [&str; 12] = [
    "draws",
    "trials_per_draw",
    "rate_median",
    "rate_q1",
    "rate_q3",
    "rate_min",
    "rate_max",
    "pooled_successes",
    "pooled_trials",
    "pooled_rate",
    "pooled_ci_low",
    "pooled_ci_high",
];

/// Runs the rehearsal `spec` once per draw, with the draw's model (`spec.model` and `spec.out`
/// replaced: `DRAW/rehearsal/`, a normal rehearsal directory with its figure), and writes the
/// table over the draws (`table.csv`, `summary.json`) into `out`. Every controller runs in
/// every draw (the GP against P-Moth on the same seeds, as a single rehearsal does).
pub fn run_rehearsal_draws(
    spec: &crate::experiment::rehearse::RehearsalSpec,
    draws: Vec<Draw>,
    out: &Path,
    stop: std::sync::Arc<AtomicBool>,
    progress: &mut dyn BatchProgress,
) -> Result<
    (
        RehearsalDrawsResult,
        Vec<crate::experiment::rehearse::Rehearsal>,
    ),
    RehearsalDrawsError,
> {
    use crate::experiment::rehearse::RehearsalPlan;
    let mut rehearsals = Vec::new();
    for draw in &draws {
        let mut s = spec.clone();
        s.model = Some(draw.model.clone());
        s.out = draw.dir.join("rehearsal");
        let plan = RehearsalPlan::new(s)?.with_interrupt(stop.clone());
        rehearsals.push(plan.run(progress, &stop)?);
    }
    let controllers: Vec<RehearsedDraws> = rehearsals
        .first()
        .map(|r| r.results.as_slice())
        .unwrap_or_default()
        .iter()
        .map(|r0| {
            let per: Vec<(u64, u64)> = rehearsals
                .iter()
                .filter_map(|r| r.results.iter().find(|x| x.controller == r0.controller))
                .map(|x| (x.summary.successes, x.summary.n))
                .collect();
            let spread = Spread::of(&per);
            let paper_rate = r0.reference.map(|p| p.rate);
            RehearsedDraws {
                controller: r0.controller.to_string(),
                paper_rate,
                paper_in_range: paper_rate.map(|p| spread.contains(p)),
                spread,
            }
        })
        .collect();
    let result = RehearsalDrawsResult {
        format: "cpt-arena-rehearsal-draws",
        trials: spec.trials,
        master_seed: spec.master_seed,
        draws,
        controllers,
    };
    let tail = ["paper_rate", "paper_in_range", "successes_per_draw"];
    let mut csv = crate::util::CsvText::new(
        std::iter::once("controller")
            .chain(SPREAD_COLUMNS)
            .chain(tail),
    );
    for c in &result.controllers {
        let mut row = vec![c.controller.clone()];
        row.extend(c.spread.csv_fields(result.trials));
        row.extend([
            c.paper_rate.map_or(String::new(), |p| format!("{p:.4}")),
            c.paper_in_range.map_or(String::new(), |b| b.to_string()),
            c.spread.per_draw(),
        ]);
        csv.row(row);
    }
    write_result(&out.join("table.csv"), csv.into_string().as_bytes())?;
    let mut json = serde_json::to_string_pretty(&result).expect("serialisable");
    json.push('\n');
    write_result(&out.join("summary.json"), json.as_bytes())?;
    // The figure over the draws: each controller's median rate, its quartiles as the whisker,
    // one dot per draw, and the reference's rate as the marker.
    let bars: Vec<crate::report::svg::RateBar> = result
        .controllers
        .iter()
        .map(|c| crate::report::svg::RateBar {
            label: c.controller.clone(),
            rate: c.spread.rate_median,
            low: c.spread.rate_q1,
            high: c.spread.rate_q3,
            reference: c.paper_rate.map(|r| ("reference".to_string(), r)),
            dots: c
                .spread
                .successes
                .iter()
                .zip(&c.spread.trials)
                .map(|(&k, &n)| if n == 0 { 0.0 } else { k as f64 / n as f64 })
                .collect(),
        })
        .collect();
    let svg = crate::report::svg::rate_bars_svg(
        &format!(
            "success rate over {} draws, {} trials each: median, quartiles, one dot per draw",
            result.draws.len(),
            result.trials
        ),
        &bars,
    );
    write_result(&out.join("rehearsal.svg"), svg.as_bytes())?;
    Ok((result, rehearsals))
}

/// Why a rehearsal over the draws could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RehearsalDrawsError {
    /// A draw's rehearsal failed or was interrupted.
    #[error(transparent)]
    Rehearsal(#[from] crate::experiment::rehearse::RehearsalError),
    /// An output could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}
