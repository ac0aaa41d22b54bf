//! Batches of trials: parallel (rayon), resumable, shardable, byte-identical for any number of
//! threads (docs/MODELS.md section 10).
//!
//! Layout of a batch directory:
//! - `experiment.json`: what the batch is (inputs and their hashes, master seed, trial count,
//!   shard, program version). Written first; a directory holding another experiment is refused.
//! - `trials.jsonl`: one [`TrialRecord`](super::TrialRecord) per finished trial, in index order, appended and
//!   flushed as soon as every earlier trial of the shard is done. Independent of `--jobs`.
//! - `timing.jsonl`: wall-clock seconds per trial ([`TimingRow`]; kept apart so `trials.jsonl`
//!   stays exact).
//! - `summary.json`: written at the end (see [`Summary`]).
//!
//! The parts: the directory and its resume protocol, the parallel runner that hands trials on
//! in index order, the summary, and [`merge_shards`].
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::Setup;
use super::replay::REPLAYS_DIR;

mod layout;
mod merge;
mod runner;
mod summary;

pub use layout::{Experiment, Shard, TimingRow, read_batch, read_rows, write_summary};
pub use merge::{MergeError, merge_shards};
pub use summary::{Quartiles, Summary};

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Worker threads (0 is taken as 1). The results do not depend on it.
    pub jobs: usize,
    /// Continue the trials already in the directory instead of refusing it.
    pub resume: bool,
    /// Keep each trial's replay ([`crate::experiment::replay`]) in `DIR/replays/`, written
    /// before its row, for `cpt-arena view`.
    pub record: bool,
}

/// What a batch reports while it runs, in the order it happens: for a progress bar (the
/// `cpt-arena` binary draws one). `()` reports nothing.
pub trait BatchProgress {
    /// The batch starts: `done` of its `total` trials were finished by an earlier run.
    fn start(&mut self, done: u64, total: u64) {
        let _ = (done, total);
    }
    /// One more trial is written: `finished` trials are done in all, `successes` of them
    /// reached the source.
    fn trial_finished(&mut self, finished: u64, successes: u64) {
        let _ = (finished, successes);
    }
    /// The batch stops running trials (complete, interrupted or failed).
    fn finish(&mut self) {}
}

/// Reports nothing.
impl BatchProgress for () {}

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

/// Runs (or resumes) the batch `experiment` of `setup` in `dir`, and writes its summary.
/// `progress` hears of every trial written. `stop` is polled between trials: when it turns
/// true the batch flushes and returns [`BatchError::Interrupted`].
pub fn run_batch(
    setup: &Setup,
    experiment: &Experiment,
    dir: &Path,
    options: &BatchOptions,
    progress: &mut dyn BatchProgress,
    stop: &AtomicBool,
) -> Result<Summary, BatchError> {
    // Before any trial: the directory must take files, and room for the rows to come.
    let rows_expected = experiment.indices().count() as u64;
    crate::util::refuse_other_results(dir, "experiment.json")?;
    crate::util::probe_output_dir(dir, rows_expected.saturating_mul(ROW_BYTES_ESTIMATE))?;
    let mut batch = layout::BatchDir::open(dir, experiment, options.resume)?;
    let total = (batch.done.len() + batch.todo.len()) as u64;
    let mut finished = batch.done.len() as u64;
    let mut successes = batch.done.iter().filter(|r| r.is_success()).count() as u64;
    progress.start(finished, total);
    let todo = std::mem::take(&mut batch.todo);
    let replays = options.record.then(|| dir.join(REPLAYS_DIR));
    if let Some(r) = &replays {
        std::fs::create_dir_all(r).map_err(io(r))?;
    }
    let ran = runner::run_in_order(
        setup,
        experiment.master_seed,
        &todo,
        options.jobs,
        replays.as_deref(),
        stop,
        |row, secs| {
            let success = row.is_success();
            batch.append(row, secs)?;
            finished += 1;
            successes += u64::from(success);
            progress.trial_finished(finished, successes);
            Ok(())
        },
    );
    progress.finish();
    ran?;
    if (batch.done.len() as u64) < total {
        return Err(BatchError::Interrupted {
            done: batch.done.len() as u64,
            total,
        });
    }
    let summary = Summary::of(&batch.done, experiment);
    write_summary(dir, &summary)?;
    Ok(summary)
}
