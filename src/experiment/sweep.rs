//! Sweeps: the same batch (same seeds) at every point of a grid of displacement scales and,
//! optionally, of one file parameter (`robot.KEY` in the robot TOML or `arena.KEY` in the arena
//! file, KEY a dotted TOML path such as `robot.motor.mismatch` or `arena.wind.speed_mps`).
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::batch::{
    BatchError, BatchOptions, BatchProgress, Experiment, ROW_BYTES_ESTIMATE, Shard, Summary,
    run_batch,
};
use super::limits::{LimitError, check_jobs, check_trials, check_work};
use super::{BodySpec, ControllerSpec, Setup, SetupError};
use crate::report::svg::{RateSeries, rate_chart_svg};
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
    /// are kept).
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
                Shard::WHOLE,
            );
            let summary = run_batch(&setup, &experiment, &point_dir, &options, progress, stop)?;
            points.push(SweepPoint {
                scale: setup.displacement_scale,
                value,
                dir: point_dir,
                summary,
            });
        }
        let sweep = Sweep {
            key: spec.param.as_ref().map(|p| p.key.clone()),
            points,
        };
        write_result(&dir.join("sweep.csv"), &sweep.csv())?;
        write_result(&dir.join("sweep.svg"), self.chart(&sweep).as_bytes())?;
        Ok(sweep)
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
                            (spec.arena.clone(), dest)
                        } else {
                            let key = p.key.strip_prefix("arena.").expect("checked at parse");
                            let dest = point_dir.join("arena.toml");
                            write_with(&spec.arena, key, v, &dest, None)?;
                            (dest, spec.robot.clone())
                        }
                    }
                    _ => (spec.arena.clone(), spec.robot.clone()),
                };
                let body = match &spec.agent {
                    Some(agent) => BodySpec::Point(agent.clone()),
                    None => BodySpec::Robot(&robot),
                };
                let mut setup = Setup::builder(&arena)
                    .body(body)
                    .controller_spec(&spec.controller)
                    .model(self.model.as_deref())
                    .scale(scale)
                    .build()?;
                if let Some(stop) = &self.interrupt {
                    setup = setup.with_interrupt(stop.clone());
                }
                setups.push((setup, value.cloned(), point_dir));
            }
        }
        Ok(setups)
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
            let (x, label) = if against_param {
                let v: f64 = p.value.as_deref().unwrap_or("0").parse().unwrap_or(0.0);
                (v, format!("scale {}", p.scale))
            } else {
                (
                    p.scale,
                    p.value
                        .as_ref()
                        .map_or(spec.controller.as_str().to_string(), |v| {
                            format!("{} = {v}", key.unwrap_or(""))
                        }),
                )
            };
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
        rate_chart_svg(
            &format!(
                "{} in {}: success rate, {} trials per point, 95 % Wilson intervals",
                spec.controller.as_str(),
                spec.arena.display(),
                spec.trials
            ),
            &x_label,
            &series,
        )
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
    /// time_to_source_median_s`, one row per point (rates to 6 decimals, the median time to
    /// source in s to 3, empty without successes).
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
        ]);
        for (k, p) in self.points.iter().enumerate() {
            let s = &p.summary;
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
            ]);
        }
        csv.into_bytes()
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
        }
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
            Some("0,10,robot.motor.mismatch,0.9,10,0,0.500000,0.200000,0.800000,2.500")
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
