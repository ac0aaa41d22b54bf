//! Experiment integrity (issue 18): `merge` refuses shards of different counts, a shard given
//! twice and rows that are not the shard's; `compare` refuses an unfinished batch unless
//! `--allow-partial`; `run` and `batch` refuse an `--out` holding another run or experiment and
//! leave it untouched.
use std::path::Path;
use std::process::{Command, Output};

fn bin(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn arena() -> String {
    format!("{}/arenas/robot-open.toml", env!("CARGO_MANIFEST_DIR"))
}

fn batch(dir: &Path, out: &str, shard: Option<&str>) {
    let a = arena();
    let mut args = vec![
        "batch",
        "--arena",
        &a,
        "--controller",
        "random",
        "--agent",
        "point",
        "--trials",
        "6",
        "--out",
        out,
    ];
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    let o = bin(&args, dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn assert_refused(o: &Output, expect: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in {err}");
    }
}

/// Every file below `dir` with its bytes, to show that a refusal left it untouched.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn merge_refuses_mixed_counts_repeated_shards_and_rows_of_other_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    batch(t, "s0", Some("0/2"));
    batch(t, "s1", Some("1/2"));
    batch(t, "t0", Some("0/3"));
    assert_refused(
        &bin(&["merge", "s0", "t0", "--out", "m"], t),
        &["t0", "0/3", "share their count"],
    );
    assert_refused(
        &bin(&["merge", "s0", "s0", "--out", "m"], t),
        &["s0", "also given"],
    );
    // s1 with one of its rows replaced by one of s0's: an overlap.
    std::fs::create_dir(t.join("s1x")).unwrap();
    for f in ["experiment.json", "summary.json"] {
        std::fs::copy(t.join("s1").join(f), t.join("s1x").join(f)).unwrap();
    }
    let s0 = std::fs::read_to_string(t.join("s0/trials.jsonl")).unwrap();
    let s1 = std::fs::read_to_string(t.join("s1/trials.jsonl")).unwrap();
    let mut rows: Vec<&str> = s1.lines().collect();
    rows[0] = s0.lines().next().unwrap();
    std::fs::write(t.join("s1x/trials.jsonl"), rows.join("\n") + "\n").unwrap();
    assert_refused(
        &bin(&["merge", "s0", "s1x", "--out", "m"], t),
        &["s1x", "not one of shard 1/2"],
    );
    assert!(!t.join("m").join("trials.jsonl").exists());
    assert!(
        bin(&["merge", "s0", "s1", "--out", "m"], t)
            .status
            .success()
    );
}

#[test]
fn compare_refuses_an_unfinished_batch_unless_allow_partial() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    batch(t, "whole", None);
    batch(t, "short", None);
    let rows = std::fs::read_to_string(t.join("short/trials.jsonl")).unwrap();
    let kept: Vec<&str> = rows.lines().take(4).collect();
    std::fs::write(t.join("short/trials.jsonl"), kept.join("\n") + "\n").unwrap();
    assert_refused(
        &bin(&["compare", "whole", "short"], t),
        &[
            "short",
            "unfinished",
            "4 of its 6 trials",
            "--allow-partial",
        ],
    );
    std::fs::remove_file(t.join("short/summary.json")).unwrap();
    assert_refused(
        &bin(&["compare", "short", "whole"], t),
        &["short", "no summary.json"],
    );
    let o = bin(&["compare", "whole", "short", "--allow-partial"], t);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn run_and_batch_refuse_an_out_that_holds_another_run_or_experiment() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    let a = arena();
    let run = |out: &str, seed: &str| {
        bin(
            &[
                "run",
                "--arena",
                &a,
                "--controller",
                "random",
                "--agent",
                "point",
                "--seed",
                seed,
                "--out",
                out,
            ],
            t,
        )
    };
    batch(t, "b", None);
    let before = snapshot(&t.join("b"));
    assert_refused(&run("b", "0"), &["b", "a batch", "untouched"]);
    assert_eq!(snapshot(&t.join("b")), before);

    assert!(run("r", "0").status.success());
    let before = snapshot(&t.join("r"));
    assert!(
        run("r", "0").status.success(),
        "the same run may be written again"
    );
    assert_refused(&run("r", "1"), &["r", "another run"]);
    let a2 = arena();
    let o = bin(
        &[
            "batch",
            "--arena",
            &a2,
            "--controller",
            "random",
            "--agent",
            "point",
            "--trials",
            "6",
            "--out",
            "r",
        ],
        t,
    );
    assert_refused(&o, &["r", "a run"]);
    assert_eq!(snapshot(&t.join("r")), before);
}

/// A recorded replay that is not the trial its row describes (two replays swapped) is refused
/// by `view`, naming the replay file, rather than drawn under the wrong row.
#[test]
fn view_refuses_a_recorded_replay_that_disagrees_with_its_row() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tmp.path().join("b");
    let o = bin(
        &[
            "batch",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
            "--trials",
            "2",
            "--record",
            "--out",
            out.to_str().unwrap(),
        ],
        root,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let replays = out.join("replays");
    let (a, b) = (
        replays.join("trial-000000.json"),
        replays.join("trial-000001.json"),
    );
    let tmp_file = replays.join("swap");
    std::fs::rename(&a, &tmp_file).unwrap();
    std::fs::rename(&b, &a).unwrap();
    std::fs::rename(&tmp_file, &b).unwrap();
    let o = bin(&["view", out.to_str().unwrap()], root);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("trial-00000") && err.contains("the replay is of trial"),
        "{err}"
    );
}
