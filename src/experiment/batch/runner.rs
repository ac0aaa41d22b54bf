//! The parallel runner: worker threads take the next trial index, run it, and send it to the
//! calling thread, which hands the trials on in index order, so what is written does not depend
//! on the number of threads or on which finishes first.
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use super::{BatchError, io};
use crate::controller::Controller;
use crate::experiment::replay::{record_trial_with, replay_file_name, replay_json};
use crate::experiment::{Setup, TrialRecord};
use crate::trial::Outcome;

/// Trial `index`, with its replay written into `replays` when given; on the worker's own
/// controller `kept` when it has one (an external program reused across trials).
fn run_one(
    setup: &Setup,
    kept: Option<&mut dyn Controller>,
    master_seed: u64,
    index: u64,
    replays: Option<&Path>,
) -> Result<TrialRecord, BatchError> {
    let trial = |cause| BatchError::Trial { index, cause };
    let Some(dir) = replays else {
        let run = match kept {
            Some(c) => setup.run_with(c, master_seed, index, false, &mut []),
            None => setup.run(master_seed, index, false),
        };
        return run.map(|run| run.record).map_err(trial);
    };
    let (run, replay) = record_trial_with(setup, kept, master_seed, index).map_err(trial)?;
    let path = dir.join(replay_file_name(index));
    crate::util::write_atomic(&path, replay_json(&replay).as_bytes()).map_err(io(&path))?;
    Ok(run.record)
}

/// Runs trials `todo` of `setup` under `master_seed` on `jobs` threads (0 is taken as 1) and
/// calls `write` with each finished trial and its wall-clock seconds, in the order of `todo`,
/// on the calling thread. With `replays`, each trial's replay is written there before its row
/// is handed on. `stop` is polled between trials; a trial that cannot run or a failed
/// `write` raises it. Returns the first error; the trials handed to `write` before it stand.
pub(super) fn run_in_order(
    setup: &Setup,
    master_seed: u64,
    todo: &[u64],
    jobs: usize,
    replays: Option<&Path>,
    stop: &AtomicBool,
    mut write: impl FnMut(TrialRecord, f64) -> Result<(), BatchError>,
) -> Result<(), BatchError> {
    let jobs = jobs.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .expect("a thread pool");
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, Result<TrialRecord, BatchError>, f64)>();
    let mut failure: Option<BatchError> = None;
    std::thread::scope(|scope| {
        let next = &next;
        scope.spawn(move || {
            pool.scope(|s| {
                for _ in 0..jobs {
                    let tx = tx.clone();
                    s.spawn(move |_| {
                        // One external program serves this worker's trials one after another.
                        let mut kept = setup.reuses_controller().then(|| setup.make_controller());
                        loop {
                            if stop.load(Ordering::Relaxed) {
                                break;
                            }
                            let k = next.fetch_add(1, Ordering::Relaxed);
                            let Some(&index) = todo.get(k) else { break };
                            let t0 = Instant::now();
                            let controller = kept.as_mut().map(|c| &mut **c as &mut dyn Controller);
                            let row = run_one(setup, controller, master_seed, index, replays);
                            // A program stopped by Ctrl-C (its process group hears it too) says
                            // nothing of the strategy: that trial is left for --resume.
                            if stop.load(Ordering::Relaxed)
                                && matches!(&row, Ok(r) if r.outcome == Outcome::ControllerError)
                            {
                                break;
                            }
                            if tx.send((k, row, t0.elapsed().as_secs_f64())).is_err() {
                                break;
                            }
                        }
                    });
                }
            });
            drop(tx);
        });
        // Reorders finished trials and hands each on as soon as it is next in line.
        let mut pending: BTreeMap<usize, (TrialRecord, f64)> = BTreeMap::new();
        let mut next_to_write = 0usize;
        let mut write_failed = false;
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
            // After a failed write nothing more is written (the rows must stay a prefix); the
            // trials before one that could not run still are.
            while !write_failed && let Some((row, secs)) = pending.remove(&next_to_write) {
                if let Err(e) = write(row, secs) {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(e);
                    write_failed = true;
                    break;
                }
                next_to_write += 1;
            }
        }
    });
    failure.map_or(Ok(()), Err)
}
