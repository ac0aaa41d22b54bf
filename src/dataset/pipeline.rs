//! The pipeline end to end: synthetic trials -> recordings -> appendix A -> appendix B ->
//! training CSV and summary. [`build_training`] is the same door for recordings made elsewhere.
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use super::DatasetError;
use super::explains::OdourExplains;
use super::interp::{InterpOptions, interpolate_recording};
use super::moth::{MothParams, MothVariability, run_trial};
use super::recording::Recording;
use super::rows::{Row, cap_rows, cap_rows_mirrored, select_trials, training_csv, trial_rows};
use crate::arena::Arena;
use crate::seeds::{self, MothTrialSeeds, PURPOSE_CAP, PURPOSE_MOTH, PURPOSE_SELECT, derive_seed};
use crate::stats::{Z_95, wilson_interval};
use crate::util::{InputFile, write_atomic};

/// Rows the default training set keeps \[ours]: an exact GP fit is O(N^3); at 1500 rows
/// `cpt-arena train` takes a few seconds in release, while the selected trials give several
/// thousand rows.
pub const DEFAULT_MAX_ROWS: usize = 1500;

/// How to turn recordings into a training set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BuildOptions {
    /// Seed of the trial choice and of the row cap.
    pub seed: u64,
    /// Rows kept at most (a seeded subsample beyond).
    pub max_rows: usize,
    /// How to interpolate the sensor array (appendix A).
    pub interp: InterpOptions,
    /// Each row enters with its mirror image about the wind axis ([`super::rows::mirror_row`]);
    /// the row cap keeps pairs. `false` is the paper's literal procedure.
    pub mirror: bool,
}

/// Whether the training set's rows enter with their mirror images by default: see
/// [`BuildOptions::mirror`] and the README's section on the training pipeline for why.
pub const DEFAULT_MIRROR: bool = true;

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            seed: 1,
            max_rows: DEFAULT_MAX_ROWS,
            interp: InterpOptions::default(),
            mirror: DEFAULT_MIRROR,
        }
    }
}

/// One trial as the summary reports it (figures from the recording's frames).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSummary {
    /// Recording file name.
    pub recording: String,
    /// Frames (rows) in the recording.
    pub frames: usize,
    /// A frame lies within the arena's success radius of the source.
    pub success: bool,
    /// Time of the last frame, s.
    pub duration_s: f64,
    /// Sum of the frame-to-frame distances, m.
    pub path_length_m: f64,
    /// Path length over duration, m/s.
    pub mean_speed_mps: f64,
    /// Chosen for the training set.
    pub selected: bool,
    /// Rows this trial gave before the cap, mirror images included (0 when not selected).
    pub rows: usize,
    /// Median of the appendix-A windows' length scales, m (selected trials).
    pub median_length_scale_m: Option<f64>,
}

/// Success rate with its 95 % Wilson interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuccessRate {
    /// Trials that reached the source.
    pub successes: u64,
    /// Trials in all.
    pub trials: u64,
    /// `successes / trials` (0 when there are no trials).
    pub rate: f64,
    /// 95 % Wilson score interval of the rate (low, high).
    pub wilson_95: (f64, f64),
}

impl SuccessRate {
    /// The rate and its interval from the two counts.
    pub fn new(successes: u64, trials: u64) -> Self {
        SuccessRate {
            successes,
            trials,
            rate: if trials > 0 {
                successes as f64 / trials as f64
            } else {
                0.0
            },
            wilson_95: wilson_interval(successes, trials, Z_95),
        }
    }
}

/// What a build produced.
#[derive(Debug, Clone)]
pub struct BuildResult {
    /// Every recording, in the given order.
    pub trials: Vec<TrialSummary>,
    /// Success rate over all recordings.
    pub success: SuccessRate,
    /// Mean over trials of each trial's mean speed, m/s.
    pub mean_speed_mps: f64,
    /// Rows of the selected trials before the cap (mirror images included).
    pub rows_total: usize,
    /// The training rows (after the cap; with `mirror`, each followed by its mirror image).
    pub rows: Vec<Row>,
    /// Whether the rows were mirrored ([`BuildOptions::mirror`]).
    pub mirrored: bool,
}

fn is_success(arena: &Arena, rec: &Recording) -> bool {
    (0..rec.len())
        .any(|i| arena.distance_to_source(rec.x_m[i], rec.y_m[i]) <= arena.success_radius_m)
}

fn path_length(rec: &Recording) -> f64 {
    (1..rec.len())
        .map(|i| (rec.x_m[i] - rec.x_m[i - 1]).hypot(rec.y_m[i] - rec.y_m[i - 1]))
        .sum()
}

/// Appendix A and B over named recordings (in the given order): success from the frames,
/// half of all trials chosen among the successful ones, interpolation, rows, cap.
pub fn build_training(
    arena: &Arena,
    recordings: &[(String, Recording)],
    opts: &BuildOptions,
) -> Result<BuildResult, DatasetError> {
    let array = DatasetError::require_array(arena)?;
    let least = if opts.mirror { 2 } else { 1 };
    if opts.max_rows < least {
        return Err(DatasetError::InvalidOption {
            field: "max_rows",
            problem: format!(
                "{} keeps no training row (at least {least}{})",
                opts.max_rows,
                if opts.mirror {
                    ": a row and its mirror image"
                } else {
                    ""
                }
            ),
        });
    }
    let positions = array.positions();
    let success: Vec<bool> = recordings
        .iter()
        .map(|(_, r)| is_success(arena, r))
        .collect();
    let k = success.iter().filter(|&&s| s).count();
    if k == 0 {
        return Err(DatasetError::NoSuccessfulTrials {
            trials: recordings.len(),
            radius_m: arena.success_radius_m,
        });
    }
    let chosen = select_trials(&success, derive_seed(opts.seed, 0, PURPOSE_SELECT));
    let per_trial: Vec<(Vec<Row>, Option<f64>)> = chosen
        .par_iter()
        .map(|&i| {
            let rec = &recordings[i].1;
            let (c, kernels) = interpolate_recording(&positions, rec, &opts.interp)?;
            let mut ls: Vec<f64> = kernels.iter().map(|k| k.length_scales[0]).collect();
            ls.sort_by(f64::total_cmp);
            let rows = trial_rows(&c, &rec.x_m, &rec.y_m, arena.wind.direction_rad);
            Ok((rows, ls.get(ls.len() / 2).copied()))
        })
        .collect::<Result<_, DatasetError>>()?;
    let mut trials: Vec<TrialSummary> = recordings
        .iter()
        .zip(&success)
        .map(|((name, rec), &ok)| {
            let duration = rec.t_s.last().copied().unwrap_or(0.0);
            let path = path_length(rec);
            TrialSummary {
                recording: name.clone(),
                frames: rec.len(),
                success: ok,
                duration_s: duration,
                path_length_m: path,
                mean_speed_mps: if duration > 0.0 { path / duration } else { 0.0 },
                selected: false,
                rows: 0,
                median_length_scale_m: None,
            }
        })
        .collect();
    let images = if opts.mirror { 2 } else { 1 };
    let mut all = Vec::new();
    for (&i, (rows, ls)) in chosen.iter().zip(per_trial) {
        trials[i].selected = true;
        trials[i].rows = images * rows.len();
        trials[i].median_length_scale_m = ls;
        all.extend(rows);
    }
    let rows_total = images * all.len();
    let cap_seed = derive_seed(opts.seed, 0, PURPOSE_CAP);
    let rows = if opts.mirror {
        cap_rows_mirrored(all, opts.max_rows, cap_seed)
    } else {
        cap_rows(all, opts.max_rows, cap_seed)
    };
    let mean_speed_mps =
        trials.iter().map(|t| t.mean_speed_mps).sum::<f64>() / trials.len().max(1) as f64;
    Ok(BuildResult {
        success: SuccessRate::new(k as u64, recordings.len() as u64),
        trials,
        mean_speed_mps,
        rows_total,
        rows,
        mirrored: opts.mirror,
    })
}

/// Resample `k` of `recordings`: as many recordings as there are, drawn with replacement
/// (a bootstrap over trials), from [`crate::seeds::PURPOSE_BOOTSTRAP`] of `seed` and `k`. A
/// recording drawn twice enters twice, named `NAME#2` the second time.
pub fn bootstrap_recordings(
    recordings: &[(String, Recording)],
    seed: u64,
    k: usize,
) -> Vec<(String, Recording)> {
    use rand::RngExt;
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(derive_seed(
        seed,
        k as u64,
        crate::seeds::PURPOSE_BOOTSTRAP,
    ));
    let n = recordings.len();
    let mut times = vec![0usize; n];
    (0..n)
        .map(|_| {
            let i = rng.random_range(0..n);
            times[i] += 1;
            let (name, rec) = &recordings[i];
            let name = if times[i] == 1 {
                name.clone()
            } else {
                format!("{name}#{}", times[i])
            };
            (name, rec.clone())
        })
        .collect()
}

/// Reads every `*.csv` of `dir` (sorted by name) as a recording of `arena`'s array.
pub fn read_recordings_dir(
    dir: &Path,
    arena: &Arena,
) -> Result<Vec<(String, Recording)>, DatasetError> {
    let array = DatasetError::require_array(arena)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| DatasetError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv") && p.is_file())
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(DatasetError::NoRecordings {
            path: dir.to_path_buf(),
        });
    }
    let name = arena.display_origin().display().to_string();
    files
        .iter()
        .map(|p| {
            let rec = Recording::read_csv(p, array.len(), &name)?;
            rec.check_against(p, arena)?;
            if rec.len() < 4 {
                return Err(DatasetError::TooShort {
                    path: p.clone(),
                    frames: rec.len(),
                    min: 4,
                });
            }
            let file = p
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            Ok((file, rec))
        })
        .collect()
}

/// The synthetic experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthOptions {
    /// Moths [paper: 10].
    pub moths: usize,
    /// Trials per moth [paper: 2].
    pub trials_per_moth: usize,
    /// Master seed of everything.
    pub seed: u64,
    /// The population's typical moth.
    pub moth: MothParams,
    /// How each moth differs from the typical one.
    pub variability: MothVariability,
    /// How the recordings become the training set.
    pub build: BuildOptions,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            moths: 10,
            trials_per_moth: 2,
            seed: 1,
            moth: MothParams::default(),
            variability: MothVariability::default(),
            build: BuildOptions::default(),
        }
    }
}

/// The beside-file of a synthetic recording: what made it.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingMeta {
    /// The arena file (path and hash).
    pub arena: InputFile,
    /// The arena's name.
    pub arena_name: String,
    /// The experiment's master seed ([`SynthOptions::seed`]).
    pub master_seed: u64,
    /// Index of the moth (0-based).
    pub moth: usize,
    /// Index of the trial of that moth (0-based).
    pub trial: usize,
    /// The seeds this trial ran with.
    pub seeds: MothTrialSeeds,
    /// This moth's parameters (the typical moth with its variability drawn).
    pub moth_params: MothParams,
    /// The moth reached the source (checked at the camera frames).
    pub success: bool,
    /// Time at the end of the trial, s.
    pub time_s: f64,
    /// Hits (rising edges on either antenna).
    pub hits: u64,
    /// Length walked in simulation (every step, not only the frames), m.
    pub path_length_m: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Always `cpt-arena-dataset-summary`.
    pub format: &'static str,
    /// Version of this format (2: with `odour_explains`; 3: with `mirrored` and the model's
    /// steady drift).
    pub version: u64,
    /// The arena file (path and hash).
    pub arena: InputFile,
    /// The arena's name.
    pub arena_name: String,
    /// The options the experiment ran with.
    pub options: SynthOptions,
    /// Success rate over all trials, judged from the recordings' frames.
    pub success: SuccessRate,
    /// Mean over trials of each trial's path length over duration, m/s (the camera's frames).
    pub mean_speed_mps: f64,
    /// Recording file names chosen for the training set.
    pub selected_trials: Vec<String>,
    /// Rows of the selected trials before the cap.
    pub rows_total: usize,
    /// Rows in training.csv.
    pub rows_kept: usize,
    /// Whether every row entered with its mirror image about the wind axis
    /// ([`BuildOptions::mirror`]).
    pub mirrored: bool,
    /// How much of the training rows' displacement the odour history explains.
    pub odour_explains: OdourExplains,
    /// Every trial, in recording order.
    pub trials: Vec<TrialSummary>,
}

/// Runs the synthetic experiment in `arena` (read from `arena_path`) and writes
/// `out/recordings/*.csv` (+ `.json`), `out/training.csv` and `out/summary.json`. The training
/// set is built from the written recordings, exactly as `dataset build` would.
pub fn synth(
    arena: &Arena,
    arena_path: &Path,
    out: &Path,
    opts: &SynthOptions,
) -> Result<Summary, DatasetError> {
    for (field, value) in [
        ("moths", opts.moths),
        ("trials_per_moth", opts.trials_per_moth),
    ] {
        if value == 0 {
            return Err(DatasetError::InvalidOption {
                field,
                problem: "need at least one moth and one trial per moth".into(),
            });
        }
    }
    opts.moth
        .validate()
        .map_err(|(f, p)| DatasetError::InvalidOption {
            field: "moth",
            problem: format!("{f}: {p}"),
        })?;
    DatasetError::require_array(arena)?;
    let arena_file = InputFile::hash(arena_path).map_err(|e| DatasetError::io(arena_path, e))?;
    let rec_dir = out.join("recordings");
    std::fs::create_dir_all(&rec_dir).map_err(|e| DatasetError::io(&rec_dir, e))?;

    let moths: Vec<MothParams> = (0..opts.moths)
        .map(|m| {
            let mut rng = seeds::purpose_stream_of(opts.seed, m as u64, PURPOSE_MOTH);
            opts.moth.draw(&opts.variability, &mut rng)
        })
        .collect();
    let n = opts.moths * opts.trials_per_moth;
    let names: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "moth{:02}-trial{}.csv",
                i / opts.trials_per_moth,
                i % opts.trials_per_moth
            )
        })
        .collect();
    (0..n)
        .into_par_iter()
        .map(|i| {
            let m = i / opts.trials_per_moth;
            let seeds = seeds::moth_trial_seeds(opts.seed, i as u64);
            let outcome = run_trial(arena, &moths[m], seeds)?;
            let csv = rec_dir.join(&names[i]);
            write_atomic(&csv, outcome.recording.to_csv().as_bytes())
                .map_err(|e| DatasetError::io(&csv, e))?;
            let meta = RecordingMeta {
                arena: arena_file.clone(),
                arena_name: arena.name.clone(),
                master_seed: opts.seed,
                moth: m,
                trial: i % opts.trials_per_moth,
                seeds,
                moth_params: moths[m].clone(),
                success: outcome.success(),
                time_s: outcome.end.end_time_s,
                hits: outcome.hits,
                path_length_m: outcome.end.path_length_m,
            };
            let json = csv.with_extension("json");
            let mut text = serde_json::to_string_pretty(&meta).expect("meta serialises");
            text.push('\n');
            write_atomic(&json, text.as_bytes()).map_err(|e| DatasetError::io(&json, e))
        })
        .collect::<Result<Vec<()>, DatasetError>>()?;

    // Build from the files just written: the same path as `dataset build`.
    let array_len = arena.sensor_array.as_ref().map_or(0, |a| a.len());
    let origin = arena.display_origin().display().to_string();
    let recordings: Vec<(String, Recording)> = names
        .iter()
        .map(|nm| {
            let p = rec_dir.join(nm);
            Ok((nm.clone(), Recording::read_csv(&p, array_len, &origin)?))
        })
        .collect::<Result<_, DatasetError>>()?;
    let built = build_training(arena, &recordings, &opts.build)?;
    let training = out.join("training.csv");
    write_atomic(&training, training_csv(&built.rows).as_bytes())
        .map_err(|e| DatasetError::io(&training, e))?;
    let summary = Summary {
        format: "cpt-arena-dataset-summary",
        version: 3,
        arena: arena_file,
        arena_name: arena.name.clone(),
        options: opts.clone(),
        success: built.success.clone(),
        mean_speed_mps: built.mean_speed_mps,
        selected_trials: built
            .trials
            .iter()
            .filter(|t| t.selected)
            .map(|t| t.recording.clone())
            .collect(),
        rows_total: built.rows_total,
        rows_kept: built.rows.len(),
        mirrored: built.mirrored,
        odour_explains: OdourExplains::of(&built.rows, built.mirrored)?,
        trials: built.trials,
    };
    let path = out.join("summary.json");
    let mut text = serde_json::to_string_pretty(&summary).expect("summary serialises");
    text.push('\n');
    write_atomic(&path, text.as_bytes()).map_err(|e| DatasetError::io(&path, e))?;
    Ok(summary)
}
