//! Limits: a file or a command that asks for absurd work is refused, or warned about with the
//! estimated cost, before anything starts (issue 8).
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Instant;

use crate::support::cli::{bin, stderr};

/// The shipped robot arena with some of its top-level and `[steps]` lines replaced, plus `extra`.
fn arena_variant(dir: &Path, name: &str, replace: &[(&str, &str)], extra: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join("arenas/robot-open.toml")).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    text.push_str(extra);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// A day-long trial at the smallest physics step: about an hour of CPU per trial.
fn day_long(dir: &Path) -> PathBuf {
    arena_variant(
        dir,
        "day-long",
        &[
            ("time_limit_s = 300.0", "time_limit_s = 86400.0"),
            ("physics_s = 0.005", "physics_s = 0.0001"),
            ("plume_s = 0.005", "plume_s = 0.0001"),
        ],
        "",
    )
}

fn assert_refused(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

#[test]
fn a_billion_trials_are_refused_with_their_cost() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("b");
    let o = bin()
        .args([
            "batch",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
        ])
        .args(["--trials", "1000000000", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_refused(&o, &["--trials 1000000000", "CPU-hours"]);
    assert!(!out.exists());
}

#[test]
fn many_trials_of_a_costly_arena_are_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let arena = day_long(tmp.path());
    let out = tmp.path().join("b");
    for cmd in [
        vec!["batch", "--controller", "pmoth", "--trials", "5000"],
        vec![
            "sweep",
            "--controller",
            "pmoth",
            "--trials",
            "5000",
            "--scale",
            "1,2",
        ],
        vec!["rehearse", "--trials", "5000"],
    ] {
        let t0 = Instant::now();
        let o = bin()
            .args(&cmd)
            .args([
                "--arena",
                arena.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_refused(&o, &["CPU-hours", "more than the 1000"]);
        assert!(!out.exists(), "{cmd:?} created {}", out.display());
        assert!(t0.elapsed().as_secs() < 20);
    }
}

#[test]
fn long_work_is_announced_with_its_estimated_duration() {
    // Two day-long trials on one thread: a warning with the estimate, then (here) the pre-flight
    // check refuses the output directory, so nothing runs for hours.
    let tmp = tempfile::tempdir().unwrap();
    let arena = day_long(tmp.path());
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "").unwrap();
    let out = blocker.join("b");
    let o = bin()
        .args([
            "batch",
            "--controller",
            "pmoth",
            "--trials",
            "2",
            "--jobs",
            "1",
        ])
        .args([
            "--arena",
            arena.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        err.contains("warning: 2 trials will take about") && err.contains("hours on 1 threads"),
        "{err}"
    );
    assert_refused(&o, &["output directory"]);
}

#[test]
fn a_huge_release_rate_is_refused_by_the_arena_loader() {
    let tmp = tempfile::tempdir().unwrap();
    let arena = arena_variant(
        tmp.path(),
        "flood",
        // robot-open writes out its [plume] table: the rate goes into it.
        &[("[plume]\n", "[plume]\nrelease_rate_per_s = 1e9\n")],
        "",
    );
    let o = bin()
        .args([
            "plume",
            "--arena",
            arena.to_str().unwrap(),
            "--duration",
            "10",
        ])
        .args(["--out", tmp.path().join("p").to_str().unwrap()])
        .output()
        .unwrap();
    assert_refused(&o, &["flood.toml", "release_rate_per_s", "10000"]);
}

#[test]
fn a_long_dense_plume_run_is_announced_with_its_cost() {
    let tmp = tempfile::tempdir().unwrap();
    let arena = arena_variant(
        tmp.path(),
        "dense",
        &[
            ("physics_s = 0.005", "physics_s = 0.0001"),
            ("plume_s = 0.005", "plume_s = 0.0001"),
            ("[plume]\n", "[plume]\nrelease_rate_per_s = 10000\n"),
        ],
        "",
    );
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "").unwrap();
    let o = bin()
        .args([
            "plume",
            "--arena",
            arena.to_str().unwrap(),
            "--duration",
            "86400",
        ])
        .args(["--out", blocker.join("p").to_str().unwrap()])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        err.contains("warning: 86400 s of plume will take about"),
        "{err}"
    );
    assert_refused(&o, &["output directory"]);
}

#[test]
fn a_nanosecond_step_and_twenty_thousand_obstacles_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let tiny = arena_variant(
        tmp.path(),
        "nanosecond",
        &[("physics_s = 0.005", "physics_s = 1e-9")],
        "",
    );
    let mut many = String::new();
    for i in 0..20_000 {
        let x = 0.3 + 1.2 * ((i % 200) as f64) / 200.0;
        let y = -0.6 + 0.3 * ((i / 200) as f64) / 100.0;
        many.push_str(&format!(
            "\n[[obstacle]]\nshape = \"circle\"\nx_m = {x}\ny_m = {y}\nradius_m = 0.001\n"
        ));
    }
    let crowded = arena_variant(tmp.path(), "crowded", &[], &many);
    for (arena, needles) in [
        (
            &tiny,
            vec!["nanosecond.toml", "steps.physics_s", "0.0001..0.05"],
        ),
        (&crowded, vec!["crowded.toml", "20000 obstacles"]),
    ] {
        let t0 = Instant::now();
        let o = bin()
            .args(["batch", "--controller", "pmoth", "--trials", "10"])
            .args(["--arena", arena.to_str().unwrap()])
            .args(["--out", tmp.path().join("b").to_str().unwrap()])
            .output()
            .unwrap();
        assert_refused(&o, &needles);
        assert!(t0.elapsed().as_secs() < 20);
    }
}
