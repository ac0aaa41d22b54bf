//! Inputs found by the fuzz targets in `fuzz/` (issue 8), fed to the same loaders: each must be
//! refused with a typed error (or accepted), never a panic. One directory per target under
//! `tests/fuzz_regressions/`; the file name says what it found. The committed seed corpora of
//! `fuzz/corpus/` are replayed too.
use std::path::{Path, PathBuf};

use cpt_arena::arena::Arena;
use cpt_arena::dataset::recording::Recording;
use cpt_arena::gp::GpModel;
use cpt_arena::robot::{Robot, RobotParams};

/// The binary's flags, parsed here exactly as `cpt-arena` parses them (the command line is the
/// binary's, not the library's). Only `Cli` is used.
#[allow(dead_code)]
#[path = "../../src/cli/flags.rs"]
mod flags;

/// The regression inputs of `target`, then its committed seed corpus (`fuzz/corpus/<target>`).
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dirs = [
        root.join("tests/fuzz_regressions").join(target),
        root.join("fuzz/corpus").join(target),
    ];
    let mut v: Vec<_> = dirs
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no inputs for {target}");
    v
}

/// Runs `f` and fails with the input's name if it panics.
fn no_panic(path: &Path, f: impl FnOnce() + std::panic::UnwindSafe) {
    if std::panic::catch_unwind(f).is_err() {
        panic!("{} panicked", path.display());
    }
}

#[test]
fn arena_inputs_give_typed_errors() {
    for (path, bytes) in inputs("arena") {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || {
            if let Ok(arena) = Arena::from_toml_str(&text, "fuzz.toml") {
                let again = arena.to_toml_string();
                Arena::from_toml_str(&again, "again.toml").expect("a valid arena round-trips");
                let mut plume = cpt_arena::plume::Plume::from_seed(&arena, 1);
                for _ in 0..3 {
                    plume.step(0.05);
                }
            } else if let Err(e) = Arena::from_toml_str(&text, "fuzz.toml") {
                assert!(e.to_string().contains("fuzz.toml"), "{e}");
            }
        });
    }
}

#[test]
fn robot_inputs_give_typed_errors() {
    for (path, bytes) in inputs("robot") {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || {
            let (toml, urdf) = text.split_once('\0').unwrap_or((&text, ""));
            let Ok(params) = RobotParams::from_toml_str(toml, Path::new("fuzz.toml")) else {
                return;
            };
            match Robot::from_parts(urdf, Path::new("fuzz.urdf"), params, Path::new("fuzz.toml")) {
                Ok(robot) => {
                    let _ = robot.drive();
                    let _ = robot.max_forward_speed_mps();
                }
                Err(e) => assert!(e.to_string().contains("fuzz."), "{e}"),
            }
        });
    }
}

#[test]
fn recording_inputs_give_typed_errors() {
    for (path, bytes) in inputs("recording") {
        no_panic(&path, || {
            let Some((&n, rest)) = bytes.split_first() else {
                return;
            };
            let text = String::from_utf8_lossy(rest);
            let r = Recording::parse_csv(&text, Path::new("fuzz.csv"), usize::from(n % 64), "a");
            if let Err(e) = r {
                assert!(e.to_string().contains("fuzz.csv"), "{e}");
            }
        });
    }
}

#[test]
fn model_inputs_give_typed_errors() {
    for (path, bytes) in inputs("model") {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || {
            match GpModel::from_json(&text, Path::new("fuzz.json")) {
                Ok(model) => {
                    let p = model.predict(&vec![0.5; model.input_dim()]).unwrap();
                    assert!(p.mean.iter().chain(&p.std).all(|v| v.is_finite()));
                }
                Err(e) => assert!(e.to_string().contains("fuzz.json"), "{e}"),
            }
        });
    }
}

#[test]
fn command_lines_give_clap_errors() {
    use clap::Parser;
    for (path, bytes) in inputs("cli") {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || {
            let args = std::iter::once("cpt-arena").chain(text.split('\0'));
            let _ = flags::Cli::try_parse_from(args);
        });
    }
}

#[test]
fn replay_inputs_give_typed_errors_or_a_page() {
    for (path, bytes) in inputs("replay") {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || {
            match cpt_arena::view::parse_replay(&text, Path::new("replay.json")) {
                Ok(replay) => {
                    let page = cpt_arena::view::replay_page(&replay);
                    assert!(page.starts_with("<!DOCTYPE html>"));
                }
                Err(e) => assert!(e.to_string().contains("replay.json"), "{e}"),
            }
        });
    }
}

#[test]
fn array_record_inputs_give_typed_errors_or_finite_fields() {
    use cpt_arena::dataset::interp::InterpOptions;
    use cpt_arena::dataset::recording::ArrayRecord;
    use cpt_arena::odour::{MeanField, ReplayField};
    use cpt_arena::trial::OdourField;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = Arena::load(root.join("arenas/tunnel-open.toml")).unwrap();
    let positions = arena
        .sensor_array
        .as_ref()
        .unwrap()
        .with_wall_rows([arena.field.y_min_m, arena.field.y_max_m])
        .positions();
    for (path, bytes) in inputs("array_record") {
        let Some((&n, rest)) = bytes.split_first() else {
            continue;
        };
        let text = String::from_utf8_lossy(rest).into_owned();
        let sensors = if n % 2 == 0 {
            positions.len()
        } else {
            usize::from(n % 64)
        };
        let file = Path::new("fuzz.csv");
        no_panic(&path, || {
            match ArrayRecord::parse_csv(&text, file, sensors, &arena.name) {
                Ok(record) => {
                    if sensors != positions.len() || record.check_against(file, &arena).is_err() {
                        return;
                    }
                    let opts = InterpOptions::default();
                    if let Ok(mean) = MeanField::of(&positions, &record, &opts) {
                        assert!(mean.volts(0.0, 0.5, 0.0).is_finite());
                    }
                    if record.len() <= 64
                        && let Ok(replay) = ReplayField::fit(&positions, &record, &opts)
                    {
                        assert!(replay.volts(0.5, 0.5, 0.0).is_finite());
                    }
                }
                Err(e) => assert!(e.to_string().contains("fuzz.csv"), "{e}"),
            }
        });
    }
}

#[test]
fn protocol_replies_give_one_line_reasons_or_finite_commands() {
    use cpt_arena::controller::external::protocol::{parse_command, to_body_velocity};
    for (path, bytes) in inputs("protocol") {
        let line = String::from_utf8_lossy(&bytes).into_owned();
        no_panic(&path, || match parse_command(&line) {
            Ok(cmd) => {
                if let Ok(v) = to_body_velocity(&cmd, 1.0, 0.4) {
                    assert!(v.vx_mps.is_finite() && v.vy_mps.is_finite() && v.wz_radps.is_finite());
                }
            }
            Err(reason) => assert!(!reason.contains('\n'), "{reason}"),
        });
    }
}
