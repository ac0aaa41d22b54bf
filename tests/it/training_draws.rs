//! `rehearse --training-draws`: the rehearsal with each draw's model, the spread over draws.
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use cpt_arena::dataset::{BuildOptions, SynthOptions};
use cpt_arena::experiment::draws::{make_draws, run_rehearsal_draws};
use cpt_arena::experiment::rehearse::RehearsalSpec;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Two draws of a small synthetic experiment: each draw a normal rehearsal directory run with
/// its own model, the table giving every controller's successes per draw; the model-free
/// controllers get the same count in each draw (the same seeds), and the table is the same for
/// one thread and two.
#[test]
fn a_rehearsal_over_draws_runs_each_model_on_the_same_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let base = SynthOptions {
        moths: 2,
        trials_per_moth: 2,
        build: BuildOptions {
            max_rows: 120,
            ..BuildOptions::default()
        },
        ..SynthOptions::default()
    };
    let go = |name: &str, jobs: usize| {
        let out = dir.path().join(name);
        let training = root().join("arenas/tunnel-open.toml");
        let draws = make_draws(&training, &out.join("draws"), 1, 2, &base, &mut ()).unwrap();
        let spec = RehearsalSpec {
            arena: root().join("arenas/robot-open.toml"),
            robot: root().join("robots/mecanum.urdf"),
            model: None,
            scale: None,
            trials: 3,
            master_seed: 1,
            jobs: Some(jobs),
            out: out.clone(),
            external: None,
            controls: false,
            reference: None,
        };
        let stop = Arc::new(AtomicBool::new(false));
        let (result, rehearsals) = run_rehearsal_draws(&spec, draws, &out, stop, &mut ()).unwrap();
        (out, result, rehearsals)
    };
    let (one, result, rehearsals) = go("one", 1);
    let (two, _, _) = go("two", 2);
    let read = |p: PathBuf| std::fs::read(p).unwrap();
    assert_eq!(read(one.join("table.csv")), read(two.join("table.csv")));
    // The figure over the draws: one dot per draw and controller, the same for any --jobs.
    let svg = String::from_utf8(read(one.join("rehearsal.svg"))).unwrap();
    assert_eq!(
        svg.matches("<circle").count(),
        2 * result.controllers.len(),
        "{svg}"
    );
    assert_eq!(svg.as_bytes(), read(two.join("rehearsal.svg")).as_slice());
    assert_eq!(rehearsals.len(), 2);
    for k in 0..2 {
        let d = one.join(format!("draws/draw{k}/rehearsal"));
        assert!(d.join("gp/trials.jsonl").is_file() && d.join("rehearsal.svg").is_file());
        // the draw's GP batch ran with the draw's model
        let exp: serde_json::Value =
            serde_json::from_slice(&read(d.join("gp/experiment.json"))).unwrap();
        let model = exp["inputs"]["model"]["path"].as_str().unwrap();
        assert!(model.ends_with(&format!("draw{k}/model.json")), "{model}");
    }
    let names: Vec<&str> = result
        .controllers
        .iter()
        .map(|c| c.controller.as_str())
        .collect();
    assert_eq!(names, ["gp", "pmoth", "casting"]);
    for c in &result.controllers {
        assert_eq!(c.spread.successes.len(), 2);
        if c.controller != "gp" {
            assert_eq!(c.spread.successes[0], c.spread.successes[1], "{c:?}");
            assert_eq!(c.spread.rate_min, c.spread.rate_max);
        }
        assert!(
            c.spread.rate_min <= c.spread.rate_median && c.spread.rate_median <= c.spread.rate_max
        );
    }
    let gp = &result.controllers[0];
    assert_eq!(gp.paper_rate, Some(0.6));
}

/// `--models DIR` evaluates any set of models as draws: two copies of the shipped model, on
/// the same trial seeds, give the same count in every cell, and the table names each file.
#[test]
fn a_folder_of_models_runs_as_draws_and_equal_models_give_equal_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let models = tmp.path().join("models");
    std::fs::create_dir_all(&models).unwrap();
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/moth-gp.json");
    for name in ["a.json", "b.json"] {
        std::fs::copy(&shipped, models.join(name)).unwrap();
    }
    let out = tmp.path().join("tunnel");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(["tunnel", "--env", "open", "--trials", "3", "--models"])
        .arg(&models)
        .arg("--out")
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("over 2 models of"), "{text}");
    assert!(text.contains("a.json") && text.contains("b.json"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let cells = summary["cells"].as_array().unwrap();
    assert!(!cells.is_empty());
    // The model's cells run with each model; P-Moth's and Casting's once.
    for c in cells.iter().filter(|c| c["uses_model"] == true) {
        let per = c["successes"].as_array().unwrap_or_else(|| panic!("{c}"));
        assert_eq!(per.len(), 2, "{c}");
        assert_eq!(per[0], per[1], "{c}");
    }
    // A folder without models is refused, naming the flag.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(["rehearse", "--trials", "1", "--models"])
        .arg(&empty)
        .arg("--out")
        .arg(tmp.path().join("r"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--models"));
}
