//! The GP controller in closed loop: with a small synthetic model (upwind after a rising signal,
//! a wide spread otherwise) for determinism and the checks on the model's inputs, and with the
//! shipped model for wind-frame invariance under rotation of the arena.
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use cpt_arena::experiment::{ControllerKind, Setup, SetupError};
use cpt_arena::gp::{FitOptions, GpModel};
use cpt_arena::trial::Outcome;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Rows c0..c3 (V, newest first) -> (dx, dy) (m, wind frame, moth scale over 0.2 s).
fn synthetic_model(d: usize, dir: &Path) -> PathBuf {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for _ in 0..160 {
        let base: f64 = 0.12 + 0.1 * rand::RngExt::random::<f64>(&mut rng);
        let rise: f64 = 0.15 * rand::RngExt::random::<f64>(&mut rng);
        let c: Vec<f64> = (0..d)
            .map(|k| base + rise * (1.0 - k as f64 / 3.0))
            .collect();
        let upwind = (rise / 0.05).min(1.0);
        x.extend(c);
        y.push(-0.004 * upwind + 0.0015 * noise.sample(&mut rng));
        y.push(0.002 * noise.sample(&mut rng));
    }
    let model = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    let path = dir.join(format!("model{d}.json"));
    model.save(&path).unwrap();
    path
}

fn gp_setup(arena: &Path, model: &Path) -> Result<Setup, SetupError> {
    Setup::builder(arena)
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(ControllerKind::Gp)
        .model(Some(model))
        .build()
}

#[test]
fn gp_controller_is_deterministic_and_starts_with_a_random_walk() {
    let tmp = tempfile::tempdir().unwrap();
    let model = synthetic_model(4, tmp.path());
    let setup = gp_setup(&root().join("arenas/robot-open.toml"), &model).unwrap();
    let a = setup.run(1, 0, true).unwrap();
    let b = setup.run(1, 0, true).unwrap();
    assert_eq!(a, b);
    let states: Vec<&str> = a.result.trajectory.iter().map(|r| r.state).collect();
    // The first period (no samples yet) is a random walk, then the GP drives.
    assert_eq!(states[0], "random");
    assert!(states[4..].iter().all(|s| *s == "gp"), "{:?}", &states[..8]);
}

#[test]
fn rotating_the_arena_keeps_the_success_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let model = root().join("robots/moth-gp.json");
    let base = cpt_arena::arena::Arena::load(root().join("arenas/robot-open.toml")).unwrap();
    let mut counts = Vec::new();
    for quarter in [0, 1, 2] {
        let arena = base.rotated_about_source(quarter as f64 * std::f64::consts::FRAC_PI_2);
        let path = tmp.path().join(format!("rot{quarter}.toml"));
        std::fs::write(&path, arena.to_toml_string()).unwrap();
        let setup = gp_setup(&path, &model).unwrap();
        let successes = (0..40)
            .filter(|&i| setup.run(7, i, false).unwrap().result.outcome == Outcome::Success)
            .count();
        counts.push(successes);
    }
    // The same seeds face the same plume turned with the arena: equal within noise.
    let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
    eprintln!("successes at 0, 90, 180 degrees: {counts:?}");
    assert!(hi - lo <= 5, "successes at 0, 90, 180 degrees: {counts:?}");
    assert!(
        *hi > 0,
        "the synthetic model should find the source sometimes: {counts:?}"
    );
}

#[test]
fn a_model_with_other_inputs_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let model = synthetic_model(3, tmp.path());
    match gp_setup(&root().join("arenas/robot-open.toml"), &model) {
        Err(e @ SetupError::ModelInputs { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("3 inputs") && msg.contains("4 sensor samples"),
                "{msg}"
            );
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("a 3-input model must be refused"),
    }
}

#[test]
fn a_mismatched_model_is_exit_code_2_through_the_binary() {
    let tmp = tempfile::tempdir().unwrap();
    let model = synthetic_model(3, tmp.path());
    let out = tmp.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .current_dir(root())
        .args([
            "run",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "gp",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("does not match the robot's sensor"), "{err}");
    assert!(!out.join("trial.json").exists());
}
