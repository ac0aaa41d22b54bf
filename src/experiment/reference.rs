//! What a rehearsal is held against: real trials, per controller. By default, in the paper's
//! own arena (`arenas/robot-open.toml`'s field, source, start, wind, valve, obstacles and
//! success radius), the paper's real robot [paper 6.2, figure 15a: GP 12/20, P-Moth 8/20];
//! anywhere else nothing, unless a lab gives its own with `rehearse --reference FILE`:
//!
//! ```toml
//! name = "our lab, November"      # shown beside the simulated rates
//! [[controller]]
//! name = "gp"                     # a rehearsed batch: gp, pmoth, casting, external, upwind, gp-no-odour
//! successes = 9
//! trials = 20
//! times_to_source_s = [41.0, 63.5] # optional: the successes' times, s
//! trajectories = "real/gp"         # optional: a folder of CSVs t_s,x_m,y_m, one per real trial
//! ```
//!
//! `view` draws the real trajectories over the simulated ones.
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::arena::Arena;
use crate::stats::{Z_95, wilson_interval};

/// The paper's arena, as shipped: a rehearsal in an arena of the same set-up is compared with
/// the paper's real robot by default.
const PAPERS_ARENA: &str = include_str!("../../arenas/robot-open.toml");

/// A reference: real trials per controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// What the trials are (a lab and a date, or the paper), shown beside the simulated rates.
    pub name: String,
    /// One entry per controller that ran on the real robot.
    #[serde(rename = "controller")]
    pub controllers: Vec<ReferenceEntry>,
}

/// One controller's real trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceEntry {
    /// The rehearsed batch it is held against (`gp`, `pmoth`, `casting`, `external`, ...).
    pub name: String,
    /// Trials that reached the source.
    pub successes: u64,
    /// Trials run.
    pub trials: u64,
    /// The successes' times to source, s (optional; at most `successes` of them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub times_to_source_s: Vec<f64>,
    /// A folder of the real trials' trajectories (optional, relative to the reference file):
    /// one CSV per trial, `t_s,x_m,y_m` in the arena's world frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectories: Option<String>,
    /// The real trajectories' points, m, per trial ([x, y] in the world frame): read from
    /// `trajectories` at load, or given inline.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub paths_m: Vec<Vec<[f64; 2]>>,
}

impl ReferenceEntry {
    /// `successes / trials`.
    pub fn rate(&self) -> f64 {
        self.successes as f64 / self.trials as f64
    }

    /// The rate's 95 % Wilson interval, [low, high].
    pub fn rate_ci95(&self) -> [f64; 2] {
        let (lo, hi) = wilson_interval(self.successes, self.trials, Z_95);
        [lo, hi]
    }

    /// The median time to source of the real successes, s (None without times).
    pub fn median_time_s(&self) -> Option<f64> {
        let mut t = self.times_to_source_s.clone();
        if t.is_empty() {
            return None;
        }
        t.sort_by(f64::total_cmp);
        let n = t.len();
        Some(if n % 2 == 1 {
            t[n / 2]
        } else {
            0.5 * (t[n / 2 - 1] + t[n / 2])
        })
    }
}

/// Why a reference file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReferenceError {
    /// The file could not be read.
    #[error("{}: cannot read the reference: {cause}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        cause: std::io::Error,
    },
    /// The file is not a reference's TOML (a syntax error, an unknown or missing key).
    #[error("{}: {problem}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        problem: String,
    },
    /// A value is out of range.
    #[error("{}: controller `{controller}`: {problem}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The entry.
        controller: String,
        /// What is wrong.
        problem: String,
    },
}

impl Reference {
    /// The paper's real robot [paper 6.2, figure 15a]: GP 12/20, P-Moth 8/20.
    pub fn paper() -> Reference {
        let entry = |name: &str, successes| ReferenceEntry {
            name: name.into(),
            successes,
            trials: 20,
            times_to_source_s: Vec::new(),
            trajectories: None,
            paths_m: Vec::new(),
        };
        Reference {
            name: "the paper's real robot".into(),
            controllers: vec![entry("gp", 12), entry("pmoth", 8)],
        }
    }

    /// Reads and checks a reference file: at least one controller, each named once, with at
    /// least one trial, no more successes than trials, and at most as many finite, non-negative
    /// times as successes.
    ///
    /// # Errors
    /// An unreadable file, bad TOML or an unknown key, and any value out of range, with the
    /// file and the controller.
    pub fn load(path: &Path) -> Result<Reference, ReferenceError> {
        let text = crate::util::read_input(path).map_err(|cause| ReferenceError::Read {
            path: path.to_path_buf(),
            cause,
        })?;
        let mut reference: Reference =
            toml::from_str(&text).map_err(|e| ReferenceError::Format {
                path: path.to_path_buf(),
                problem: crate::util::shorten_lines(&e.to_string()),
            })?;
        let bad = |controller: &str, problem: String| ReferenceError::Field {
            path: path.to_path_buf(),
            controller: controller.to_string(),
            problem,
        };
        if reference.controllers.is_empty() {
            return Err(ReferenceError::Format {
                path: path.to_path_buf(),
                problem: "no [[controller]] entry: give at least one controller's real trials"
                    .into(),
            });
        }
        for (i, c) in reference.controllers.iter().enumerate() {
            if reference.controllers[..i].iter().any(|o| o.name == c.name) {
                return Err(bad(&c.name, "given twice".into()));
            }
            if c.trials == 0 {
                return Err(bad(&c.name, "`trials` must be at least 1".into()));
            }
            if c.successes > c.trials {
                return Err(bad(
                    &c.name,
                    format!(
                        "`successes` ({}) exceeds `trials` ({})",
                        c.successes, c.trials
                    ),
                ));
            }
            if c.times_to_source_s.len() as u64 > c.successes {
                return Err(bad(
                    &c.name,
                    format!(
                        "{} `times_to_source_s` for {} successes",
                        c.times_to_source_s.len(),
                        c.successes
                    ),
                ));
            }
            if let Some(t) = c
                .times_to_source_s
                .iter()
                .find(|t| !(t.is_finite() && **t >= 0.0))
            {
                return Err(bad(
                    &c.name,
                    format!("`times_to_source_s` holds {t}: times are finite and not negative"),
                ));
            }
        }
        let base = path.parent().unwrap_or(Path::new("."));
        for c in &mut reference.controllers {
            if let Some(dir) = &c.trajectories {
                let dir = base.join(dir);
                c.paths_m = read_trajectories(&dir).map_err(|problem| ReferenceError::Field {
                    path: path.to_path_buf(),
                    controller: c.name.clone(),
                    problem: format!("trajectories {}: {problem}", dir.display()),
                })?;
            }
            if let Some(bad) = c
                .paths_m
                .iter()
                .flatten()
                .find(|p| !p.iter().all(|v| v.is_finite()))
            {
                return Err(bad_path(
                    path,
                    &c.name,
                    format!("a trajectory point {bad:?} is not finite"),
                ));
            }
        }
        Ok(reference)
    }

    /// The entry for the batch `name`, if the reference has one.
    pub fn entry(&self, name: &str) -> Option<&ReferenceEntry> {
        self.controllers.iter().find(|c| c.name == name)
    }
}

fn bad_path(path: &Path, controller: &str, problem: String) -> ReferenceError {
    ReferenceError::Field {
        path: path.to_path_buf(),
        controller: controller.to_string(),
        problem,
    }
}

/// At most this many real trajectories per controller, and points per trajectory.
const MAX_TRAJECTORIES: usize = 1000;
const MAX_POINTS: usize = 100_000;

/// Every `*.csv` of `dir`, in name order: a header `t_s,x_m,y_m` (more columns allowed after
/// them), then one row per sample; the (x, y) points, m.
fn read_trajectories(dir: &Path) -> Result<Vec<Vec<[f64; 2]>>, String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err("holds no .csv file".into());
    }
    if files.len() > MAX_TRAJECTORIES {
        return Err(format!(
            "{} files, more than {MAX_TRAJECTORIES}",
            files.len()
        ));
    }
    let mut out = Vec::new();
    for file in files {
        let name = file.display().to_string();
        let text = crate::util::read_input(&file).map_err(|e| format!("{name}: {e}"))?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .map(str::trim)
            .collect();
        if header.get(..3) != Some(&["t_s", "x_m", "y_m"][..]) {
            return Err(format!("{name}: line 1 must begin t_s,x_m,y_m"));
        }
        let mut points = Vec::new();
        for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| -> Result<f64, String> {
                f.get(i)
                    .and_then(|v| v.trim().parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "{name}: line {}: column {} is not a finite number",
                            k + 2,
                            i + 1
                        )
                    })
            };
            num(0)?;
            points.push([num(1)?, num(2)?]);
            if points.len() > MAX_POINTS {
                return Err(format!("{name}: more than {MAX_POINTS} rows"));
            }
        }
        if points.len() < 2 {
            return Err(format!("{name}: fewer than 2 rows"));
        }
        out.push(points);
    }
    Ok(out)
}

/// True when `arena` is the paper's set-up: the shipped `robot-open`'s field, source, starts,
/// wind, valve schedule, obstacles and success radius (its plume, clocks, name and time limit
/// may differ).
pub fn is_papers_arena(arena: &Arena) -> bool {
    let Ok(paper) = Arena::from_toml_str(PAPERS_ARENA, "arenas/robot-open.toml") else {
        return false;
    };
    arena.field == paper.field
        && arena.source == paper.source
        && arena.starts == paper.starts
        && arena.wind == paper.wind
        && arena.emission == paper.emission
        && arena.obstacles == paper.obstacles
        && arena.success_radius_m == paper.success_radius_m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ref.toml");
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn a_reference_reads_and_its_rate_has_the_wilson_interval() {
        let (_d, p) = write(
            "name = \"lab\"\n[[controller]]\nname = \"gp\"\nsuccesses = 12\ntrials = 20\ntimes_to_source_s = [30.0, 50.0, 40.0]\n",
        );
        let r = Reference::load(&p).unwrap();
        let gp = r.entry("gp").unwrap();
        assert_eq!(gp.rate(), 0.6);
        let [lo, hi] = gp.rate_ci95();
        assert!(
            (lo - 0.387).abs() < 1e-3 && (hi - 0.781).abs() < 1e-3,
            "{lo} {hi}"
        );
        assert_eq!(gp.median_time_s(), Some(40.0));
        assert_eq!(Reference::paper().entry("gp").unwrap().rate(), 0.6);
    }

    #[test]
    fn a_bad_reference_is_refused_naming_the_file_and_the_controller() {
        for (text, needle) in [
            (
                "name = \"l\"\n[[controller]]\nname = \"gp\"\nsuccesses = 21\ntrials = 20\n",
                "exceeds",
            ),
            (
                "name = \"l\"\n[[controller]]\nname = \"gp\"\nsuccesses = 0\ntrials = 0\n",
                "at least 1",
            ),
            ("name = \"l\"\ncontroller = []\n", "no [[controller]]"),
            (
                "name = \"l\"\n[[controller]]\nname = \"gp\"\nsuccesses = 1\ntrials = 2\nrate = 0.5\n",
                "rate",
            ),
            (
                "name = \"l\"\n[[controller]]\nname = \"gp\"\nsuccesses = 1\ntrials = 2\n[[controller]]\nname = \"gp\"\nsuccesses = 1\ntrials = 2\n",
                "twice",
            ),
            (
                "name = \"l\"\n[[controller]]\nname = \"gp\"\nsuccesses = 1\ntrials = 2\ntimes_to_source_s = [1.0, 2.0]\n",
                "for 1 successes",
            ),
        ] {
            let (_d, p) = write(text);
            let e = Reference::load(&p).unwrap_err().to_string();
            assert!(e.contains("ref.toml") && e.contains(needle), "{e}");
        }
    }

    #[test]
    fn only_the_papers_set_up_is_the_papers_arena() {
        let paper = Arena::from_toml_str(PAPERS_ARENA, "robot-open.toml").unwrap();
        assert!(is_papers_arena(&paper));
        let mut moved = paper.clone();
        moved.starts[0].y_m += 0.2;
        assert!(!is_papers_arena(&moved));
        let mut refit = paper.clone();
        refit.plume.meander_gain *= 2.0;
        assert!(is_papers_arena(&refit));
    }
}
