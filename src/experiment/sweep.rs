//! Sweeps: the same batch (same seeds) at every point of a grid of displacement scales and,
//! optionally, of one file parameter (`robot.KEY` in the robot TOML or `arena.KEY` in the arena
//! file, KEY a dotted TOML path such as `robot.motor.mismatch` or `arena.wind.speed_mps`).
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::batch::{
    BatchError, BatchOptions, BatchProgress, Experiment, MergeError, ROW_BYTES_ESTIMATE, Shard,
    Summary, merge_shards, run_batch,
};
use super::limits::{LimitError, check_jobs, check_trials, check_work};
use super::{BodySpec, ControllerSpec, Setup, SetupError};
use crate::report::svg::{ChartMark, RateSeries, rate_chart_svg, side_by_side, value_chart_svg};
use crate::stats::mcnemar_exact_worse;
use crate::trial::PointAgent;
use crate::util::{CsvText, OutputDirError, WriteError, write_result};

/// A swept file parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// `robot.` or `arena.` followed by a dotted TOML path.
    pub key: String,
    /// The values to try, as written on the command line (a number, `true`/`false`, or text).
    pub values: Vec<String>,
}

impl std::str::FromStr for Param {
    type Err = String;
    fn from_str(s: &str) -> Result<Param, String> {
        let (key, values) = s
            .split_once('=')
            .ok_or_else(|| format!("expected KEY=V1,V2,..., got `{s}`"))?;
        let key = key.trim().to_string();
        if !(key.starts_with("robot.") || key.starts_with("arena.")) || key.ends_with('.') {
            return Err(format!(
                "`{key}`: a swept key starts with `robot.` (the robot TOML) or `arena.` (the arena file), e.g. robot.motor.mismatch"
            ));
        }
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
        if values.iter().any(|v| v.is_empty()) {
            return Err(format!("`{s}`: empty value in the list"));
        }
        Ok(Param { key, values })
    }
}

/// One point of a sweep and its result.
#[derive(Debug, Clone)]
pub struct SweepPoint {
    /// The displacement scale at this point (dimensionless).
    pub scale: f64,
    /// The swept parameter's value at this point.
    pub value: Option<String>,
    /// The point's batch directory (`points/pNNN` under the sweep's directory).
    pub dir: PathBuf,
    /// The point's batch summary.
    pub summary: Summary,
    /// Each trial's success, by trial index (None for a trial that ended in an error): what
    /// McNemar's test pairs between two points on the same seeds.
    pub successes_by_trial: Vec<Option<bool>>,
}

/// What a sweep chooses its point by (`sweep --objective`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Objective {
    /// The highest success rate; among equal rates, the shorter median time to source.
    #[default]
    Rate,
    /// The shortest median time to source among the points with a success; among equal times,
    /// the higher rate.
    Time,
    /// The shortest median time to source among the points whose rate is not significantly
    /// below the best rate's (McNemar's exact one-sided test on the same seeds, at 0.05).
    Both,
}

impl Objective {
    /// The name on the command line and in `best.json`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Objective::Rate => "rate",
            Objective::Time => "time",
            Objective::Both => "both",
        }
    }
}

impl std::str::FromStr for Objective {
    type Err = String;
    fn from_str(s: &str) -> Result<Objective, String> {
        [Objective::Rate, Objective::Time, Objective::Both]
            .into_iter()
            .find(|o| o.as_str() == s)
            .ok_or_else(|| format!("unknown objective `{s}` (choose rate, time or both)"))
    }
}

/// The significance level of the `both` objective's test against the best rate.
pub const BOTH_ALPHA: f64 = 0.05;

/// McNemar's exact test between two points on the same seeds: (trials only `a` solved, trials
/// only `b` solved, the two-sided p-value). Trials that ended in an error on either side are
/// left out.
pub fn mcnemar_between(a: &SweepPoint, b: &SweepPoint) -> (u64, u64, f64) {
    let (mut only_a, mut only_b) = (0, 0);
    for (x, y) in a.successes_by_trial.iter().zip(&b.successes_by_trial) {
        match (x, y) {
            (Some(true), Some(false)) => only_a += 1,
            (Some(false), Some(true)) => only_b += 1,
            _ => {}
        }
    }
    let one_sided = mcnemar_exact_worse(only_a, only_b).min(mcnemar_exact_worse(only_b, only_a));
    (only_a, only_b, (2.0 * one_sided).min(1.0))
}

/// The point a sweep chose, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Index in [`Sweep::points`].
    pub best: usize,
    /// What it was chosen by.
    pub objective: Objective,
    /// The rule that chose it, in words.
    pub why: String,
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The trial count or the thread count is out of range, or the work is too much.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// A `--scale` that is not a positive number; holds it.
    #[error("--scale: every scale must be a positive number, got {0}")]
    Scale(f64),
    /// A scale or parameter value given twice: the same point would run twice on the same
    /// seeds (a typo, most likely).
    #[error("{flag}: {value} is given twice; every point of a sweep must differ")]
    Repeated {
        /// `--scale` or `--param KEY`.
        flag: String,
        /// The repeated value, as given.
        value: String,
    },
    /// The output directory cannot take the rows.
    #[error(transparent)]
    OutputDir(#[from] OutputDirError),
    /// `sweep.csv` or `sweep.svg` could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A point's experiment could not be set up (its files, scale or model).
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A point's batch failed or was interrupted.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// A point's shards could not be merged.
    #[error("merging the shards of {}", dir.display())]
    Merge {
        /// The merged point's directory.
        dir: PathBuf,
        /// What went wrong.
        #[source]
        source: MergeError,
    },
    /// The swept parameter could not be written into a copy of its file.
    #[error("{}: {problem}", path.display())]
    Param {
        /// The file the parameter was to be set in.
        path: PathBuf,
        /// What went wrong.
        problem: String,
    },
}

/// Whether two swept values are the same setting: the same number however written (`1`,
/// `1.0`, `1e0`), else the same TOML value.
fn same_value(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => toml_value(a) == toml_value(b),
    }
}

fn toml_value(text: &str) -> toml::Value {
    if let Ok(i) = text.parse::<i64>() {
        toml::Value::Integer(i)
    } else if let Ok(f) = text.parse::<f64>() {
        toml::Value::Float(f)
    } else if let Ok(b) = text.parse::<bool>() {
        toml::Value::Boolean(b)
    } else {
        toml::Value::String(text.to_string())
    }
}

/// Writes a copy of `source` with `path` (dotted) set to `value` into `dest`; for a robot TOML
/// the `urdf` key is pinned to the original URDF so the copy still finds it.
fn write_with(
    source: &Path,
    dotted: &str,
    value: &str,
    dest: &Path,
    urdf: Option<&Path>,
) -> Result<(), SweepError> {
    let bad = |problem: String| SweepError::Param {
        path: source.to_path_buf(),
        problem,
    };
    let text = crate::util::read_input(source).map_err(|e| bad(e.to_string()))?;
    let mut table: toml::Table = text.parse().map_err(|e| bad(format!("{e}")))?;
    let parts: Vec<&str> = dotted.split('.').collect();
    let mut node = &mut table;
    for p in &parts[..parts.len() - 1] {
        node = node
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| bad(format!("`{dotted}`: `{p}` is not a table")))?;
    }
    node.insert(parts[parts.len() - 1].to_string(), toml_value(value));
    if let Some(u) = urdf {
        let abs = std::fs::canonicalize(u).map_err(|e| bad(format!("{}: {e}", u.display())))?;
        table.insert(
            "urdf".into(),
            toml::Value::String(abs.display().to_string()),
        );
    }
    let out = toml::to_string_pretty(&table).map_err(|e| bad(e.to_string()))?;
    if let Some(parent) = dest.parent() {
        std::fs::create_dir_all(parent).map_err(|e| bad(e.to_string()))?;
    }
    crate::util::write_atomic(dest, out.as_bytes())
        .map_err(|e| bad(format!("{}: {e}", dest.display())))
}

/// The inputs of one sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// The arena file.
    pub arena: PathBuf,
    /// The robot URDF (its TOML beside it) or robot TOML.
    pub robot: PathBuf,
    /// The moth-scale point agent, when it replaces the robot (`robot.KEY` cannot be swept).
    pub agent: Option<PointAgent>,
    /// The controller run at every point (a built-in one or an external program).
    pub controller: ControllerSpec,
    /// The GP model file (gp controller; None: the shipped [`super::DEFAULT_MODEL`]).
    pub model: Option<PathBuf>,
    /// Displacement scales to sweep (empty: the robot file's).
    pub scales: Vec<f64>,
    /// The file parameter swept with every scale, if any (points are scales x values).
    pub param: Option<Param>,
    /// Trials per point.
    pub trials: u64,
    /// The master seed, the same at every point (so the points differ only by the sweep).
    pub master_seed: u64,
    /// Worker threads (None: all cores).
    pub jobs: Option<usize>,
    /// What the best point is chosen by.
    pub objective: Objective,
    /// Run only this shard of every point's trials ([`Shard::WHOLE`]: all of them). A shard
    /// writes no table: merge the shards' directories with [`SweepPlan::merge_shards`], then
    /// run the whole sweep, which finds every point finished and writes the table.
    pub shard: Shard,
    /// Where the shard came from when a job array gave it, in words (each point's
    /// `experiment.json` `shard_from`).
    pub shard_from: Option<String>,
}

/// A sweep whose flags are checked and whose cost is estimated, ready to run.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    spec: SweepSpec,
    model: Option<PathBuf>,
    jobs: usize,
    warning: Option<String>,
    interrupt: Option<std::sync::Arc<AtomicBool>>,
}

/// The file a sweep writes its chosen point to.
pub const BEST_FILE: &str = "best.json";

/// A finished sweep: its points in order (scales outer, parameter values inner).
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The swept file parameter's key (`robot.KEY` or `arena.KEY`), if one was swept.
    pub key: Option<String>,
    /// The points and their batch summaries.
    pub points: Vec<SweepPoint>,
}

/// The best point of a sweep and how far ahead of the next best it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranking {
    /// Index (in [`Sweep::points`]) of the point with the highest success rate (the first of
    /// those tied).
    pub best: usize,
    /// Index of the next best point; None when the sweep has one point.
    pub next: Option<usize>,
    /// The best rate minus the next best's, 0..1 (0 with one point).
    pub margin: f64,
    /// True when the two points' 95 % intervals overlap: more trials are needed to tell them
    /// apart.
    pub intervals_overlap: bool,
}

impl SweepPlan {
    /// Checks the trial count, every scale (a positive number) and the thread count, then
    /// estimates the cost of every point's trials from the base arena.
    ///
    /// # Errors
    /// A trial count of 0 or above [`super::limits::MAX_TRIALS`], a scale that is not a
    /// positive number, `jobs` outside 1 to [`super::limits::MAX_JOBS`], an unreadable arena,
    /// and refused work.
    pub fn new(spec: SweepSpec) -> Result<SweepPlan, SweepError> {
        check_trials(spec.trials)?;
        for (i, &s) in spec.scales.iter().enumerate() {
            super::check_scale(s).map_err(|e| SweepError::Scale(e.0))?;
            if spec.scales[..i].contains(&s) {
                return Err(SweepError::Repeated {
                    flag: "--scale".into(),
                    value: s.to_string(),
                });
            }
        }
        if let Some(p) = &spec.param {
            for (i, v) in p.values.iter().enumerate() {
                // the same TOML value, however it is written (0.1 and 0.10)
                if p.values[..i].iter().any(|w| same_value(w, v)) {
                    return Err(SweepError::Repeated {
                        flag: format!("--param {}", p.key),
                        value: v.clone(),
                    });
                }
            }
        }
        let jobs = check_jobs(spec.jobs)?;
        let model = spec.model.clone();
        // The cost (from the base arena) of every point's trials.
        let rows = spec.trials.saturating_mul(spec.scales.len().max(1) as u64);
        let base = crate::arena::Arena::load(&spec.arena).map_err(SetupError::from)?;
        let warning = check_work(&base, rows, jobs, &format!("{rows} trials"))?;
        Ok(SweepPlan {
            spec,
            model,
            jobs,
            warning,
            interrupt: None,
        })
    }

    /// An external program's tick that waits fails at once when `stop` is raised
    /// ([`Setup::with_interrupt`]); pass the flag given to [`SweepPlan::run`].
    pub fn with_interrupt(mut self, stop: std::sync::Arc<AtomicBool>) -> SweepPlan {
        self.interrupt = Some(stop);
        self
    }

    /// A line to show before running when the work will take long (with its estimate).
    pub fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// Checks that `dir` can take the rows, runs one batch per point in `dir/points/pNNN` on
    /// the same seeds (finished points are reused; every point is loaded before any trial
    /// runs, so a bad point is refused first), then writes `dir/sweep.csv` ([`Sweep::csv`])
    /// and `dir/sweep.svg` (the success rate against the scale, or against the parameter).
    /// `progress` hears of each point's batch in turn; `stop` interrupts (the finished trials
    /// are kept). A shard ([`SweepSpec::shard`]) runs its trials of every point and writes no
    /// table: its points' summaries are the shard's.
    ///
    /// # Errors
    /// An unwritable `dir`, a point that cannot be set up, a failed or interrupted batch, and
    /// an output that cannot be written.
    pub fn run(
        &self,
        dir: &Path,
        progress: &mut dyn BatchProgress,
        stop: &AtomicBool,
    ) -> Result<Sweep, SweepError> {
        let spec = &self.spec;
        let rows = spec.trials.saturating_mul(spec.scales.len().max(1) as u64);
        // Before any trial: room for every point's rows (each point's batch probes its own too).
        crate::util::probe_output_dir(dir, rows.saturating_mul(ROW_BYTES_ESTIMATE))?;
        let setups = self.load_points(dir)?;
        let options = BatchOptions {
            jobs: self.jobs,
            resume: true,
            record: false,
        };
        let mut points = Vec::new();
        for (setup, value, point_dir) in setups {
            let experiment = Experiment::new(
                setup.inputs.clone(),
                spec.master_seed,
                spec.trials,
                spec.shard,
            )
            .with_shard_from(spec.shard_from.clone());
            let summary = run_batch(&setup, &experiment, &point_dir, &options, progress, stop)?;
            let (_, mut rows) = super::batch::read_batch(&point_dir)?;
            rows.sort_by_key(|r| r.index);
            let successes_by_trial = rows
                .iter()
                .map(|r| {
                    (!r.outcome.is_error()).then_some(r.outcome == crate::trial::Outcome::Success)
                })
                .collect();
            points.push(SweepPoint {
                scale: setup.displacement_scale,
                value,
                dir: point_dir,
                summary,
                successes_by_trial,
            });
        }
        let sweep = Sweep {
            key: spec.param.as_ref().map(|p| p.key.clone()),
            points,
        };
        // A shard's points are parts of batches: the table waits for the merge.
        if spec.shard != Shard::WHOLE {
            return Ok(sweep);
        }
        write_result(&dir.join("sweep.csv"), &sweep.csv())?;
        write_result(&dir.join("sweep.svg"), self.chart(&sweep).as_bytes())?;
        if let Some(choice) = sweep.choose(spec.objective) {
            let json = self.best_json(&sweep, &choice);
            write_result(&dir.join(BEST_FILE), format!("{json}\n").as_bytes())?;
        }
        Ok(sweep)
    }

    /// Merges, point by point, the directories of the shards of one sweep (each written by a
    /// run with [`SweepSpec::shard`], on the same flags) into `dir/points/pNNN`; running the
    /// whole sweep in `dir` afterwards finds every point finished and writes the table, the
    /// same bytes as one machine's sweep. A point already merged into `dir` is kept, so a merge
    /// that stopped at an unfinished shard can be run again once the shard is finished.
    ///
    /// # Errors
    /// A shard directory that is missing a point, is unfinished or belongs to another sweep
    /// (as [`merge_shards`] refuses it), every unfinished, torn or missing shard of the first
    /// point that has one named at once.
    pub fn merge_shards(&self, dir: &Path, shard_roots: &[PathBuf]) -> Result<(), SweepError> {
        let points =
            self.spec.scales.len().max(1) * self.spec.param.as_ref().map_or(1, |p| p.values.len());
        for k in 0..points {
            let point = Path::new("points").join(format!("p{k:03}"));
            let out = dir.join(&point);
            if out.join("experiment.json").exists() {
                continue;
            }
            let dirs: Vec<PathBuf> = shard_roots.iter().map(|r| r.join(&point)).collect();
            merge_shards(&dirs, &out).map_err(|source| SweepError::Merge { dir: out, source })?;
        }
        Ok(())
    }

    /// The one line that applies a sweep's point: the robot file's key for a scale or a
    /// `robot.` parameter, the arena file's for an `arena.` parameter.
    pub fn apply_line(&self, sweep: &Sweep, point: &SweepPoint) -> String {
        let spec = &self.spec;
        let robot_toml = match &spec.agent {
            None => crate::robot::Robot::load(&spec.robot)
                .map(|r| r.params_path.display().to_string())
                .unwrap_or_else(|_| spec.robot.display().to_string()),
            Some(_) => String::new(),
        };
        let mut parts = Vec::new();
        if !spec.scales.is_empty() {
            parts.push(if spec.agent.is_some() {
                format!("pass `--scale {}`", point.scale)
            } else {
                format!(
                    "set `displacement_scale = {}` in {robot_toml} (or pass `--scale {}`)",
                    point.scale, point.scale
                )
            });
        }
        if let (Some(key), Some(value)) = (&sweep.key, &point.value) {
            let (file, dotted) = match key.strip_prefix("robot.") {
                Some(k) => (robot_toml.clone(), k),
                None => (
                    spec.arena.display().to_string(),
                    key.strip_prefix("arena.").unwrap_or(key),
                ),
            };
            let place = match dotted.rsplit_once('.') {
                Some((table, leaf)) => format!("`{leaf} = {value}` in `[{table}]` of {file}"),
                None => format!("`{dotted} = {value}` in {file}"),
            };
            parts.push(format!("set {place}"));
        }
        if parts.is_empty() {
            "nothing to change: the sweep ran the files as they are".into()
        } else {
            parts.join("; and ")
        }
    }

    /// `best.json`: the chosen point, its setting, rate, interval, median time to source, why
    /// it was chosen, and the line that applies it.
    fn best_json(&self, sweep: &Sweep, choice: &Choice) -> String {
        let p = &sweep.points[choice.best];
        let s = &p.summary;
        let value = serde_json::json!({
            "format": "cpt-arena-sweep-best",
            "version": 1,
            "objective": choice.objective.as_str(),
            "why": choice.why,
            "point": choice.best,
            "setting": sweep.label(p),
            "scale": p.scale,
            "param": sweep.key,
            "value": p.value,
            "n": s.n,
            "successes": s.successes,
            "rate": s.rate,
            "rate_ci95": s.rate_ci95,
            "time_to_source_median_s": s.time_to_source_s.as_ref().map(|q| q.median),
            "dir": p.dir.display().to_string(),
            "apply": self.apply_line(sweep, p),
        });
        serde_json::to_string_pretty(&value).expect("a JSON value serialises")
    }

    /// The scales worth marking on the chart: the robot file's and the one derived from its
    /// speeds (docs/MODELS.md section 9), when the body is a robot.
    fn marks(&self) -> Vec<ChartMark> {
        let spec = &self.spec;
        if spec.agent.is_some() || spec.scales.is_empty() {
            return Vec::new();
        }
        let (Ok(robot), Ok(arena)) = (
            crate::robot::Robot::load(&spec.robot),
            crate::arena::Arena::load(&spec.arena),
        ) else {
            return Vec::new();
        };
        let derived = crate::trial::derived_displacement_scale(&robot, arena.steps.control_s);
        let file = robot.params.displacement_scale;
        let mut marks = vec![ChartMark {
            x: derived,
            label: format!("derived {derived:.1}"),
        }];
        if (file - derived).abs() > 0.01 * derived {
            marks.push(ChartMark {
                x: file,
                label: format!("robot file {file}"),
            });
        }
        marks
    }

    /// Every point's setup, value and directory, loaded before any trial runs.
    fn load_points(&self, dir: &Path) -> Result<Vec<(Setup, Option<String>, PathBuf)>, SweepError> {
        let spec = &self.spec;
        let scales: Vec<Option<f64>> = if spec.scales.is_empty() {
            vec![None]
        } else {
            spec.scales.iter().copied().map(Some).collect()
        };
        let values: Vec<Option<&String>> = match &spec.param {
            Some(p) => p.values.iter().map(Some).collect(),
            None => vec![None],
        };
        let mut setups = Vec::new();
        for scale in scales {
            for value in &values {
                let k = setups.len();
                let point_dir = dir.join("points").join(format!("p{k:03}"));
                // The file a swept value is written into a copy of, and that copy.
                let mut swept: Option<(PathBuf, PathBuf)> = None;
                let (arena, robot) = match (&spec.param, value) {
                    (Some(p), Some(v)) => {
                        if let Some(key) = p.key.strip_prefix("robot.") {
                            if spec.agent.is_some() {
                                return Err(SweepError::Param {
                                    path: spec.robot.clone(),
                                    problem: format!(
                                        "`{}`: the point agent has no robot file to sweep; sweep an arena.KEY instead",
                                        p.key
                                    ),
                                });
                            }
                            let robot =
                                crate::robot::Robot::load(&spec.robot).map_err(SetupError::from)?;
                            let dest = point_dir.join("robot.toml");
                            write_with(&robot.params_path, key, v, &dest, Some(&robot.urdf_path))?;
                            swept = Some((robot.params_path.clone(), dest.clone()));
                            (spec.arena.clone(), dest)
                        } else {
                            let key = p.key.strip_prefix("arena.").expect("checked at parse");
                            let dest = point_dir.join("arena.toml");
                            write_with(&spec.arena, key, v, &dest, None)?;
                            swept = Some((spec.arena.clone(), dest.clone()));
                            (dest, spec.robot.clone())
                        }
                    }
                    _ => (spec.arena.clone(), spec.robot.clone()),
                };
                let body = match &spec.agent {
                    Some(agent) => BodySpec::Point(agent.clone()),
                    None => BodySpec::Robot(&robot),
                };
                // Every point takes the first point's prepared model (the same file): one
                // eigendecomposition per sweep, not one per point.
                let built = Setup::builder(&arena)
                    .body(body)
                    .controller_spec(&spec.controller)
                    .model(self.model.as_deref())
                    .sharing_model_of(setups.first().map(|(s, _, _)| s))
                    .scale(scale)
                    .build();
                // A value (or a key) the file refuses is the flag's fault: name the flag and
                // the user's file, not the generated copy.
                let mut setup = match (built, &swept, &spec.param, value) {
                    (Ok(setup), ..) => setup,
                    (Err(e), Some((original, copy)), Some(p), Some(v)) => {
                        let why = e
                            .to_string()
                            .replace(&copy.display().to_string(), "the swept copy");
                        return Err(SweepError::Param {
                            path: original.clone(),
                            problem: format!("`--param {}` = {v} is refused: {why}", p.key),
                        });
                    }
                    (Err(e), ..) => return Err(e.into()),
                };
                if let Some(stop) = &self.interrupt {
                    setup = setup.with_interrupt(stop.clone());
                }
                setups.push((setup, value.cloned(), point_dir));
            }
        }
        self.check_param_reaches_the_simulation(&setups)?;
        Ok(setups)
    }

    /// Refuses a swept key whose values load to the same simulated arena and body at the same
    /// scale (`robot.urdf`, which each copy pins to the original URDF; `arena.name`): its
    /// points would run identical trials under different names.
    fn check_param_reaches_the_simulation(
        &self,
        setups: &[(Setup, Option<String>, PathBuf)],
    ) -> Result<(), SweepError> {
        let Some(param) = &self.spec.param else {
            return Ok(());
        };
        let simulated = |s: &Setup| {
            let mut arena = (*s.arena).clone();
            arena.name.clear();
            arena.description.clear();
            arena.origin = None;
            let robot = s.robot().map(|r| {
                let mut params = r.params.clone();
                params.urdf = None;
                (params, r.geometry.clone())
            });
            (arena, robot)
        };
        for (i, (a, va, _)) in setups.iter().enumerate() {
            for (b, vb, _) in &setups[i + 1..] {
                if a.displacement_scale == b.displacement_scale && simulated(a) == simulated(b) {
                    let path = match param.key.strip_prefix("robot.") {
                        Some(_) => self.spec.robot.clone(),
                        None => self.spec.arena.clone(),
                    };
                    return Err(SweepError::Param {
                        path,
                        problem: format!(
                            "`--param {}`: the values {} and {} load to the same simulated arena and robot, so their points would run identical trials; sweep a key that reaches the simulation",
                            param.key,
                            va.as_deref().unwrap_or(""),
                            vb.as_deref().unwrap_or("")
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// `sweep.svg`: the success rate against the scale, one line per value of the parameter;
    /// against the parameter when it is numeric and at most one scale is swept.
    fn chart(&self, sweep: &Sweep) -> String {
        let spec = &self.spec;
        let key = sweep.key.as_deref();
        let numeric_param = sweep
            .points
            .iter()
            .all(|p| p.value.as_deref().is_none_or(|v| v.parse::<f64>().is_ok()));
        let against_param = spec.scales.len() <= 1 && key.is_some() && numeric_param;
        let mut series: Vec<RateSeries> = Vec::new();
        for p in &sweep.points {
            let (x, label) = self.position(p, against_param);
            let pt = (
                x,
                p.summary.rate,
                p.summary.rate_ci95[0],
                p.summary.rate_ci95[1],
            );
            match series.iter_mut().find(|s| s.label == label) {
                Some(s) => s.points.push(pt),
                None => series.push(RateSeries {
                    label,
                    points: vec![pt],
                }),
            }
        }
        let x_label = match key {
            Some(k) if against_param => k.to_string(),
            _ => "displacement scale (robot m per moth m)".to_string(),
        };
        let marks = if against_param {
            Vec::new()
        } else {
            self.marks()
        };
        let rates = rate_chart_svg(
            &format!(
                "{} in {}: success rate, {} trials per point, 95 % Wilson intervals",
                spec.controller.as_str(),
                spec.arena.display(),
                spec.trials
            ),
            &x_label,
            &series,
            &marks,
        );
        // The same points' median time to source (s) with its quartiles, over successes.
        let mut times: Vec<RateSeries> = series
            .iter()
            .map(|s| RateSeries {
                label: s.label.clone(),
                points: Vec::new(),
            })
            .collect();
        for p in &sweep.points {
            let (x, label) = self.position(p, against_param);
            let line = times.iter_mut().find(|t| t.label == label);
            if let (Some(q), Some(line)) = (p.summary.time_to_source_s.as_ref(), line) {
                line.points.push((x, q.median, q.q1, q.q3));
            }
        }
        let top = times
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.3))
            .fold(0.0, f64::max);
        // A top of five round steps (1, 2 or 5 times a power of ten).
        let step = if top > 0.0 {
            let raw = 1.1 * top / 5.0;
            let decade = 10f64.powf(raw.log10().floor());
            [1.0, 2.0, 5.0, 10.0]
                .into_iter()
                .map(|k| k * decade)
                .find(|&v| v >= raw)
                .unwrap_or(10.0 * decade)
        } else {
            0.2
        };
        let top = 5.0 * step;
        let times_svg = value_chart_svg(
            "median time to source, s (quartiles; successes only)",
            &x_label,
            &times,
            top,
            &|v| format!("{v:.0} s"),
            &marks,
        );
        side_by_side(&[rates, times_svg])
    }

    /// A point's place on the chart: its x and its series' label.
    fn position(&self, p: &SweepPoint, against_param: bool) -> (f64, String) {
        let spec = &self.spec;
        if against_param {
            let v: f64 = p.value.as_deref().unwrap_or("0").parse().unwrap_or(0.0);
            (v, format!("scale {}", p.scale))
        } else {
            (
                p.scale,
                p.value
                    .as_ref()
                    .map_or(spec.controller.as_str().to_string(), |v| {
                        format!(
                            "{} = {v}",
                            spec.param.as_ref().map_or("", |k| k.key.as_str())
                        )
                    }),
            )
        }
    }
}

impl Sweep {
    /// A point's setting in words: `scale S`, or `scale S with KEY = V`.
    pub fn label(&self, point: &SweepPoint) -> String {
        match (&point.value, &self.key) {
            (Some(v), Some(k)) => format!("scale {} with {k} = {v}", point.scale),
            _ => format!("scale {}", point.scale),
        }
    }

    /// `sweep.csv`: `point,scale,param,value,n,successes,rate,ci_low,ci_high,
    /// time_to_source_median_s,mcnemar_p_vs_previous`, one row per point (rates to 6 decimals,
    /// the median time to source in s to 3, empty without successes; the two-sided p of
    /// McNemar's exact test against the previous point on the same seeds, empty for the first).
    pub fn csv(&self) -> Vec<u8> {
        let mut csv = CsvText::new([
            "point",
            "scale",
            "param",
            "value",
            "n",
            "successes",
            "rate",
            "ci_low",
            "ci_high",
            "time_to_source_median_s",
            "mcnemar_p_vs_previous",
        ]);
        for (k, p) in self.points.iter().enumerate() {
            let s = &p.summary;
            let paired = k
                .checked_sub(1)
                .map(|j| mcnemar_between(&self.points[j], p).2);
            csv.row([
                k.to_string(),
                p.scale.to_string(),
                self.key.clone().unwrap_or_default(),
                p.value.clone().unwrap_or_default(),
                s.n.to_string(),
                s.successes.to_string(),
                format!("{:.6}", s.rate),
                format!("{:.6}", s.rate_ci95[0]),
                format!("{:.6}", s.rate_ci95[1]),
                s.time_to_source_s
                    .as_ref()
                    .map_or(String::new(), |q| format!("{:.3}", q.median)),
                paired.map_or(String::new(), |p| format!("{p:.6}")),
            ]);
        }
        csv.into_bytes()
    }

    /// The point `objective` chooses ([`Objective`]); None for a sweep without points.
    pub fn choose(&self, objective: Objective) -> Option<Choice> {
        let time = |k: usize| {
            self.points[k]
                .summary
                .time_to_source_s
                .as_ref()
                .map_or(f64::INFINITY, |q| q.median)
        };
        let rate = |k: usize| self.points[k].summary.rate;
        let by_rate = |a: &usize, b: &usize| {
            rate(*b)
                .total_cmp(&rate(*a))
                .then(time(*a).total_cmp(&time(*b)))
                .then(a.cmp(b))
        };
        let by_time = |a: &usize, b: &usize| {
            time(*a)
                .total_cmp(&time(*b))
                .then(rate(*b).total_cmp(&rate(*a)))
                .then(a.cmp(b))
        };
        let all: Vec<usize> = (0..self.points.len()).collect();
        let best_rate = *all.iter().min_by(|a, b| by_rate(a, b))?;
        let (best, why) = match objective {
            Objective::Rate => (
                best_rate,
                "the highest success rate (among equal rates, the shorter median time to source)"
                    .to_string(),
            ),
            Objective::Time => match all.iter().filter(|&&k| time(k).is_finite()).min_by(|a, b| by_time(a, b)) {
                Some(&k) => (
                    k,
                    "the shortest median time to source among the points with a success (among equal times, the higher rate)".to_string(),
                ),
                None => (
                    best_rate,
                    "no point had a success, so the highest rate (time cannot choose)".to_string(),
                ),
            },
            Objective::Both => {
                let tied: Vec<usize> = all
                    .iter()
                    .copied()
                    .filter(|&k| {
                        let (only_best, only_k, _) =
                            mcnemar_between(&self.points[best_rate], &self.points[k]);
                        k == best_rate || mcnemar_exact_worse(only_best, only_k) >= BOTH_ALPHA
                    })
                    .collect();
                let k = *tied
                    .iter()
                    .min_by(|a, b| by_time(a, b))
                    .unwrap_or(&best_rate);
                (
                    k,
                    format!(
                        "the shortest median time to source among the {} points whose rate is not significantly below the best (McNemar's exact one-sided test on the same seeds, alpha {BOTH_ALPHA})",
                        tied.len()
                    ),
                )
            }
        };
        Some(Choice {
            best,
            objective,
            why,
        })
    }

    /// The best point and the next best (by success rate, earlier points first among equals);
    /// None for a sweep without points.
    pub fn ranking(&self) -> Option<Ranking> {
        let mut order: Vec<usize> = (0..self.points.len()).collect();
        order.sort_by(|&a, &b| {
            self.points[b]
                .summary
                .rate
                .total_cmp(&self.points[a].summary.rate)
                .then(a.cmp(&b))
        });
        let best = *order.first()?;
        let next = order.get(1).copied();
        let (b, n) = (
            &self.points[best].summary,
            next.map(|k| &self.points[k].summary),
        );
        Some(Ranking {
            best,
            next,
            margin: n.map_or(0.0, |n| b.rate - n.rate),
            intervals_overlap: n.is_some_and(|n| b.rate_ci95[0] <= n.rate_ci95[1]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::batch::Quartiles;
    use crate::experiment::{ControllerKind, Inputs};
    use crate::util::InputFile;

    fn point(scale: f64, rate: f64, ci: [f64; 2]) -> SweepPoint {
        let file = |p: &str| InputFile {
            path: p.into(),
            sha256: "0".into(),
        };
        let inputs = Inputs {
            arena: file("a.toml"),
            robot_urdf: Some(file("r.urdf")),
            robot_toml: Some(file("r.toml")),
            agent: None,
            start_index: None,
            odour: None,
            external: None,
            controller: ControllerKind::Random.as_str().into(),
            model: None,
            displacement_scale: scale.to_string(),
        };
        let mut summary = Summary::of(&[], &Experiment::new(inputs, 0, 10, Shard::WHOLE));
        (summary.n, summary.rate, summary.rate_ci95) = (10, rate, ci);
        summary.time_to_source_s = Some(Quartiles {
            q1: 1.0,
            median: 2.5,
            q3: 4.0,
        });
        SweepPoint {
            scale,
            value: Some("0.9".into()),
            dir: PathBuf::new(),
            summary,
            successes_by_trial: Vec::new(),
        }
    }

    /// A point of `outcomes` (1 success, 0 failure) with median time `t` s.
    fn paired_point(scale: f64, outcomes: &[u8], t: Option<f64>) -> SweepPoint {
        let n = outcomes.len() as u64;
        let k = outcomes.iter().filter(|&&o| o == 1).count() as u64;
        let (lo, hi) = crate::stats::wilson_interval(k, n, crate::stats::Z_95);
        let mut p = point(scale, k as f64 / n as f64, [lo, hi]);
        p.summary.successes = k;
        p.summary.n = n;
        p.summary.time_to_source_s = t.map(|median| Quartiles {
            q1: median,
            median,
            q3: median,
        });
        p.successes_by_trial = outcomes.iter().map(|&o| Some(o == 1)).collect();
        p
    }

    #[test]
    fn each_objective_chooses_by_its_rule() {
        let sweep = Sweep {
            key: None,
            points: vec![
                // 8/10, slow
                paired_point(10.0, &[1, 1, 1, 1, 1, 1, 1, 1, 0, 0], Some(180.0)),
                // 8/10 too, faster: rate's tie is broken by time
                paired_point(20.0, &[1, 1, 1, 1, 1, 1, 1, 0, 1, 0], Some(60.0)),
                // 7/10, fastest, not significantly below 8/10 on the same seeds
                paired_point(30.0, &[1, 1, 1, 1, 1, 1, 1, 0, 0, 0], Some(40.0)),
                // 1/10, fastest of all, far below
                paired_point(40.0, &[0, 0, 0, 0, 0, 0, 0, 0, 0, 1], Some(20.0)),
            ],
        };
        assert_eq!(sweep.choose(Objective::Rate).unwrap().best, 1);
        assert_eq!(sweep.choose(Objective::Time).unwrap().best, 3);
        let both = sweep.choose(Objective::Both).unwrap();
        assert_eq!(both.best, 2, "{}", both.why);
        assert!(both.why.contains("3 points"), "{}", both.why);
        // Neighbours on the same seeds: 10 vs 20 differ in two trials, one each way.
        let (a, b, p) = mcnemar_between(&sweep.points[0], &sweep.points[1]);
        assert_eq!((a, b), (1, 1));
        assert!((p - 1.0).abs() < 1e-12);
        let csv = String::from_utf8(sweep.csv()).unwrap();
        assert!(csv.lines().nth(2).unwrap().ends_with(",1.000000"), "{csv}");
        assert!(
            Sweep {
                key: None,
                points: vec![]
            }
            .choose(Objective::Both)
            .is_none()
        );
    }

    #[test]
    fn the_best_point_is_the_first_of_the_highest_rates_and_overlap_is_reported() {
        let sweep = Sweep {
            key: Some("robot.motor.mismatch".into()),
            points: vec![
                point(10.0, 0.5, [0.2, 0.8]),
                point(20.0, 0.7, [0.4, 0.9]),
                point(30.0, 0.7, [0.4, 0.9]),
            ],
        };
        let r = sweep.ranking().unwrap();
        assert_eq!((r.best, r.next), (1, Some(2)));
        assert_eq!(r.margin, 0.0);
        assert!(r.intervals_overlap);
        assert_eq!(
            sweep.label(&sweep.points[0]),
            "scale 10 with robot.motor.mismatch = 0.9"
        );
        let csv = String::from_utf8(sweep.csv()).unwrap();
        assert_eq!(
            csv.lines().nth(1),
            Some("0,10,robot.motor.mismatch,0.9,10,0,0.500000,0.200000,0.800000,2.500,")
        );
        let one = Sweep {
            key: None,
            points: vec![point(20.0, 0.1, [0.0, 0.4])],
        };
        let r = one.ranking().unwrap();
        assert_eq!((r.best, r.next, r.intervals_overlap), (0, None, false));
        assert!(
            Sweep {
                key: None,
                points: vec![]
            }
            .ranking()
            .is_none()
        );
    }
}
