//! End-to-end runs of `cpt-arena plume fit` through the real binary: a short log that the
//! simulator made, a few evaluations (the 20 % recovery is tests/it/plume_fit.rs's, through the
//! library), the fitted table read back into an arena, and bad input refused.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use cpt_arena::arena::Arena;
use cpt_arena::experiment::plume_fit::{FitParameter, simulated_log};
use cpt_arena::experiment::plume_map::stats::wind_frame_point;
use cpt_arena::sensor::Mics5524Params;

const BIN: &str = env!("CARGO_BIN_EXE_cpt-arena");

fn arena_path(name: &str) -> PathBuf {
    PathBuf::from(format!("{}/arenas/{name}.toml", env!("CARGO_MANIFEST_DIR")))
}

fn fit(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(["plume", "fit"])
        .args(args)
        .output()
        .unwrap()
}

/// A 12 s log of robot-open with its meander 1.3 times the arena's, at three points.
fn write_log(dir: &Path) -> PathBuf {
    let base = Arena::load(arena_path("robot-open")).unwrap();
    let mut real = base.clone();
    let m = FitParameter::MeanderStd;
    m.set(&mut real.plume, 1.3 * m.get(&base.plume));
    let points: Vec<(f64, f64)> = [(0.75, 0.0), (1.5, 0.0), (1.5, 0.15)]
        .iter()
        .map(|&(d, s)| wind_frame_point(&base, d, s))
        .collect();
    let log = simulated_log(&real, 5, &points, 12.0, &Mics5524Params::default());
    let path = dir.join("room.csv");
    std::fs::write(&path, log.to_csv()).unwrap();
    path
}

#[test]
fn fit_writes_a_plume_table_an_arena_reads_and_the_same_log_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path());
    let arena = arena_path("robot-open");
    let out = dir.path().join("fit/fitted.toml");
    let args = [
        "--log",
        log.to_str().unwrap(),
        "--arena",
        arena.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--param",
        "meander_std_mps",
        "--seeds",
        "1",
        "--max-evaluations",
        "4",
    ];
    let o = fit(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(
        stdout.contains("meander_std_mps") && stdout.contains(" -> "),
        "{stdout}"
    );
    assert!(
        stdout.contains("(1.500, 0.150)"),
        "a row per point: {stdout}"
    );
    let toml = std::fs::read_to_string(&out).unwrap();
    assert!(
        toml.starts_with("# Fitted by cpt-arena plume fit from ")
            && toml.contains("room.csv")
            && toml.contains("Units: SI"),
        "{toml}"
    );
    assert!(toml.contains("\n[plume]\nmeander_gain = "), "{toml}");
    let json_text = std::fs::read_to_string(dir.path().join("fit/fitted.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&json_text).unwrap();
    assert_eq!(json["format"], "cpt-arena-plume-fit");
    assert_eq!(json["parameters"][0]["parameter"], "meander_std_mps");
    assert_eq!(json["points"].as_array().unwrap().len(), 3);
    assert!(json["points"][1]["log"]["intermittency"].is_number());
    let evaluations = json["evaluations"].as_u64().unwrap();
    assert!((2..=4).contains(&evaluations), "{evaluations}");

    // The [plume] table replaces robot-open's own, as is, and carries the fitted value.
    let text = std::fs::read_to_string(&arena).unwrap();
    let (head, _) = text.split_once("\n[plume]\n").unwrap();
    let refitted = Arena::from_toml_str(&format!("{head}\n{toml}"), "refitted.toml").unwrap();
    let fitted = json["parameters"][0]["fitted"].as_f64().unwrap();
    assert!((refitted.plume.meander_std_mps() / fitted - 1.0).abs() < 1e-9);
    let base = Arena::load(&arena).unwrap();
    assert_eq!(
        refitted.plume.cluster_velocity_std_mps,
        base.plume.cluster_velocity_std_mps
    );

    // The same command again writes the same bytes.
    let o = fit(&args);
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(&out).unwrap(), toml);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("fit/fitted.json")).unwrap(),
        json_text
    );
}

/// Runs `plume fit` in robot-open on a log of `log_text` (None: a good log) with `extra` flags
/// and checks the one message: exit code 2, every needle in it, nothing written.
fn assert_refused(log_text: Option<&str>, extra: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let log = match log_text {
        Some(text) => {
            let path = dir.path().join("room.csv");
            std::fs::write(&path, text).unwrap();
            path
        }
        None => write_log(dir.path()),
    };
    let arena = arena_path("robot-open");
    let out = dir.path().join("fitted.toml");
    let mut args = vec![
        "--log",
        log.to_str().unwrap(),
        "--arena",
        arena.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = fit(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one message: {err}");
    assert!(err.starts_with("error: "), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(!out.exists(), "nothing written on an error");
}

/// `n` samples at 10 Hz at (x, y), after a header.
fn rows(x: f64, y: f64, n: usize) -> String {
    (0..n)
        .map(|i| format!("{:.1},{x},{y},0.12\n", i as f64 * 0.1))
        .collect()
}

#[test]
fn bad_logs_and_flags_are_refused_with_one_message_naming_the_file_line_and_field() {
    let header = "t_s,x_m,y_m,volts\n";
    assert_refused(
        Some("t_s,x_m,volts\n0,1,0.1\n"),
        &[],
        &["room.csv, line 1", "`y_m` column"],
    );
    assert_refused(
        Some(&format!("{header}0,1.5,0,0.12\n0.1,1.5,0,NaN\n")),
        &[],
        &["room.csv, line 3", "`volts`", "finite"],
    );
    assert_refused(
        Some(&format!(
            "{header}{}{}",
            rows(1.5, 0.0, 60),
            rows(3.0, 0.0, 60)
        )),
        &[],
        &["room.csv, line 62", "point (3, 0)", "outside the field"],
    );
    assert_refused(
        Some(&format!("{header}{}", rows(1.5, 0.0, 10))),
        &[],
        &["room.csv, line 2", "10 sample(s), at least 20"],
    );
    assert_refused(
        Some(&format!("{header}{}", rows(1.5, 0.0, 30))),
        &[],
        &["room.csv, line 2", "5 valve periods"],
    );
    assert_refused(Some(header), &[], &["room.csv: no samples"]);
    assert_refused(None, &["--param", "speed"], &["--param \"speed\""]);
    assert_refused(None, &["--seeds", "0"], &["--seeds"]);
    assert_refused(
        None,
        &["--max-evaluations", "1"],
        &["--max-evaluations", "first simplex"],
    );
    assert_refused(
        None,
        &["--param", "diffusivity_m2ps"],
        &["diffusivity_m2ps", "robot-open.toml", "start positive"],
    );
    // A log in the obstacle of robot-obstacle.
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("room.csv");
    std::fs::write(&log, format!("{header}{}", rows(0.75, 0.0, 60))).unwrap();
    let o = fit(&[
        "--log",
        log.to_str().unwrap(),
        "--arena",
        arena_path("robot-obstacle").to_str().unwrap(),
        "--out",
        dir.path().join("f.toml").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("room.csv, line 2") && err.contains("obstacle[0]"),
        "{err}"
    );
}

#[test]
fn an_out_that_is_a_directory_or_not_toml_or_an_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_log(dir.path());
    let arena = arena_path("robot-open");
    let refused = |out: &Path, needle: &str| {
        let o = fit(&[
            "--log",
            log.to_str().unwrap(),
            "--arena",
            arena.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.starts_with("error: --out ") && err.contains(needle),
            "{err}"
        );
    };
    refused(dir.path(), "is a directory");
    refused(&dir.path().join("fitted.csv"), "must end in .toml");
    refused(&arena, "overwrite the input");
    // An output whose .json beside it is the log.
    let json_log = dir.path().join("log.json");
    std::fs::copy(&log, &json_log).unwrap();
    let o = fit(&[
        "--log",
        json_log.to_str().unwrap(),
        "--arena",
        arena.to_str().unwrap(),
        "--out",
        dir.path().join("log.toml").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the .json beside it"), "{err}");
}

#[test]
fn plume_without_a_subcommand_still_maps_and_refuses_flags_with_fit() {
    let dir = tempfile::tempdir().unwrap();
    let arena = arena_path("tunnel-open");
    let o = Command::new(BIN)
        .args(["plume", "--arena", arena.to_str().unwrap(), "fit"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = Command::new(BIN)
        .args([
            "plume",
            "--arena",
            arena.to_str().unwrap(),
            "--duration",
            "2",
        ])
        .arg("--out")
        .arg(dir.path().join("map"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("map/mean_map.csv").exists());
}
