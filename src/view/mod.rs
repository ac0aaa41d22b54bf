//! `cpt-arena view`: self-contained HTML pages (data inlined, our own plain JavaScript on a
//! canvas, nothing fetched) that replay what a run, batch, sweep, rehearsal or tunnel directory
//! holds.
//!
//! - a **run** (`trial.json`): the trial replayed from its `replay.json`, or re-simulated from
//!   its inputs and seeds when it has none;
//! - a **batch** (`experiment.json`): every trial's path coloured by outcome with the summary;
//!   trials recorded by `batch --record` (`replays/`), `--replays K` of each outcome and any
//!   `--trial I` get their own replay page in `view-trials/`, linked from the batch page; the
//!   others are re-simulated for their paths (a trial is a pure function of inputs and seeds, a
//!   recorded odour included) and checked against their rows;
//! - a directory of batches (a sweep, a rehearsal, a tunnel): the rates with their intervals, each
//!   linking to its batch's page, beside the directory's own SVG figures; a run over training
//!   draws (`--training-draws`, `--models`) first shows each cell over the draws: one dot per
//!   draw linking to that draw's batch, the quartiles, median and range, the pooled interval
//!   and the paper's figure.
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use crate::experiment::batch::{Experiment, Summary, read_batch};
use crate::experiment::rebuild::{OdourCache, RebuildError, rebuild_setup};
use crate::experiment::{Inputs, SetupError, TrialRecord};
use crate::util::{WriteError, write_result};

mod page;

use crate::experiment::replay::{self, REPLAY_FILE, REPLAYS_DIR, replay_file_name};
pub use crate::experiment::replay::{
    REPLAY_FORMAT, REPLAY_VERSION, Replay, ReplayRecorder, record_trial, replay_json,
};
/// Where a batch page's per-trial replay pages go, beside it.
pub const TRIAL_PAGES_DIR: &str = "view-trials";
/// One path point per this many sensor samples on a batch page (0.5 s on the robot).
const PATH_EVERY: usize = 5;

/// Why a view could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The directory holds no run, batch or batches.
    #[error(
        "{}: not a run (trial.json), a batch (experiment.json) or a directory of batches",
        .0.display()
    )]
    NotADirectoryWeView(PathBuf),
    /// A file could not be read.
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// `--out` names a file that `view` did not write (a batch's rows, a replay, an input): it
    /// would be replaced.
    #[error(
        "--out {}: the file exists and is not a page written by `view` (it would be replaced); choose another --out",
        .0.display()
    )]
    WouldReplace(PathBuf),
    /// `--trial` names a trial the batch does not have.
    #[error("--trial {trial}: the batch in {} has no trial {trial} (its trials: {range})", dir.display())]
    NoSuchTrial {
        /// The batch directory.
        dir: PathBuf,
        /// The trial asked for.
        trial: u64,
        /// The trials it has, as text.
        range: String,
    },
    /// `--trial` given for a run directory, which holds one trial: its page is the run's.
    #[error("--trial {trial}: {} is a run (one trial, drawn on its page); --trial picks trials of a batch", dir.display())]
    TrialOfARun {
        /// The run directory.
        dir: PathBuf,
        /// The first trial asked for.
        trial: u64,
    },
    /// A file is not what it should be.
    #[error("{}: {problem}", path.display())]
    Bad {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The experiment's inputs cannot be loaded again to re-simulate a trial (one changed since
    /// the experiment ran, say).
    #[error(transparent)]
    Rebuild(#[from] RebuildError),
    /// A re-simulated trial did not end as its row says.
    #[error(
        "trial {index}: re-simulated to {got}, but the batch's row says {want}; the program or its inputs changed since the batch ran"
    )]
    Mismatch {
        /// The trial.
        index: u64,
        /// What the re-simulation gave.
        got: String,
        /// What the row says.
        want: String,
    },
    /// The experiment could not be loaded.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// A trial could not run.
    #[error(transparent)]
    Trial(#[from] crate::trial::TrialError),
    /// The batch could not be read.
    #[error(transparent)]
    Batch(#[from] crate::experiment::batch::BatchError),
    /// A page could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Choices of `cpt-arena view`.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewOptions {
    /// The page to write (default `DIR/view.html`).
    pub out: Option<PathBuf>,
    /// Replay pages for this many trials of each outcome of a batch (the first by index).
    pub replays_per_outcome: usize,
    /// Replay pages for these trials of a batch too.
    pub trials: Vec<u64>,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            out: None,
            replays_per_outcome: 5,
            trials: Vec::new(),
        }
    }
}

/// What [`write_view`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewReport {
    /// `trial`, `batch` or `batches`.
    pub kind: &'static str,
    /// The page.
    pub page: PathBuf,
    /// Every page written, `page` first.
    pub pages: Vec<PathBuf>,
    /// Trials re-simulated.
    pub resimulated: usize,
    /// What the page could not show, and why.
    pub notes: Vec<String>,
}

/// Writes the view of `dir` (a run, a batch or a directory of batches).
///
/// # Errors
/// A directory of none of those kinds, unreadable or malformed files, inputs that changed since
/// the experiment ran, a re-simulated trial that does not match its row, an unwritable page.
pub fn write_view(dir: &Path, options: &ViewOptions) -> Result<ViewReport, ViewError> {
    let out = options.out.clone().unwrap_or_else(|| dir.join("view.html"));
    refuse_to_replace(&out)?;
    if dir.join("trial.json").is_file() {
        if let Some(&trial) = options.trials.first() {
            return Err(ViewError::TrialOfARun {
                dir: dir.to_path_buf(),
                trial,
            });
        }
        write_run_view(dir, &out)
    } else if dir.join("experiment.json").is_file() {
        write_batch_view(dir, &out, options, &mut OdourCache::new())
    } else {
        write_batches_view(dir, &out, options)
    }
}

/// The page may replace only a page: an existing `out` must be one `view` wrote (it begins
/// with the pages' doctype), so that `--out` pointed at a batch's rows, a replay or an input
/// file is refused instead of overwriting it.
fn refuse_to_replace(out: &Path) -> Result<(), ViewError> {
    if out.is_dir() {
        return Err(ViewError::WouldReplace(out.to_path_buf()));
    }
    if !out.exists() {
        return Ok(());
    }
    let mut head = [0u8; 15];
    let n = std::fs::File::open(out)
        .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
        .map_err(|cause| ViewError::Io {
            path: out.to_path_buf(),
            cause,
        })?;
    if head[..n] == b"<!DOCTYPE html>"[..] {
        Ok(())
    } else {
        Err(ViewError::WouldReplace(out.to_path_buf()))
    }
}

fn read(path: &Path) -> Result<String, ViewError> {
    std::fs::read_to_string(path).map_err(|cause| ViewError::Io {
        path: path.to_path_buf(),
        cause,
    })
}

fn bad(path: &Path, problem: impl std::fmt::Display) -> ViewError {
    ViewError::Bad {
        path: path.to_path_buf(),
        problem: problem.to_string(),
    }
}

/// Reads a `replay.json`, refusing other formats and newer versions.
///
/// # Errors
/// An unreadable or malformed file, another format, a newer version.
pub fn read_replay(path: &Path) -> Result<Replay, ViewError> {
    parse_replay(&read(path)?, path)
}

/// Parses a `replay.json`'s text as [`read_replay`] reads it (`path` names it in errors).
///
/// # Errors
/// A malformed replay, another format, a newer version.
pub fn parse_replay(text: &str, path: &Path) -> Result<Replay, ViewError> {
    let replay: Replay = serde_json::from_str(text).map_err(|e| bad(path, e))?;
    if replay.format != REPLAY_FORMAT || replay.version > REPLAY_VERSION {
        return Err(bad(
            path,
            format!(
                "format {} version {}: this program reads {REPLAY_FORMAT} up to version {REPLAY_VERSION}",
                replay.format, replay.version
            ),
        ));
    }
    replay.check().map_err(|e| bad(path, e))?;
    Ok(replay)
}

/// The self-contained page `view` writes for one trial's replay (as for a run directory).
pub fn replay_page(replay: &Replay) -> String {
    page::trial_page(replay, None)
}

fn write_run_view(dir: &Path, out: &Path) -> Result<ViewReport, ViewError> {
    let recorded = dir.join(REPLAY_FILE);
    let (replay, resimulated) = if recorded.is_file() {
        (read_replay(&recorded)?, 0)
    } else {
        let path = dir.join("trial.json");
        let trial: serde_json::Value =
            serde_json::from_str(&read(&path)?).map_err(|e| bad(&path, e))?;
        let inputs: Inputs = serde_json::from_value(trial["inputs"].clone())
            .map_err(|e| bad(&path, format!("inputs: {e}")))?;
        let field = |key: &str| {
            trial[key]
                .as_u64()
                .ok_or_else(|| bad(&path, format!("`{key}` is not a whole number")))
        };
        let (master, index) = (field("master_seed")?, field("index")?);
        let setup = rebuild_setup(&inputs, &mut OdourCache::new())?;
        (record_trial(&setup, master, index)?.1, 1)
    };
    write_result(out, page::trial_page(&replay, None).as_bytes())?;
    Ok(ViewReport {
        kind: "trial",
        page: out.to_path_buf(),
        pages: vec![out.to_path_buf()],
        resimulated,
        notes: Vec::new(),
    })
}

/// One trial on a batch page.
#[derive(Debug, Clone, Serialize)]
struct BatchTrial {
    /// Index.
    i: u64,
    /// Outcome.
    o: String,
    /// End time, s.
    t: f64,
    /// Time to source, s.
    tts: Option<f64>,
    /// The path: the first point in mm, then differences, every [`PATH_EVERY`] samples.
    p: Vec<i32>,
    /// Its replay page, relative to the batch page.
    page: Option<String>,
}

/// What a batch page shows.
#[derive(Debug, Clone, Serialize)]
struct BatchData<'a> {
    title: String,
    arena: replay::ArenaShape,
    summary: &'a Summary,
    trials: Vec<BatchTrial>,
    notes: &'a [String],
    dir: String,
    /// Real trajectories to draw over the simulated ones (a rehearsal's reference for this
    /// batch), each as [`BatchTrial::p`] encodes a path.
    real: Vec<Vec<i32>>,
    /// What the real trajectories are (the reference's name).
    real_label: Option<String>,
}

/// The real trajectories a rehearsal's reference gives for the batch in `dir` (a batch
/// directory inside a rehearsal directory), path-encoded, with the reference's name.
fn real_paths(dir: &Path) -> (Vec<Vec<i32>>, Option<String>) {
    let (Some(parent), Some(name)) = (dir.parent(), dir.file_name()) else {
        return (Vec::new(), None);
    };
    let file = parent.join(crate::experiment::rehearse::REFERENCE_FILE);
    let Ok(text) = std::fs::read_to_string(&file) else {
        return (Vec::new(), None);
    };
    let Ok(Some(reference)) =
        serde_json::from_str::<Option<crate::experiment::reference::Reference>>(&text)
    else {
        return (Vec::new(), None);
    };
    let Some(entry) = reference.entry(&name.to_string_lossy()) else {
        return (Vec::new(), None);
    };
    if entry.paths_m.is_empty() {
        return (Vec::new(), None);
    }
    let paths = entry
        .paths_m
        .iter()
        .map(|p| {
            let xs: Vec<i32> = p.iter().map(|q| (q[0] * 1e3).round() as i32).collect();
            let ys: Vec<i32> = p.iter().map(|q| (q[1] * 1e3).round() as i32).collect();
            path_deltas(&xs, &ys)
        })
        .collect();
    (paths, Some(reference.name.clone()))
}

fn path_deltas(xs: &[i32], ys: &[i32]) -> Vec<i32> {
    let mut p = Vec::with_capacity(2 * xs.len() / PATH_EVERY + 4);
    let (mut lx, mut ly) = (0, 0);
    let last = xs.len().saturating_sub(1);
    for k in (0..xs.len()).filter(|k| k % PATH_EVERY == 0 || *k == last) {
        p.extend([xs[k] - lx, ys[k] - ly]);
        (lx, ly) = (xs[k], ys[k]);
    }
    p
}

fn check_row(row: &TrialRecord, got: &TrialRecord) -> Result<(), ViewError> {
    // Name what differs: the outcome and end time, else the path's length to the last digit.
    let describe = |r: &TrialRecord| {
        if row.outcome == got.outcome && row.end_time_s == got.end_time_s {
            format!("a path of {:?} m", r.path_length_m)
        } else {
            format!("{} at {} s", r.outcome.as_str(), r.end_time_s)
        }
    };
    if row.outcome != got.outcome
        || row.end_time_s != got.end_time_s
        || row.path_length_m != got.path_length_m
    {
        return Err(ViewError::Mismatch {
            index: row.index,
            got: describe(got),
            want: describe(row),
        });
    }
    Ok(())
}

/// The trials of `rows` that get a replay page: `per_outcome` of each outcome, and `extra`.
fn chosen_for_pages(rows: &[TrialRecord], per_outcome: usize, extra: &[u64]) -> Vec<u64> {
    let mut counts = std::collections::BTreeMap::new();
    let mut chosen = Vec::new();
    for r in rows {
        let c = counts.entry(r.outcome.as_str()).or_insert(0usize);
        if *c < per_outcome || extra.contains(&r.index) {
            chosen.push(r.index);
        }
        *c += 1;
    }
    chosen
}

fn write_batch_view(
    dir: &Path,
    out: &Path,
    options: &ViewOptions,
    odours: &mut OdourCache,
) -> Result<ViewReport, ViewError> {
    let (experiment, rows) = read_batch(dir)?;
    let summary = Summary::of(&rows, &experiment);
    let mut notes = Vec::new();
    for &t in &options.trials {
        if !rows.iter().any(|r| r.index == t) {
            let range = match (
                rows.iter().map(|r| r.index).min(),
                rows.iter().map(|r| r.index).max(),
            ) {
                (Some(lo), Some(hi)) => format!("{} rows, {lo} to {hi}", rows.len()),
                _ => "none".into(),
            };
            return Err(ViewError::NoSuchTrial {
                dir: dir.to_path_buf(),
                trial: t,
                range,
            });
        }
    }
    let setup = match rebuild_setup(&experiment.inputs, odours) {
        Ok(s) => Some(s),
        Err(e) => {
            notes.push(format!("paths not shown: {e}"));
            None
        }
    };
    let chosen = chosen_for_pages(&rows, options.replays_per_outcome, &options.trials);
    let back = out
        .file_name()
        .map(|n| format!("../{}", n.to_string_lossy()));
    let master = experiment.master_seed;
    // Each trial: its recorded replay, or a re-simulation (with a replay when it gets a page).
    let results: Vec<Result<PageTrial, ViewError>> = rows
        .par_iter()
        .map(|row| {
            let recorded = dir.join(REPLAYS_DIR).join(replay_file_name(row.index));
            let wants_page = chosen.contains(&row.index);
            let (replay, resim) = if recorded.is_file() {
                let replay = read_replay(&recorded)?;
                // A recorded replay must be of this row's trial, ending as the row says.
                let t = &replay.trial;
                if t.index != row.index
                    || t.outcome != row.outcome.as_str()
                    || t.end_time_s != row.end_time_s
                {
                    return Err(ViewError::Bad {
                        path: recorded.clone(),
                        problem: format!(
                            "the replay is of trial {} ending {} at {} s, but the batch's row {} says {} at {} s; record the batch again (`batch ... --record`)",
                            t.index,
                            t.outcome,
                            t.end_time_s,
                            row.index,
                            row.outcome.as_str(),
                            row.end_time_s
                        ),
                    });
                }
                (Some(replay), false)
            } else if let Some(setup) = &setup {
                if wants_page {
                    let (run, replay) = record_trial(setup, master, row.index)?;
                    check_row(row, &run.record)?;
                    (Some(replay), true)
                } else {
                    let run = setup.run(master, row.index, true)?;
                    check_row(row, &run.record)?;
                    let traj = &run.result.trajectory;
                    let xs: Vec<i32> = traj.iter().map(|r| (r.x_m * 1e3).round() as i32).collect();
                    let ys: Vec<i32> = traj.iter().map(|r| (r.y_m * 1e3).round() as i32).collect();
                    let trial = batch_trial(row, path_deltas(&xs, &ys), None);
                    return Ok((trial, true, None));
                }
            } else {
                (None, false)
            };
            let p = replay
                .as_ref()
                .map(|r| path_deltas(&r.samples.x_mm, &r.samples.y_mm))
                .unwrap_or_default();
            let page = replay
                .as_ref()
                .map(|_| format!("{TRIAL_PAGES_DIR}/trial-{:06}.html", row.index));
            Ok((batch_trial(row, p, page), resim, replay))
        })
        .collect();
    let mut trials = Vec::with_capacity(rows.len());
    let mut pages = vec![out.to_path_buf()];
    let mut resimulated = 0;
    for r in results {
        let (trial, resim, replay) = r?;
        resimulated += resim as usize;
        if let (Some(replay), Some(page)) = (replay, &trial.page) {
            let path = out.parent().unwrap_or(Path::new(".")).join(page);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).map_err(|cause| ViewError::Io {
                    path: parent.to_path_buf(),
                    cause,
                })?;
            }
            write_result(&path, page::trial_page(&replay, back.as_deref()).as_bytes())?;
            pages.push(path);
        }
        trials.push(trial);
    }
    let (real, real_label) = real_paths(dir);
    let data = BatchData {
        title: batch_title(&experiment),
        arena: match &setup {
            Some(s) => replay::ArenaShape::of(&s.arena),
            None => arena_shape_of_file(&experiment)?,
        },
        summary: &summary,
        trials,
        notes: &notes,
        dir: dir.display().to_string(),
        real,
        real_label,
    };
    write_result(out, page::batch_page(&data).as_bytes())?;
    Ok(ViewReport {
        kind: "batch",
        page: out.to_path_buf(),
        pages,
        resimulated,
        notes,
    })
}

/// A trial of a batch page: its entry, whether it was re-simulated, and its replay (when it
/// gets a page).
type PageTrial = (BatchTrial, bool, Option<Replay>);

fn batch_trial(row: &TrialRecord, p: Vec<i32>, page: Option<String>) -> BatchTrial {
    BatchTrial {
        i: row.index,
        o: row.outcome.as_str().into(),
        t: row.end_time_s,
        tts: row.time_to_source_s,
        p,
        page,
    }
}

fn batch_title(e: &Experiment) -> String {
    format!(
        "{} in {}: {} trials, seed {}, scale {}",
        e.inputs.controller,
        Path::new(&e.inputs.arena.path)
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
        e.trials,
        e.master_seed,
        e.inputs.displacement_scale
    )
}

fn arena_shape_of_file(e: &Experiment) -> Result<replay::ArenaShape, ViewError> {
    let arena = crate::arena::Arena::load(&e.inputs.arena.path)
        .map_err(|err| ViewError::Rebuild(RebuildError::Cannot(err.to_string())))?;
    Ok(replay::ArenaShape::of(&arena))
}

/// One batch on a page of batches.
#[derive(Debug, Clone, Serialize)]
struct BatchEntry {
    /// Its directory, relative to the page.
    dir: String,
    /// Its page, relative to this one.
    page: String,
    controller: String,
    scale: String,
    n: u64,
    successes: u64,
    rate: f64,
    ci: [f64; 2],
    median_tts: Option<f64>,
    /// The paper's figure for this batch, when it gives one: `(label, rate)`.
    paper: Option<(String, f64)>,
}

/// The paper's figure for the batch at `rel` (relative to a rehearsal's or tunnel's directory)
/// running `controller`: the real robot's rate in a rehearsal, the simulation's at
/// environment A, start (0.50, 0) in a tunnel; none elsewhere (a sweep).
fn paper_figure(dir: &Path, rel: &str, controller: &str) -> Option<(String, f64)> {
    if dir.join("rehearsal.svg").is_file() {
        use crate::experiment::reference::Reference;
        // The reference the rehearsal was held against; a rehearsal directory written before
        // it recorded one was held against the paper's robot.
        let reference: Option<Reference> =
            match std::fs::read_to_string(dir.join(crate::experiment::rehearse::REFERENCE_FILE)) {
                Ok(text) => serde_json::from_str(&text).ok()?,
                Err(_) => Some(Reference::paper()),
            };
        let reference = reference?;
        let e = reference.entry(rel)?;
        let label = if reference == Reference::paper() {
            format!("paper (robot) {}/{}", e.successes, e.trials)
        } else {
            format!("{} {}/{}", reference.name, e.successes, e.trials)
        };
        return Some((label, e.rate()));
    }
    if dir.join("tunnel.svg").is_file() && Path::new(rel).starts_with("open/start0") {
        let (_, k, n) = crate::experiment::tunnel::PAPER_TUNNEL
            .iter()
            .find(|(who, _, _)| *who == controller)?;
        return Some((format!("paper {k}/{n}"), *k as f64 / *n as f64));
    }
    None
}

/// What a page of batches shows.
#[derive(Debug, Clone, Serialize)]
struct BatchesData {
    title: String,
    batches: Vec<BatchEntry>,
    /// In a run over training draws, each cell (or rehearsed controller) over the draws.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    groups: Vec<DrawGroup>,
    notes: Vec<String>,
}

/// One cell of a run over training draws (`tunnel` or `rehearse` with `--training-draws` or
/// `--models`): one dot per draw, with the spread over the draws.
#[derive(Debug, Clone, Serialize)]
struct DrawGroup {
    /// The cell's batch directory inside a draw (`open/start0/gp`, or `gp` in a rehearsal).
    cell: String,
    controller: String,
    /// One per draw that ran the cell, in draw order.
    draws: Vec<DrawDot>,
    /// Median, quartiles, range and the pooled rate with its Wilson interval.
    spread: crate::experiment::draws::Spread,
    /// The paper's (or the reference's) figure for the cell: `(label, rate)`.
    paper: Option<(String, f64)>,
}

/// One draw's batch of a [`DrawGroup`].
#[derive(Debug, Clone, Serialize)]
struct DrawDot {
    draw: usize,
    successes: u64,
    n: u64,
    rate: f64,
    /// The batch's page, relative to this one.
    page: String,
}

/// What a run over training draws calls its draws' experiments (`draws/drawK/KIND/`), when
/// `dir` is one: its `summary.json` says so.
fn draws_kind(dir: &Path) -> Option<&'static str> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let summary: serde_json::Value = serde_json::from_str(&text).ok()?;
    match summary.get("format")?.as_str()? {
        "cpt-arena-tunnel-draws" => Some("tunnel"),
        "cpt-arena-rehearsal-draws" => Some("rehearsal"),
        _ => None,
    }
}

/// A batch of a run over draws, `draws/drawK/KIND/CELL`: `(K, CELL, "draws/drawK/KIND")`.
fn split_draw(rel: &str, kind: &str) -> Option<(usize, String, String)> {
    let mut parts = rel.split('/');
    let (top, draw, k) = (parts.next()?, parts.next()?, parts.next()?);
    let index = draw.strip_prefix("draw")?.parse().ok()?;
    let cell = parts.collect::<Vec<_>>().join("/");
    (top == "draws" && k == kind && !cell.is_empty())
        .then(|| (index, cell, format!("{top}/{draw}/{k}")))
}

/// Gathers the batches of a run over draws into its cells, each cell in the order of its first
/// batch and its draws in draw order.
fn draw_groups(dir: &Path, kind: &str, batches: &[BatchEntry]) -> Vec<DrawGroup> {
    let mut groups: Vec<DrawGroup> = Vec::new();
    for b in batches {
        let Some((draw, cell, draw_dir)) = split_draw(&b.dir, kind) else {
            continue;
        };
        let dot = DrawDot {
            draw,
            successes: b.successes,
            n: b.n,
            rate: b.rate,
            page: b.page.clone(),
        };
        match groups.iter_mut().find(|g| g.cell == cell) {
            Some(g) => g.draws.push(dot),
            None => groups.push(DrawGroup {
                paper: paper_figure(&dir.join(&draw_dir), &cell, &b.controller),
                cell,
                controller: b.controller.clone(),
                draws: vec![dot],
                spread: crate::experiment::draws::Spread::of(&[]),
            }),
        }
    }
    for g in &mut groups {
        g.draws.sort_by_key(|d| d.draw);
        let per: Vec<(u64, u64)> = g.draws.iter().map(|d| (d.successes, d.n)).collect();
        g.spread = crate::experiment::draws::Spread::of(&per);
    }
    groups
}

/// Every batch directory under `dir` (depth first, in name order).
fn find_batches(dir: &Path, found: &mut Vec<PathBuf>) -> Result<(), ViewError> {
    if dir.join("experiment.json").is_file() {
        found.push(dir.to_path_buf());
        return Ok(());
    }
    let entries = std::fs::read_dir(dir).map_err(|cause| ViewError::Io {
        path: dir.to_path_buf(),
        cause,
    })?;
    let mut subdirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    subdirs.sort();
    for d in subdirs {
        find_batches(&d, found)?;
    }
    Ok(())
}

fn write_batches_view(
    dir: &Path,
    out: &Path,
    options: &ViewOptions,
) -> Result<ViewReport, ViewError> {
    let mut found = Vec::new();
    find_batches(dir, &mut found)?;
    if found.is_empty() {
        return Err(ViewError::NotADirectoryWeView(dir.to_path_buf()));
    }
    let root = out.parent().unwrap_or(Path::new("."));
    let mut batches = Vec::new();
    let mut pages = vec![out.to_path_buf()];
    let mut notes = Vec::new();
    let mut resimulated = 0;
    // The batches of one directory that sense the same recorded odour share its fit.
    let mut odours = OdourCache::new();
    let draws = draws_kind(dir);
    for b in &found {
        let batch_page = b.join("view.html");
        let sub = ViewOptions {
            out: Some(batch_page.clone()),
            ..options.clone()
        };
        let report = write_batch_view(b, &batch_page, &sub, &mut odours)?;
        resimulated += report.resimulated;
        pages.extend(report.pages);
        let rel = b.strip_prefix(dir).unwrap_or(b).display().to_string();
        notes.extend(report.notes.iter().map(|n| format!("{rel}: {n}")));
        let (experiment, rows) = read_batch(b)?;
        let s = Summary::of(&rows, &experiment);
        let page_rel = relative(root, &batch_page);
        // a draw's batch has the figure of its own draw's experiment
        let paper = match draws.and_then(|kind| split_draw(&rel, kind)) {
            Some((_, cell, draw_dir)) => {
                paper_figure(&dir.join(draw_dir), &cell, &experiment.inputs.controller)
            }
            None => paper_figure(dir, &rel, &experiment.inputs.controller),
        };
        batches.push(BatchEntry {
            dir: rel,
            page: page_rel,
            controller: experiment.inputs.controller.clone(),
            scale: experiment.inputs.displacement_scale.clone(),
            n: s.n,
            successes: s.successes,
            rate: s.rate,
            ci: s.rate_ci95,
            median_tts: s.time_to_source_s.as_ref().map(|q| q.median),
            paper,
        });
    }
    // The directory's own figures, inlined as they are.
    let mut figures = Vec::new();
    for name in ["rehearsal.svg", "sweep.svg", "tunnel.svg"] {
        let path = dir.join(name);
        if path.is_file() {
            figures.push((name.to_string(), read(&path)?));
        }
    }
    let groups = draws.map_or_else(Vec::new, |kind| draw_groups(dir, kind, &batches));
    let data = BatchesData {
        title: format!("{}: {} batches", dir.display(), batches.len()),
        batches,
        groups,
        notes: notes.clone(),
    };
    write_result(out, page::batches_page(&data, &figures).as_bytes())?;
    Ok(ViewReport {
        kind: "batches",
        page: out.to_path_buf(),
        pages,
        resimulated,
        notes,
    })
}

/// `path` relative to the directory `from` when it lies below it (else as given), with `/`.
fn relative(from: &Path, path: &Path) -> String {
    let rel = path.strip_prefix(from).unwrap_or(path);
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

#[cfg(test)]
mod tests;
