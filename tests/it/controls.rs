//! The rehearsal's controls: a blind upwind drive and the GP with the source off. The drive
//! goes straight upwind whatever the odour, at the speed every built-in controller scales from
//! the moth; the no-odour arena is the rehearsal's arena with only its source amount zeroed,
//! so the two batches pair trial by trial.
use std::path::PathBuf;

use cpt_arena::arena::Arena;
use cpt_arena::experiment::{ControllerKind, Setup};

use crate::support::cli::{run, stderr};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn upwind(arena: &std::path::Path) -> Setup {
    Setup::builder(arena)
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(ControllerKind::Upwind)
        .build()
        .unwrap()
}

/// From robot-open's start 1.5 m straight downwind of the source, the drive holds the wind axis
/// and its heading and arrives when it has covered the distance to the success circle at its
/// speed: distance / speed.
#[test]
fn the_blind_upwind_drive_goes_straight_up_the_wind_axis() {
    let arena = root().join("arenas/robot-open.toml");
    let run = upwind(&arena).run(3, 0, true).unwrap().result;
    assert_eq!(run.outcome.as_str(), "success");
    let max_y = run
        .trajectory
        .iter()
        .map(|r| r.y_m.abs())
        .fold(0.0, f64::max);
    assert!(max_y < 0.02, "strayed {max_y} m off the axis");
    let turn = run
        .trajectory
        .iter()
        .map(|r| (r.heading_rad - run.start.heading_rad).abs())
        .fold(0.0, f64::max);
    assert!(turn < 0.05, "turned {turn} rad");
    // The steady speed, from the middle of the run.
    let rows = &run.trajectory;
    let (a, b) = (&rows[rows.len() / 4], &rows[rows.len() * 3 / 4]);
    let speed = (a.x_m - b.x_m) / (b.t_s - a.t_s);
    assert!(speed > 0.05, "{speed} m/s");
    let to_circle = 1.5 - 0.25;
    let t = run.time_to_source_s.unwrap();
    assert!(
        (t - to_circle / speed).abs() < 0.25 * t,
        "arrived at {t} s, distance / speed = {} s",
        to_circle / speed
    );
}

/// Blind means blind: with the source off the drive's trajectory is the same, bit for bit.
#[test]
fn the_blind_upwind_drive_does_not_sense_the_odour() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("arenas/robot-open.toml")).unwrap();
    let blank = text.replace("amount_ppm_m3 = 0.006 ", "amount_ppm_m3 = 0.0 ");
    assert_ne!(blank, text);
    let path = tmp.path().join("blank.toml");
    std::fs::write(&path, blank).unwrap();
    let with = upwind(&root().join("arenas/robot-open.toml"))
        .run(5, 0, true)
        .unwrap();
    let without = upwind(&path).run(5, 0, true).unwrap();
    let pose = |r: &cpt_arena::trial::TrialResult| {
        r.trajectory
            .iter()
            .map(|s| (s.x_m.to_bits(), s.y_m.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(pose(&with.result), pose(&without.result));
    // ... while what it sensed differs: odour on the way in, clean air without.
    let peak = |r: &cpt_arena::trial::TrialResult| {
        r.trajectory.iter().map(|s| s.volts).fold(0.0, f64::max)
    };
    assert!(
        peak(&with.result) > peak(&without.result) + 0.05,
        "{} V against {} V",
        peak(&with.result),
        peak(&without.result)
    );
}

/// The default rehearsal runs both controls on the same seeds, prints their rows and what the
/// odour earns, and the no-odour arena is the rehearsal's own with the source off.
#[test]
fn a_rehearsal_shows_the_controls_and_what_the_odour_earns() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run(&["rehearse", "--trials", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    for row in ["upwind ", "gp-no-odour "] {
        assert!(
            text.lines().any(|l| l.starts_with(row)),
            "no {row}row: {text}"
        );
        assert!(out.join(row.trim()).join("trials.jsonl").is_file());
    }
    assert!(text.contains("What the odour earns: GP"), "{text}");
    assert!(
        text.contains("A blind upwind drive reaches the source in 3/3"),
        "{text}"
    );
    let blank = Arena::load(out.join("gp-no-odour/arena.toml")).unwrap();
    let original = Arena::load(root().join("arenas/robot-open.toml")).unwrap();
    assert_eq!(blank.plume.amount_ppm_m3, 0.0);
    assert_eq!(blank.wind, original.wind);
    assert_eq!(blank.starts, original.starts);
    // Paired: the same trial seeds in both GP batches.
    let seeds = |dir: &str| -> Vec<serde_json::Value> {
        std::fs::read_to_string(out.join(dir).join("trials.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["seeds"].clone())
            .collect()
    };
    assert_eq!(seeds("gp"), seeds("gp-no-odour"));

    // Without the controls: the contenders only.
    let out2 = tmp.path().join("r2");
    let o = run(&[
        "rehearse",
        "--trials",
        "2",
        "--controls=false",
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(!text.contains("upwind"), "{text}");
    assert!(!out2.join("gp-no-odour").exists());
}

/// From robot-offaxis's starts, 0.4 m to either side of the wind axis, the blind drive passes
/// the source 0.4 m off, outside the 0.25 m success circle, and fails: there a success has to
/// be earned by finding the plume.
#[test]
fn off_the_wind_axis_the_blind_drive_passes_the_source_by() {
    let setup = upwind(&root().join("arenas/robot-offaxis.toml"));
    for index in 0..2 {
        let r = setup.run(7, index, true).unwrap().result;
        assert_ne!(r.outcome.as_str(), "success");
        let closest = r
            .trajectory
            .iter()
            .map(|s| s.x_m.hypot(s.y_m))
            .fold(f64::INFINITY, f64::min);
        assert!((closest - 0.4).abs() < 0.03, "closest {closest} m");
        // The two starts are mirror images.
        assert!((r.start.y_m.abs() - 0.4).abs() < 1e-12);
    }
}

fn region_arena(dir: &std::path::Path, region: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("arenas/robot-open.toml")).unwrap();
    let path = dir.join("region.toml");
    std::fs::write(&path, format!("{text}\n[start_region]\n{region}")).unwrap();
    path
}

/// A start region gives each trial its own start pose, drawn from the trial's seed: inside
/// the region, the same for every controller on the same seeds (so trials pair), the same on
/// every run, recorded in the trial's row.
#[test]
fn a_start_region_draws_each_trials_pose_from_its_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let path = region_arena(
        tmp.path(),
        "x_m = 1.3\ny_m = 0.0\nalong_m = 0.15\nacross_m = 0.35\nheading_rad = 3.141592653589793\nheading_spread_rad = 0.3\n",
    );
    let blind = upwind(&path);
    let gp = Setup::builder(&path)
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(ControllerKind::Gp)
        .build()
        .unwrap();
    let mut ys = Vec::new();
    for index in 0..8 {
        let a = blind.run(4, index, false).unwrap();
        let b = gp.run(4, index, false).unwrap();
        let s = a.result.start;
        assert_eq!(
            s, b.result.start,
            "trial {index}: the same seeds, the same start"
        );
        assert_eq!(a.record.start, Some(s));
        assert!(
            (s.x_m - 1.3).abs() <= 0.15 + 1e-12 && s.y_m.abs() <= 0.35 + 1e-12,
            "{s:?}"
        );
        assert!(
            (s.heading_rad - std::f64::consts::PI).abs() <= 0.3 + 1e-12,
            "{s:?}"
        );
        assert_eq!(blind.run(4, index, false).unwrap().result.start, s);
        ys.push(s.y_m);
    }
    let spread = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - ys.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 0.2, "{ys:?}");
    // An arena without a region records no drawn start.
    let fixed = upwind(&root().join("arenas/robot-open.toml"))
        .run(4, 0, false)
        .unwrap();
    assert_eq!(fixed.record.start, None);
    assert!(
        !serde_json::to_string(&fixed.record)
            .unwrap()
            .contains("\"start\"")
    );
}

/// A region that reaches outside the field is refused at load, naming the corner.
#[test]
fn a_start_region_outside_the_field_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let path = region_arena(
        tmp.path(),
        "x_m = 1.3\ny_m = 0.0\nalong_m = 0.5\nacross_m = 0.35\nheading_rad = 3.14\n",
    );
    let e = Arena::load(&path).unwrap_err().to_string();
    assert!(e.contains("start_region") && e.contains("corner"), "{e}");
}
