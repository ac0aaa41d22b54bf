//! Merging the shards of one batch into what one machine would have written.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::layout::{difference, write_json};
use super::{BatchError, Experiment, Summary, io, read_batch, write_summary};
use crate::util::write_atomic;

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
    /// Some shards are unfinished or torn (and perhaps others missing): every one of them, a
    /// line each, so that a job array's failed tasks can be resubmitted at once.
    #[error(
        "the shards are not all finished:\n{}\nresubmit those shards (the same command, with --resume for an unfinished or torn one), then merge again",
        problems.join("\n")
    )]
    Incomplete {
        /// One line per unfinished, torn or missing shard.
        problems: Vec<String>,
    },
    /// Some shards of the batch were not given.
    #[error("{}", missing_words(missing, *count))]
    Missing {
        /// The missing shard numbers, comma-separated (`all` when no shard was readable).
        missing: String,
        /// K, the number of shards.
        count: u64,
    },
}

/// "shard 1 of 4 is missing", "shards 1, 3 of 4 are missing".
fn missing_words(missing: &str, count: u64) -> String {
    match (missing, missing.contains(',')) {
        ("all", _) => "no shard was given".into(),
        (_, false) => format!("shard {missing} of {count} is missing"),
        (_, true) => format!("shards {missing} of {count} are missing"),
    }
}

/// Merges the shard directories of one batch into `out`: the same `experiment.json`,
/// `trials.jsonl` and `summary.json` that one machine would have written.
pub fn merge_shards(dirs: &[PathBuf], out: &Path) -> Result<Summary, MergeError> {
    let mut first: Option<Experiment> = None;
    let mut seen = BTreeMap::new();
    let mut first_count = None;
    let mut owner: BTreeMap<u64, &PathBuf> = BTreeMap::new();
    let mut rows = Vec::new();
    let mut broken: Vec<String> = Vec::new();
    for dir in dirs {
        let (exp, mut shard_rows) = match read_batch(dir) {
            Ok(read) => read,
            // A torn or unreadable shard: listed with the others, not the first one alone.
            Err(e @ BatchError::BadRow { .. }) => {
                broken.push(format!("  {e}"));
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        let Some(shard) = exp.shard else {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: "is not a shard (run with --shard I/K)".into(),
            });
        };
        let whole = Experiment {
            shard: None,
            shard_from: None,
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
        let count = *first_count.get_or_insert(shard.count);
        if shard.count != count {
            return Err(MergeError::Mismatch {
                dir: dir.clone(),
                problem: format!(
                    "is shard {shard}, but the first shard given is one of {count}: the shards of one batch share their count"
                ),
            });
        }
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
            broken.push(format!(
                "  {}: shard {shard} has {} of its {expected} trials: finish it with --resume",
                dir.display(),
                shard_rows.len()
            ));
            continue;
        }
        let own: std::collections::BTreeSet<u64> = exp.indices().collect();
        for r in &shard_rows {
            if !own.contains(&r.index) {
                return Err(MergeError::Mismatch {
                    dir: dir.clone(),
                    problem: format!(
                        "holds trial {}, which is not one of shard {shard}'s",
                        r.index
                    ),
                });
            }
            if let Some(prev) = owner.insert(r.index, dir) {
                return Err(MergeError::Mismatch {
                    dir: dir.clone(),
                    problem: format!(
                        "trial {} is also in {}: the shards overlap",
                        r.index,
                        prev.display()
                    ),
                });
            }
        }
        rows.append(&mut shard_rows);
    }
    let Some(experiment) = first else {
        if !broken.is_empty() {
            return Err(MergeError::Incomplete { problems: broken });
        }
        return Err(MergeError::Missing {
            missing: "all".into(),
            count: 0,
        });
    };
    let count = first_count.unwrap_or(1);
    let missing: Vec<String> = (0..count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| i.to_string())
        .collect();
    if !broken.is_empty() {
        if !missing.is_empty() {
            let (shards, are) = match missing.len() {
                1 => ("shard", "is"),
                _ => ("shards", "are"),
            };
            broken.push(format!(
                "  {shards} {} of {count} {are} missing or unreadable",
                missing.join(", ")
            ));
        }
        return Err(MergeError::Incomplete { problems: broken });
    }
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
    write_json(&exp_path, &experiment)?;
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
