//! Batches of trials: parallel (rayon), resumable, shardable, byte-identical for any number of
//! threads (MODELS.md section 10).
//!
//! Layout of a batch directory:
//! - `experiment.json`: what the batch is (inputs and their hashes, master seed, trial count,
//!   shard, program version). Written first; a directory holding another experiment is refused.
//! - `trials.jsonl`: one row per finished trial, in index order, appended and flushed as soon as
//!   every earlier trial of the shard is done. Independent of `--jobs`.
//! - `timing.jsonl`: wall-clock seconds per trial (kept apart so `trials.jsonl` stays exact).
//! - `summary.json`: written at the end (see [`Summary`]).
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::stats::{Z_95, mean_sd, quartiles, rate, wilson_interval};
use super::{Inputs, Setup};
use crate::trial::{NumericalError, Outcome, TrialSeeds};
use crate::util::write_atomic;

/// One shard of a batch: trials I, I + K, I + 2K, ...
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// I: this shard's number, in `0..count`.
    pub index: u64,
    /// K: how many shards the batch is split into (at least 1).
    pub count: u64,
}

impl Shard {
    /// The whole batch as one shard (`0/1`).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// True when trial index `trial` belongs to this shard.
    pub fn contains(&self, trial: u64) -> bool {
        trial % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let (i, k) = s
            .split_once('/')
            .ok_or_else(|| format!("expected I/K (for example 0/4), got `{s}`"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| format!("`{i}` in `{s}` is not a whole number"))?;
        let count: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("`{k}` in `{s}` is not a whole number"))?;
        if count == 0 || index >= count {
            return Err(format!(
                "shard `{s}`: I must be in 0..K (shards are numbered from 0), K at least 1"
            ));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `experiment.json`: what a batch directory holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Experiment {
    /// The program that wrote it (`cpt-arena`).
    pub program: String,
    /// The program's version; a resume with another version is refused.
    pub version: String,
    /// The input files with their SHA-256, the controller and the displacement scale.
    pub inputs: Inputs,
    /// The master seed from which every trial's seeds are derived.
    pub master_seed: u64,
    /// Trials in the whole batch (all shards together).
    pub trials: u64,
    /// None for a whole batch (and for a merge of all its shards).
    pub shard: Option<Shard>,
}

impl Experiment {
    /// The record of a batch of `trials` trials of `inputs` under `master_seed`, run as `shard`
    /// (stored as `None` for [`Shard::WHOLE`]).
    pub fn new(inputs: Inputs, master_seed: u64, trials: u64, shard: Shard) -> Experiment {
        Experiment {
            program: env!("CARGO_PKG_NAME").into(),
            version: env!("CARGO_PKG_VERSION").into(),
            inputs,
            master_seed,
            trials,
            shard: (shard != Shard::WHOLE).then_some(shard),
        }
    }

    /// Trial indices this experiment covers, in order.
    pub fn indices(&self) -> impl Iterator<Item = u64> + '_ {
        let shard = self.shard.unwrap_or(Shard::WHOLE);
        (0..self.trials).filter(move |i| shard.contains(*i))
    }
}

/// Hashes of the inputs, repeated on every row so a row carries its own provenance.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RowInputs {
    /// SHA-256 of the arena file (hex).
    pub arena: String,
    /// SHA-256 of the robot URDF (hex).
    pub robot_urdf: String,
    /// SHA-256 of the robot TOML (hex).
    pub robot_toml: String,
    /// SHA-256 of the GP model file (hex; GP controller only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
}

/// One line of `trials.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// The trial's index in the batch (0, 1, 2, ...).
    pub index: u64,
    /// Which of the arena's `[[start]]` poses it began from.
    pub start_index: usize,
    /// Environment and controller seeds, derived from (master seed, index).
    pub seeds: TrialSeeds,
    /// How the trial ended.
    pub outcome: Outcome,
    /// Simulated time at which the source was reached, s (successes only).
    pub time_to_source_s: Option<f64>,
    /// Simulated time at which the trial ended, s.
    pub end_time_s: f64,
    /// Distance travelled by the robot's centre, m.
    pub path_length_m: f64,
    /// Path length over the start-to-source distance (dimensionless; null if the robot started
    /// on the source).
    pub sinuosity: Option<f64>,
    /// Distance from the robot's centre to the source at the end, m.
    pub final_distance_m: f64,
    /// Where the trial went numerically wrong (`numerical_error` outcome only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub numerical_error: Option<NumericalErrorRow>,
    /// The wheels' true-speed factors (FL, FR, RL, RR) drawn for this trial; absent when the
    /// robot's `motor.wheel_spread` is 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_factors: Option<[f64; 4]>,
    /// Hashes of the inputs, so that a row carries its own provenance.
    pub inputs: RowInputs,
    /// The program version that ran the trial.
    pub version: String,
}

/// Where a trial became non-finite, as written in `trials.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NumericalErrorRow {
    /// The physics step at which a non-finite value was found.
    pub step: u64,
    /// Its simulated time, s.
    pub t_s: f64,
    /// The module whose state became non-finite (`world`, `plume`, `sensor`, `controller`).
    pub module: String,
}

impl From<&NumericalError> for NumericalErrorRow {
    fn from(e: &NumericalError) -> Self {
        NumericalErrorRow {
            step: e.step,
            t_s: e.t_s,
            module: e.module.to_string(),
        }
    }
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Trials counted (numerical errors excluded).
    pub n: u64,
    /// Trials that reached the source.
    pub successes: u64,
    /// `successes / n` (0 when `n` is 0).
    pub rate: f64,
    /// 95 % Wilson score interval of the rate.
    pub rate_ci95: [f64; 2],
    /// Counts by outcome (`numerical_error` kept apart from successes and failures).
    pub outcomes: BTreeMap<String, u64>,
    /// Median and quartiles of the time to source over successes, s.
    pub time_to_source_s: Option<Quartiles>,
    /// Mean sinuosity over the trials that have one (numerical errors excluded).
    pub sinuosity_mean: Option<f64>,
    /// Sample standard deviation of the sinuosity.
    pub sinuosity_sd: Option<f64>,
    /// The experiment summarised.
    pub experiment: Experiment,
}

/// First quartile, median and third quartile of a sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quartiles {
    /// First quartile (25 %).
    pub q1: f64,
    /// Median (50 %).
    pub median: f64,
    /// Third quartile (75 %).
    pub q3: f64,
}

impl Summary {
    /// Summarises rows (numerical errors count in `n` but neither as success nor failure of the
    /// strategy; they are reported apart).
    pub fn of(rows: &[TrialRow], experiment: &Experiment) -> Summary {
        let mut outcomes = BTreeMap::new();
        for r in rows {
            *outcomes.entry(r.outcome.as_str().to_string()).or_insert(0) += 1;
        }
        let successes = outcomes.get("success").copied().unwrap_or(0);
        let errors = outcomes.get("numerical_error").copied().unwrap_or(0);
        let n = rows.len() as u64 - errors;
        let times: Vec<f64> = rows.iter().filter_map(|r| r.time_to_source_s).collect();
        // A numerically failed trial's path stops at the error: not a path of the strategy.
        let sin: Vec<f64> = rows
            .iter()
            .filter(|r| r.outcome != Outcome::NumericalError)
            .filter_map(|r| r.sinuosity)
            .collect();
        let (lo, hi) = wilson_interval(successes, n, Z_95);
        let ms = mean_sd(&sin);
        Summary {
            n,
            successes,
            rate: rate(successes, n),
            rate_ci95: [lo, hi],
            outcomes,
            time_to_source_s: quartiles(&times).map(|[q1, median, q3]| Quartiles {
                q1,
                median,
                q3,
            }),
            sinuosity_mean: ms.map(|m| m.0),
            sinuosity_sd: ms.map(|m| m.1),
            experiment: experiment.clone(),
        }
    }
}

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BatchError {
    /// A file of the batch directory could not be read or written.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The directory holds a different experiment (other inputs, seed, trial count, shard or
    /// program version).
    #[error(
        "{}: holds the results of another experiment ({difference}); choose a new --out directory or delete it",
        dir.display()
    )]
    OtherExperiment {
        /// The batch directory.
        dir: PathBuf,
        /// The first difference found, in words.
        difference: String,
    },
    /// The directory already holds results of this experiment and `resume` was not asked for.
    #[error(
        "{}: already holds results; add --resume to continue them, or choose a new --out directory",
        dir.display()
    )]
    Exists {
        /// The batch directory.
        dir: PathBuf,
    },
    /// A line of `trials.jsonl` (or `experiment.json`) is not what this program writes.
    #[error("{}: line {line}: {problem}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// The line number, from 1.
        line: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// A trial could not be set up (for example a start pose the robot does not fit).
    #[error("trial {index}: {cause}")]
    Trial {
        /// The trial's index.
        index: u64,
        /// Why it could not run.
        cause: crate::trial::TrialError,
    },
    /// The stop flag was raised (Ctrl-C); every finished trial is on disk.
    #[error(
        "interrupted after {done} of {total} trials; run the same command with --resume to finish"
    )]
    Interrupted {
        /// Trials of this shard finished and written.
        done: u64,
        /// Trials of this shard in all.
        total: u64,
    },
    /// The output directory failed the pre-flight probe (not writable, or too little space).
    #[error(transparent)]
    OutputDir(#[from] crate::util::OutputDirError),
}

/// A generous size of one `trials.jsonl` row, for the free-space probe before a batch starts.
pub const ROW_BYTES_ESTIMATE: u64 = 1024;

fn io(path: &Path) -> impl Fn(std::io::Error) -> BatchError + '_ {
    move |cause| BatchError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

/// What differs between two experiments, in words (None when they are the same).
fn difference(a: &Experiment, b: &Experiment) -> Option<String> {
    if a.inputs.arena.sha256 != b.inputs.arena.sha256 {
        return Some(format!(
            "arena {} vs {}",
            a.inputs.arena.path, b.inputs.arena.path
        ));
    }
    if a.inputs.robot_urdf.sha256 != b.inputs.robot_urdf.sha256
        || a.inputs.robot_toml.sha256 != b.inputs.robot_toml.sha256
    {
        return Some("the robot files differ".into());
    }
    if a.inputs.controller != b.inputs.controller {
        return Some(format!(
            "controller {} vs {}",
            a.inputs.controller, b.inputs.controller
        ));
    }
    if a.inputs.model != b.inputs.model {
        return Some("the GP model differs".into());
    }
    if a.inputs.displacement_scale != b.inputs.displacement_scale {
        return Some(format!(
            "displacement scale {} vs {}",
            a.inputs.displacement_scale, b.inputs.displacement_scale
        ));
    }
    if a.master_seed != b.master_seed {
        return Some(format!(
            "master seed {} vs {}",
            a.master_seed, b.master_seed
        ));
    }
    if a.trials != b.trials {
        return Some(format!("{} vs {} trials", a.trials, b.trials));
    }
    if a.shard != b.shard {
        return Some("a different shard".into());
    }
    if a.version != b.version {
        return Some(format!("program version {} vs {}", a.version, b.version));
    }
    None
}

/// Reads `trials.jsonl`. A last line without its newline or that does not parse is a torn write:
/// with `repair` it is cut off (to be redone), otherwise it is an error.
pub fn read_rows(path: &Path, repair: bool) -> Result<Vec<TrialRow>, BatchError> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(path)(e)),
    };
    let mut reader = BufReader::new(file);
    let mut rows = Vec::new();
    let mut good_bytes: u64 = 0;
    let mut line = String::new();
    let mut n = 0;
    loop {
        line.clear();
        let read = reader.read_line(&mut line).map_err(io(path))?;
        if read == 0 {
            break;
        }
        n += 1;
        let complete = line.ends_with('\n');
        match serde_json::from_str::<TrialRow>(line.trim_end()) {
            Ok(row) if complete => {
                rows.push(row);
                good_bytes += read as u64;
            }
            parsed => {
                // Only the last line may be torn.
                let mut rest = String::new();
                let more = reader.read_line(&mut rest).map_err(io(path))? > 0;
                if more || !repair {
                    let problem = match parsed {
                        Ok(_) => "the last line is incomplete (a torn write); run with --resume to redo it".to_string(),
                        Err(e) if more => format!("not a trial row: {e}"),
                        Err(e) => format!("the last line is torn ({e}); run with --resume to redo it"),
                    };
                    return Err(BatchError::BadRow {
                        path: path.to_path_buf(),
                        line: n,
                        problem,
                    });
                }
                let f = OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(io(path))?;
                f.set_len(good_bytes).map_err(io(path))?;
                break;
            }
        }
    }
    Ok(rows)
}

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Worker threads (0 is taken as 1). The results do not depend on it.
    pub jobs: usize,
    /// Continue the trials already in the directory instead of refusing it.
    pub resume: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
}

/// Runs (or resumes) the batch `experiment` of `setup` in `dir`, and writes its summary.
/// `stop` is polled between trials: when it turns true the batch flushes and returns
/// [`BatchError::Interrupted`].
pub fn run_batch(
    setup: &Setup,
    experiment: &Experiment,
    dir: &Path,
    options: &BatchOptions,
    stop: &AtomicBool,
) -> Result<Summary, BatchError> {
    // Before any trial: the directory must take files, and room for the rows to come.
    let rows_expected = experiment.indices().count() as u64;
    crate::util::probe_output_dir(dir, rows_expected.saturating_mul(ROW_BYTES_ESTIMATE))?;
    let exp_path = dir.join("experiment.json");
    let rows_path = dir.join("trials.jsonl");
    let mut done = Vec::new();
    if exp_path.exists() {
        let text = std::fs::read_to_string(&exp_path).map_err(io(&exp_path))?;
        let existing: Experiment = serde_json::from_str(&text).map_err(|e| BatchError::BadRow {
            path: exp_path.clone(),
            line: e.line(),
            problem: e.to_string(),
        })?;
        if let Some(d) = difference(&existing, experiment) {
            return Err(BatchError::OtherExperiment {
                dir: dir.to_path_buf(),
                difference: d,
            });
        }
        if !options.resume {
            return Err(BatchError::Exists {
                dir: dir.to_path_buf(),
            });
        }
        done = read_rows(&rows_path, true)?;
    } else if rows_path.exists() {
        return Err(BatchError::OtherExperiment {
            dir: dir.to_path_buf(),
            difference: "trials.jsonl without experiment.json".into(),
        });
    }
    let mut json = serde_json::to_string_pretty(experiment).expect("serialisable");
    json.push('\n');
    write_atomic(&exp_path, json.as_bytes()).map_err(io(&exp_path))?;

    let all: Vec<u64> = experiment.indices().collect();
    // Rows are written in index order, so the finished ones are a prefix.
    for (k, row) in done.iter().enumerate() {
        if all.get(k) != Some(&row.index) {
            return Err(BatchError::BadRow {
                path: rows_path.clone(),
                line: k + 1,
                problem: format!("trial {} is out of order for this batch", row.index),
            });
        }
    }
    let todo: Vec<u64> = all[done.len()..].to_vec();

    let mut rows_file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&rows_path)
        .map_err(io(&rows_path))?;
    rows_file.seek(SeekFrom::End(0)).map_err(io(&rows_path))?;
    let timing_path = dir.join("timing.jsonl");
    let mut timing_file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&timing_path)
        .map_err(io(&timing_path))?;

    let total = all.len() as u64;
    let bar = options.progress.then(|| {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30} {pos}/{len} trials  {msg}  [{elapsed_precise} < {eta_precise}, {per_sec}]",
            )
            .expect("valid template"),
        );
        bar.set_position(done.len() as u64);
        bar
    });
    let mut successes = done
        .iter()
        .filter(|r| r.outcome == Outcome::Success)
        .count() as u64;
    let mut finished = done.len() as u64;
    let row_inputs = RowInputs {
        arena: setup.inputs.arena.sha256.clone(),
        robot_urdf: setup.inputs.robot_urdf.sha256.clone(),
        robot_toml: setup.inputs.robot_toml.sha256.clone(),
        model: setup.inputs.model.as_ref().map(|m| m.sha256.clone()),
    };

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.max(1))
        .build()
        .expect("a thread pool");
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Result<TrialRow, BatchError>, f64)>();
    let mut failure: Option<BatchError> = None;
    std::thread::scope(|scope| {
        let todo = &todo;
        let next = &next;
        let row_inputs = &row_inputs;
        scope.spawn(move || {
            pool.scope(|s| {
                for _ in 0..options.jobs.max(1) {
                    let tx = tx.clone();
                    s.spawn(move |_| {
                        loop {
                            if stop.load(Ordering::Relaxed) {
                                break;
                            }
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            let Some(&index) = todo.get(k) else { break };
                            let t0 = Instant::now();
                            let row = setup
                                .run(experiment.master_seed, index, false)
                                .map(|rec| {
                                    let r = rec.result;
                                    TrialRow {
                                        index,
                                        start_index: rec.start_index,
                                        seeds: rec.seeds,
                                        outcome: r.outcome,
                                        time_to_source_s: r.time_to_source_s,
                                        end_time_s: r.end_time_s,
                                        path_length_m: r.path_length_m,
                                        sinuosity: r.sinuosity.is_finite().then_some(r.sinuosity),
                                        final_distance_m: r.final_distance_m,
                                        numerical_error: r.numerical_error.as_ref().map(Into::into),
                                        wheel_factors: r.wheel_factors,
                                        inputs: row_inputs.clone(),
                                        version: env!("CARGO_PKG_VERSION").into(),
                                    }
                                })
                                .map_err(|cause| BatchError::Trial { index, cause });
                            if tx.send((k, row, t0.elapsed().as_secs_f64())).is_err() {
                                break;
                            }
                        }
                    });
                }
            });
            drop(tx);
        });
        // The writer: reorders finished trials and appends each as soon as it is next in line.
        let mut pending: BTreeMap<usize, (TrialRow, f64)> = BTreeMap::new();
        let mut next_to_write = 0usize;
        for (k, row, secs) in rx {
            match row {
                Ok(row) => {
                    pending.insert(k, (row, secs));
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(e);
                    continue;
                }
            }
            while let Some((row, secs)) = pending.remove(&next_to_write) {
                let mut line = serde_json::to_string(&row).expect("serialisable");
                line.push('\n');
                if let Err(e) = rows_file
                    .write_all(line.as_bytes())
                    .and_then(|_| rows_file.flush())
                {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(io(&rows_path)(e));
                    break;
                }
                let _ = writeln!(
                    timing_file,
                    "{{\"index\":{},\"wall_s\":{:.6}}}",
                    row.index, secs
                );
                finished += 1;
                if row.outcome == Outcome::Success {
                    successes += 1;
                }
                if let Some(bar) = &bar {
                    bar.set_position(finished);
                    bar.set_message(format!(
                        "{successes} successes ({:.0} %)",
                        100.0 * successes as f64 / finished as f64
                    ));
                }
                done.push(row);
                next_to_write += 1;
            }
        }
    });
    if let Some(bar) = &bar {
        bar.finish();
    }
    if let Some(e) = failure {
        return Err(e);
    }
    if (done.len() as u64) < total {
        return Err(BatchError::Interrupted {
            done: done.len() as u64,
            total,
        });
    }
    let summary = Summary::of(&done, experiment);
    write_summary(dir, &summary)?;
    Ok(summary)
}

/// Writes `summary.json` atomically.
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<(), BatchError> {
    let path = dir.join("summary.json");
    let mut json = serde_json::to_string_pretty(summary).expect("serialisable");
    json.push('\n');
    write_atomic(&path, json.as_bytes()).map_err(io(&path))
}

/// Reads a finished batch directory: its experiment and its rows.
pub fn read_batch(dir: &Path) -> Result<(Experiment, Vec<TrialRow>), BatchError> {
    let exp_path = dir.join("experiment.json");
    let text = std::fs::read_to_string(&exp_path).map_err(io(&exp_path))?;
    let experiment: Experiment = serde_json::from_str(&text).map_err(|e| BatchError::BadRow {
        path: exp_path.clone(),
        line: e.line(),
        problem: format!("not an experiment.json: {e}"),
    })?;
    let rows = read_rows(&dir.join("trials.jsonl"), false)?;
    Ok((experiment, rows))
}

/// Why shards could not be merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// A shard directory could not be read, or the merged one written.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// A directory is not a shard, belongs to another experiment, is given twice, or is
    /// unfinished.
    #[error("{}: {problem}", dir.display())]
    Mismatch {
        /// The shard directory.
        dir: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// Some shards of the batch were not given.
    #[error("shards {missing} of {count} are missing")]
    Missing {
        /// The missing shard numbers, comma-separated.
        missing: String,
        /// K, the number of shards.
        count: u64,
    },
}

/// Merges the shard directories of one batch into `out`: the same `experiment.json`,
/// `trials.jsonl` and `summary.json` that one machine would have written.
pub fn merge_shards(dirs: &[PathBuf], out: &Path) -> Result<Summary, MergeError> {
    let mut first: Option<Experiment> = None;
    let mut seen = BTreeMap::new();
    let mut rows = Vec::new();
    for dir in dirs {
        let (exp, mut shard_rows) = read_batch(dir)?;
        let Some(shard) = exp.shard else {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: "is not a shard (run with --shard I/K)".into(),
            });
        };
        let whole = Experiment {
            shard: None,
            ..exp.clone()
        };
        match &first {
            None => first = Some(whole),
            Some(f) => {
                let mut f_shard = f.clone();
                f_shard.shard = exp.shard;
                if let Some(d) = difference(&f_shard, &exp) {
                    return Err(MergeError::Mismatch {
                        dir: dir.clone(),
                        problem: format!("is another experiment than the first shard: {d}"),
                    });
                }
            }
        }
        let count = first.as_ref().map(|_| shard.count).unwrap_or(shard.count);
        if let Some(prev) = seen.insert(shard.index, dir.clone()) {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: format!("shard {shard} also given as {}", prev.display()),
            });
        }
        if seen.keys().any(|&i| i >= count) {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: format!("shard {shard} does not match the other shards' count"),
            });
        }
        let expected = exp.indices().count();
        if shard_rows.len() != expected {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: format!(
                    "has {} of its {expected} trials: finish it with --resume first",
                    shard_rows.len()
                ),
            });
        }
        rows.append(&mut shard_rows);
    }
    let Some(experiment) = first else {
        return Err(MergeError::Missing {
            missing: "all".into(),
            count: 0,
        });
    };
    let count = dirs
        .first()
        .map(|d| read_batch(d).map(|(e, _)| e.shard.map_or(1, |s| s.count)))
        .transpose()?
        .unwrap_or(1);
    let missing: Vec<String> = (0..count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            missing: missing.join(", "),
            count,
        });
    }
    rows.sort_by_key(|r| r.index);
    std::fs::create_dir_all(out).map_err(|cause| BatchError::Io {
        path: out.to_path_buf(),
        cause,
    })?;
    let exp_path = out.join("experiment.json");
    if exp_path.exists() {
        return Err(BatchError::Exists {
            dir: out.to_path_buf(),
        }
        .into());
    }
    let mut json = serde_json::to_string_pretty(&experiment).expect("serialisable");
    json.push('\n');
    write_atomic(&exp_path, json.as_bytes()).map_err(io(&exp_path))?;
    let mut text = String::new();
    for r in &rows {
        text.push_str(&serde_json::to_string(r).expect("serialisable"));
        text.push('\n');
    }
    let rows_path = out.join("trials.jsonl");
    write_atomic(&rows_path, text.as_bytes()).map_err(io(&rows_path))?;
    let summary = Summary::of(&rows, &experiment);
    write_summary(out, &summary)?;
    Ok(summary)
}
