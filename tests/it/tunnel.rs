//! `cpt-arena tunnel` (issue 14): every cell a batch directory, resumable, the table written,
//! rows byte-identical for any number of threads.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use cpt_arena::experiment::batch::BatchProgress;
use cpt_arena::experiment::tunnel::{OdourMode, TunnelEnv, TunnelPlan, TunnelSpec};
use cpt_arena::trial::PointAgent;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped open tunnel with a shorter time limit (and so a shorter record).
fn short_tunnel(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("arenas/tunnel-open.toml")).unwrap();
    let text = text.replace("time_limit_s = 300.0", "time_limit_s = 15.0");
    assert!(text.contains("time_limit_s = 15.0"));
    let path = dir.join("tunnel-short.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn spec(arena: &Path, out: &Path, jobs: usize, odour: OdourMode) -> TunnelSpec {
    TunnelSpec {
        envs: vec![TunnelEnv {
            name: "open".into(),
            letter: "A".into(),
            arena: arena.to_path_buf(),
            record: None,
        }],
        trials: 3,
        odour,
        model: root().join("robots/moth-gp.json"),
        agent: PointAgent::default(),
        master_seed: 3,
        jobs: Some(jobs),
        shard: cpt_arena::experiment::batch::Shard::WHOLE,
        shard_from: None,
        out: out.to_path_buf(),
    }
}

fn run(spec: TunnelSpec) -> cpt_arena::experiment::tunnel::TunnelResult {
    let plan = TunnelPlan::new(spec).unwrap();
    let mut quiet = |_: &str| -> Box<dyn BatchProgress> { Box::new(()) };
    plan.run(&mut quiet, &AtomicBool::new(false)).unwrap()
}

#[test]
fn every_cell_is_a_batch_and_rows_do_not_depend_on_threads() {
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    let a = run(spec(&arena, &one, 1, OdourMode::Replay));
    run(spec(&arena, &two, 2, OdourMode::Replay));
    assert_eq!(a.cells.len(), 9, "3 starts x 3 controllers");
    for start in 0..3 {
        for c in ["gp", "pmoth", "casting"] {
            let cell = Path::new("open").join(format!("start{start}")).join(c);
            for f in ["experiment.json", "trials.jsonl", "summary.json"] {
                assert!(one.join(&cell).join(f).is_file(), "{}", cell.display());
            }
            let rows = |d: &Path| std::fs::read(d.join(&cell).join("trials.jsonl")).unwrap();
            assert_eq!(
                rows(&one),
                rows(&two),
                "{} differs with --jobs",
                cell.display()
            );
            let text = String::from_utf8(rows(&one)).unwrap();
            // Every trial of the cell starts from its start pose.
            assert!(
                text.lines()
                    .all(|l| l.contains(&format!("\"start_index\":{start}")))
            );
        }
    }
    assert_eq!(
        std::fs::read(one.join("open/array.csv")).unwrap(),
        std::fs::read(two.join("open/array.csv")).unwrap()
    );
    let table = std::fs::read_to_string(one.join("table.csv")).unwrap();
    assert!(table.starts_with("env,start,x_m,y_m,controller,trials,successes,rate,ci_low,ci_high,sinuosity_mean,sinuosity_sd,paper_successes,paper_trials,paper_rate,fisher_p_vs_gp,sinuosity_t_vs_gp,sinuosity_p_vs_gp\n"));
    assert_eq!(table.lines().count(), 10);
    // The paper's figures stand at environment A, start 0 only.
    assert!(table.lines().nth(1).unwrap().contains(",96,100,0.9600,"));
    assert!(one.join("summary.json").is_file() && one.join("tunnel.svg").is_file());
    // Run again: every cell is reused, with the same table.
    let again = run(spec(&arena, &one, 2, OdourMode::Replay));
    assert_eq!(
        serde_json::to_string(&again.cells).unwrap(),
        serde_json::to_string(&a.cells).unwrap()
    );
}

#[test]
fn trials_of_a_deterministic_strategy_differ_by_where_the_replay_begins() {
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let out = dir.path().join("t");
    let mut s = spec(&arena, &out, 2, OdourMode::Replay);
    s.trials = 6;
    run(s);
    let rows = std::fs::read_to_string(out.join("open/start0/pmoth/trials.jsonl")).unwrap();
    let ends: std::collections::BTreeSet<&str> = rows
        .lines()
        .map(|l| l.split("\"final_distance_m\":").nth(1).unwrap())
        .collect();
    assert!(ends.len() > 1, "every P-Moth trial ended alike:\n{rows}");
}

#[test]
fn the_cli_refuses_a_record_for_an_unknown_environment() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .current_dir(root())
        .args(["tunnel", "--env", "open", "--record", "moon=a.csv", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--record") && err.contains("moon"), "{err}");
}

#[test]
fn run_and_batch_take_the_point_agent_into_the_tunnel() {
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let bin = env!("CARGO_BIN_EXE_cpt-arena");
    let out = std::process::Command::new(bin)
        .current_dir(root())
        .args([
            "run",
            "--agent",
            "point",
            "--controller",
            "pmoth",
            "--arena",
        ])
        .arg(&arena)
        .arg("--out")
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let trial = std::fs::read_to_string(dir.path().join("run/trial.json")).unwrap();
    assert!(
        trial.contains("\"agent\"") && !trial.contains("robot_urdf"),
        "{trial}"
    );
    // The robot itself is still refused there, naming the wall.
    let out = std::process::Command::new(bin)
        .current_dir(root())
        .args(["run", "--controller", "pmoth", "--arena"])
        .arg(&arena)
        .arg("--out")
        .arg(dir.path().join("robot"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("wall"));
    let rows = |jobs: &str, name: &str| {
        point_batch_rows(&arena, "casting", 6, jobs, &dir.path().join(name))
    };
    assert_eq!(rows("1", "b1"), rows("2", "b2"));
}

/// `trials.jsonl` of a point-agent batch of `controller` in `arena` run by the binary with
/// `--jobs jobs` into `out`.
fn point_batch_rows(
    arena: &Path,
    controller: &str,
    trials: u64,
    jobs: &str,
    out: &Path,
) -> Vec<u8> {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .current_dir(root())
        .args(["batch", "--agent", "point", "--controller", controller])
        .args(["--trials", &trials.to_string(), "--jobs", jobs, "--arena"])
        .arg(arena)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out.join("trials.jsonl")).unwrap()
}

/// The GP's fast variance is prepared with a fixed degree of parallelism, so its bits, and every
/// GP row, do not depend on `--jobs` (which sizes the thread pool the preparation runs on).
#[test]
fn gp_rows_of_the_point_agent_do_not_depend_on_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let rows =
        |jobs: &str, name: &str| point_batch_rows(&arena, "gp", 4, jobs, &dir.path().join(name));
    assert_eq!(rows("1", "b1"), rows("2", "b2"));
}

#[test]
fn shards_of_every_cell_merge_into_the_whole_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let whole = dir.path().join("whole");
    run(spec(&arena, &whole, 2, OdourMode::Mean));
    let mut roots = Vec::new();
    for i in 0..2 {
        let root = dir.path().join(format!("shard{i}"));
        let mut s = spec(&arena, &root, 1, OdourMode::Mean);
        s.shard = format!("{i}/2").parse().unwrap();
        run(s);
        assert!(!root.join("table.csv").exists(), "a shard writes no table");
        roots.push(root);
    }
    let merged = dir.path().join("merged");
    let plan = TunnelPlan::new(spec(&arena, &merged, 2, OdourMode::Mean)).unwrap();
    plan.merge_shards(&roots).unwrap();
    run(spec(&arena, &merged, 2, OdourMode::Mean));
    let cell = "open/start1/gp/trials.jsonl";
    assert_eq!(
        std::fs::read(whole.join(cell)).unwrap(),
        std::fs::read(merged.join(cell)).unwrap()
    );
    assert_eq!(
        std::fs::read(whole.join("table.csv")).unwrap(),
        std::fs::read(merged.join("table.csv")).unwrap()
    );
}

/// `tunnel --training-draws`: each draw synthesised and trained once (a re-run finds it), the
/// GP run with each draw's model and the model-free strategies once, the table over the draws
/// the same for any number of threads; a draw made with other settings is refused.
#[test]
fn training_draws_are_made_once_and_give_the_same_table_for_any_jobs() {
    use cpt_arena::dataset::{BuildOptions, SynthOptions};
    use cpt_arena::experiment::draws::{DrawsError, make_draws, run_tunnel_draws};
    let dir = tempfile::tempdir().unwrap();
    let arena = short_tunnel(dir.path());
    let training = root().join("arenas/tunnel-open.toml");
    let base = SynthOptions {
        moths: 2,
        trials_per_moth: 2,
        build: BuildOptions {
            max_rows: 120,
            ..BuildOptions::default()
        },
        ..SynthOptions::default()
    };
    let go = |out: &Path, jobs: usize| {
        let draws = make_draws(&training, &out.join("draws"), 3, 2, &base, &mut ()).unwrap();
        let mut quiet = |_: &str| -> Box<dyn BatchProgress> { Box::new(()) };
        let spec = spec(&arena, out, jobs, OdourMode::Replay);
        run_tunnel_draws(&spec, draws, out, &mut quiet, &AtomicBool::new(false)).unwrap()
    };
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    let a = go(&one, 1);
    go(&two, 2);
    let read = |p: PathBuf| std::fs::read(p).unwrap();
    assert_eq!(read(one.join("table.csv")), read(two.join("table.csv")));
    for d in ["draw0", "draw1"] {
        let model = Path::new("draws").join(d).join("model.json");
        assert_eq!(read(one.join(&model)), read(two.join(&model)), "{d}");
    }
    assert_ne!(
        read(one.join("draws/draw0/model.json")),
        read(one.join("draws/draw1/model.json")),
        "two draws, two training sets"
    );
    assert_eq!(a.draws.len(), 2);
    assert!(
        a.draws
            .iter()
            .all(|d| d.explains.steady_drift.max_ratio < 0.02)
    );
    assert_eq!(a.cells.len(), 9, "3 starts x 3 controllers");
    for c in &a.cells {
        let draws = if c.controller == "gp" { 2 } else { 1 };
        assert_eq!(c.spread.successes.len(), draws, "{c:?}");
        assert!(c.spread.rate_min <= c.spread.rate_q1 && c.spread.rate_q1 <= c.spread.rate_median);
        assert!(c.spread.rate_median <= c.spread.rate_q3 && c.spread.rate_q3 <= c.spread.rate_max);
        let k: u64 = c.spread.successes.iter().sum();
        assert_eq!(c.spread.pooled_rate, k as f64 / (3 * draws) as f64);
    }
    // the model-free strategies ran once, with draw 0
    assert!(one.join("draws/draw0/tunnel/open/start0/pmoth").is_dir());
    assert!(!one.join("draws/draw1/tunnel/open/start0/pmoth").exists());
    assert!(read(one.join("tunnel.svg")).starts_with(b"<svg"));
    // a re-run finds the draws; other settings are refused, not mixed in
    let model0 = read(one.join("draws/draw0/model.json"));
    make_draws(&training, &one.join("draws"), 3, 2, &base, &mut ()).unwrap();
    assert_eq!(read(one.join("draws/draw0/model.json")), model0);
    match make_draws(&training, &one.join("draws"), 4, 2, &base, &mut ()) {
        Err(e @ DrawsError::Stale { .. }) => {
            assert!(e.to_string().contains("draw.json"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        make_draws(&training, &one.join("d0"), 3, 0, &base, &mut ()),
        Err(DrawsError::Count(0))
    ));
}
