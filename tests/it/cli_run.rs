//! End-to-end tests of `run` and `rehearse` through the real binary.
use std::path::PathBuf;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_refused(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "`{needle}` missing from: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn run_writes_the_trial_the_trajectory_and_the_figure() {
    let tmp = tempfile::tempdir().unwrap();
    for controller in ["pmoth", "casting", "random"] {
        let out: PathBuf = tmp.path().join(controller);
        let o = run(&[
            "run",
            "--arena",
            "arenas/robot-obstacle.toml",
            "--controller",
            controller,
            "--seed",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let trial: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("trial.json")).unwrap())
                .unwrap();
        assert_eq!(trial["inputs"]["controller"], controller);
        assert_eq!(
            trial["inputs"]["arena"]["sha256"].as_str().unwrap().len(),
            64
        );
        assert!(trial["outcome"].is_string());
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        assert!(
            csv.starts_with("t_s,x_m,y_m,heading_rad,volts,state\n"),
            "{csv:.80}"
        );
        assert!(csv.lines().count() > 2);
        assert!(
            std::fs::read_to_string(out.join("trajectory.svg"))
                .unwrap()
                .contains("<svg")
        );
    }
}

#[test]
fn bad_run_inputs_give_exit_code_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = out.to_str().unwrap();
    let base = ["run", "--arena", "arenas/robot-open.toml", "--out", o];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        run(&a)
    };
    assert_refused(
        &with(&["--controller", "pmoth", "--scale", "0"]),
        "displacement scale",
    );
    assert_refused(
        &with(&["--controller", "pmoth", "--scale", "-2"]),
        "displacement scale",
    );
    assert_refused(
        &with(&["--controller", "moth"]),
        "unknown controller `moth`",
    );
    assert_refused(
        &with(&["--controller", "pmoth", "--model", "robots/moth-gp.json"]),
        "only used by the gp controller",
    );
    assert_refused(
        &with(&["--controller", "gp", "--model", "no/such/model.json"]),
        "no/such/model.json",
    );
}
