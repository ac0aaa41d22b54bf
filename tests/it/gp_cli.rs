//! `cpt-arena gp fit` / `gp predict` end to end through the binary, in a fresh directory.
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
}

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/gp")
        .join(name)
}

fn run(cmd: &mut Command) -> (i32, String, String) {
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn fit_then_predict() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    let (code, stdout, stderr) = run(bin()
        .args(["gp", "fit", "--data"])
        .arg(fixture("small_train.csv"))
        .arg("--out")
        .arg(&model)
        .args(["--restarts", "2", "--seed", "5"]));
    assert_eq!(code, 0, "{stderr}");
    for key in [
        "constant = ",
        "length_scale = [",
        "noise_level = ",
        "log_marginal_likelihood = ",
    ] {
        assert!(stdout.contains(key), "{stdout}");
    }
    // same seed, same bytes (the fit runs with faer's rayon parallelism)
    let model2 = dir.path().join("model2.json");
    let (code, _, stderr) = run(bin()
        .args(["gp", "fit", "--data"])
        .arg(fixture("small_train.csv"))
        .arg("--out")
        .arg(&model2)
        .args(["--restarts", "2", "--seed", "5"]));
    assert_eq!(code, 0, "{stderr}");
    assert_eq!(
        std::fs::read(&model).unwrap(),
        std::fs::read(&model2).unwrap()
    );

    let out = dir.path().join("y.csv");
    let (code, _, stderr) = run(bin()
        .args(["gp", "predict", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(fixture("small_query.csv"))
        .arg("--out")
        .arg(&out));
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("mean_dx,std_dx,mean_dy,std_dy"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 25);
    assert!(
        rows.iter()
            .all(|r| r.len() == 4 && r.iter().all(|v| v.is_finite()) && r[1] > 0.0 && r[3] > 0.0)
    );

    // without --out: the same CSV on standard output
    let (code, stdout, _) = run(bin()
        .args(["gp", "predict", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(fixture("small_query.csv")));
    assert_eq!(code, 0);
    assert_eq!(stdout, text);
}

#[test]
fn ard_fit_prints_one_length_scale_per_input() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let (code, stdout, stderr) = run(bin()
        .args(["gp", "fit", "--ard", "--data"])
        .arg(fixture("small_train.csv"))
        .arg("--out")
        .arg(&model));
    assert_eq!(code, 0, "{stderr}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("length_scale"))
        .unwrap();
    assert_eq!(line.matches(',').count(), 3, "{line}");
}

#[test]
fn errors_exit_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "c0,c1,c2,c3,dx,dy\n1,2,3,4,0.1,0.2\n1,2,3,4,inf,0.2\n1,2,3,4,0.3,0.1\n",
    )
    .unwrap();
    let (code, _, stderr) = run(bin()
        .args(["gp", "fit", "--data"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("m.json")));
    assert_eq!(code, 2);
    assert!(
        stderr.starts_with("error: ") && stderr.contains("line 3") && stderr.contains("dx"),
        "{stderr}"
    );

    let (code, _, stderr) = run(bin()
        .args(["gp", "predict", "--model"])
        .arg(dir.path().join("missing.json"))
        .arg("--input")
        .arg(fixture("small_query.csv")));
    assert_eq!(code, 2);
    assert!(stderr.contains("missing.json"), "{stderr}");
}

/// A model whose hyperparameter lies beyond the bounds its fit keeps to is an edited file: `gp
/// predict` and `run` both refuse it, naming the file and the field (a constant of 1e151 made
/// `gp predict` print standard deviations of 1e68 m and `run` drive out of the field).
#[test]
fn a_hyperparameter_beyond_its_fit_bounds_is_refused_by_predict_and_run() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut model: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("robots/moth-gp.json")).unwrap()).unwrap();
    let query = dir.path().join("q.csv");
    std::fs::write(&query, "c0,c1,c2,c3\n0.2,0.2,0.2,0.2\n").unwrap();
    for (field, value) in [
        ("constant", serde_json::json!(1e151)),
        ("noise_level", serde_json::json!(1e-9)),
        ("length_scales", serde_json::json!([1e-200])),
    ] {
        let mut m = model.clone();
        m["kernel"][field] = value;
        let path = dir.path().join(format!("{field}.json"));
        std::fs::write(&path, serde_json::to_vec(&m).unwrap()).unwrap();
        let (code, _, stderr) = run(bin()
            .args(["gp", "predict", "--model"])
            .arg(&path)
            .arg("--input")
            .arg(&query));
        assert_eq!(code, 2, "{field}: {stderr}");
        assert!(
            stderr.starts_with("error: ")
                && stderr.contains(&format!("{field}.json"))
                && stderr.contains(&format!("kernel.{field}"))
                && stderr.lines().count() == 1,
            "{stderr}"
        );
        let (code, _, stderr) = run(bin()
            .current_dir(root)
            .args([
                "run",
                "--arena",
                "arenas/robot-open.toml",
                "--controller",
                "gp",
            ])
            .arg("--model")
            .arg(&path)
            .arg("--out")
            .arg(dir.path().join(format!("run-{field}"))));
        assert_eq!(code, 2, "{field}: {stderr}");
        assert!(stderr.contains(&format!("kernel.{field}")), "{stderr}");
    }
    // the shipped model, at its bounds' inside, loads
    model["kernel"]["constant"] = serde_json::json!(1e5);
    let path = dir.path().join("at-bound.json");
    std::fs::write(&path, serde_json::to_vec(&model).unwrap()).unwrap();
    let (code, _, stderr) = run(bin()
        .args(["gp", "predict", "--model"])
        .arg(&path)
        .arg("--input")
        .arg(&query));
    assert_eq!(code, 0, "{stderr}");
}
