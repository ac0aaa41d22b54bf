//! End-to-end tests of `batch`, `merge` and their failure modes through the real binary.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::cli::{bin, run, stderr};

fn batch(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--trials",
        "12",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// Asserts that two batch directories hold the same bytes in each of `files`.
fn assert_same(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        assert_eq!(read(a.join(f)), read(b.join(f)), "{f} differs");
    }
}

fn read(p: PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn jobs_and_shards_give_the_same_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let one = tmp.path().join("one");
    let two = tmp.path().join("two");
    assert!(batch(&one, &["--jobs", "1"]).status.success());
    let o = batch(&two, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same(&one, &two, &["trials.jsonl", "summary.json"]);
    let text = String::from_utf8(read(one.join("trials.jsonl"))).unwrap();
    assert_eq!(text.lines().count(), 12);

    let mut shards = Vec::new();
    for i in 0..4 {
        let d = tmp.path().join(format!("shard{i}"));
        let shard = format!("{i}/4");
        let o = batch(&d, &["--shard", &shard, "--jobs", "1"]);
        assert!(o.status.success(), "{}", stderr(&o));
        shards.push(d.to_str().unwrap().to_string());
    }
    let merged = tmp.path().join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().rev().cloned());
    args.extend(["--out".to_string(), merged.to_str().unwrap().to_string()]);
    let o = bin().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["trials.jsonl", "summary.json", "experiment.json"] {
        assert_eq!(read(one.join(f)), read(merged.join(f)), "{f}");
    }
    // A missing shard is named.
    let o = bin()
        .args([
            "merge",
            &shards[0],
            &shards[1],
            "--out",
            tmp.path().join("partial").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("shards 2, 3 of 4 are missing"),
        "{}",
        stderr(&o)
    );
}

/// `command` (batch or sweep) of casting in robot-open, slow enough to be interrupted.
fn slow(command: &str, trials: &str, extra: &[&str], out: &Path) -> Command {
    let mut c = bin();
    c.args([command, "--arena", "arenas/robot-open.toml"])
        .args(["--controller", "casting", "--trials", trials])
        .args(["--jobs", "2", "--seed", "9"])
        .args(extra)
        .args(["--out", out.to_str().unwrap()]);
    c
}

fn slow_batch(out: &Path) -> Command {
    slow("batch", "150", &[], out)
}

fn lines(p: &Path) -> usize {
    std::fs::read_to_string(p)
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// Starts the slow batch, waits until some rows are on disk, then sends `signal`.
fn interrupt(out: &Path, signal: &str) -> std::process::ExitStatus {
    let mut child = slow_batch(out).stderr(Stdio::null()).spawn().unwrap();
    let rows = out.join("trials.jsonl");
    let t0 = Instant::now();
    while lines(&rows) < 5 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    child.wait().unwrap()
}

#[test]
fn kill_then_resume_equals_an_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    assert!(slow_batch(&whole).output().unwrap().status.success());

    let killed = tmp.path().join("killed");
    interrupt(&killed, "-KILL");
    let partial = lines(&killed.join("trials.jsonl"));
    assert!(partial < 150, "the batch finished before it was killed");
    // Tear the last line, as a kill in the middle of a write would.
    let rows = killed.join("trials.jsonl");
    let text = std::fs::read_to_string(&rows).unwrap();
    std::fs::write(&rows, &text[..text.len() - 17]).unwrap();
    // Without --resume the directory is refused, untouched.
    let o = slow_batch(&killed).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let mut resume = slow_batch(&killed);
    resume.arg("--resume");
    let o = resume.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same(&whole, &killed, &["trials.jsonl", "summary.json"]);
}

#[test]
fn ctrl_c_stops_cleanly_and_resume_finishes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("b");
    let status = interrupt(&out, "-INT");
    assert_eq!(status.code(), Some(130));
    let text = std::fs::read_to_string(out.join("trials.jsonl")).unwrap();
    assert!(text.ends_with('\n'), "a clean stop leaves whole lines");
    assert!(!out.join("summary.json").exists());
    let mut resume = slow_batch(&out);
    resume.arg("--resume");
    assert!(resume.output().unwrap().status.success());
    assert_eq!(lines(&out.join("trials.jsonl")), 150);
}

/// A sweep of two points, slow enough to be interrupted in its first point.
fn slow_sweep(out: &Path) -> Command {
    slow("sweep", "80", &["--scale", "10,20"], out)
}

#[test]
fn ctrl_c_stops_a_sweep_cleanly_and_the_same_command_finishes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    let child = slow_sweep(&out)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let rows = out.join("points/p000/trials.jsonl");
    let t0 = Instant::now();
    while lines(&rows) < 5 && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("run the same command again"), "{err}");
    assert!(
        !out.join("sweep.csv").exists(),
        "an interrupted sweep wrote its table"
    );
    let kept = lines(&rows);
    assert!((5..80).contains(&kept), "{kept} rows in the first point");
    assert!(std::fs::read_to_string(&rows).unwrap().ends_with('\n'));
    // The same command keeps the finished trials and completes both points.
    let o = slow_sweep(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(lines(&rows), 80);
    assert_eq!(lines(&out.join("points/p001/trials.jsonl")), 80);
    assert_eq!(lines(&out.join("sweep.csv")), 3);
}

#[test]
fn sweep_and_rehearse_check_jobs_like_batch() {
    let tmp = tempfile::tempdir().unwrap();
    for cmd in [
        vec!["sweep", "--controller", "casting", "--trials", "2"],
        vec!["rehearse", "--trials", "2"],
    ] {
        let out = tmp.path().join(cmd[0]);
        let o = bin()
            .args(&cmd)
            .args(["--arena", "arenas/robot-open.toml", "--jobs", "0"])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_refused(&o, "--jobs must be between 1 and 1024");
        assert!(!out.exists(), "{}: refused work touched --out", cmd[0]);
    }
}

#[test]
fn a_sweep_point_given_twice_is_refused_and_touches_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for (flags, needle) in [
        (vec!["--scale", "10,20,10"], "--scale: 10 is given twice"),
        (
            vec!["--param", "arena.plume.meander_gain=0.1,0.2,0.10"],
            "--param arena.plume.meander_gain: 0.10 is given twice",
        ),
        (
            vec!["--param", "robot.motor.mismatch=1,1.0"],
            "--param robot.motor.mismatch: 1.0 is given twice",
        ),
    ] {
        let out = tmp.path().join("s");
        let mut args = vec!["--trials", "2"];
        args.extend(flags);
        let o = pmoth_sweep(&out, &args);
        assert_refused(&o, needle);
        assert!(!out.exists(), "refused work touched --out");
    }
}

fn assert_refused(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "`{needle}` missing from: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_batch_inputs_are_refused_and_touch_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("b");
    let out_s = out.to_str().unwrap();
    let o = run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "greedy",
        "--trials",
        "3",
        "--out",
        out_s,
    ]);
    assert_refused(&o, "unknown controller `greedy`");
    let o = run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--trials",
        "0",
        "--out",
        out_s,
    ]);
    assert_refused(&o, "--trials");
    let o = run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--trials",
        "3",
        "--shard",
        "5/4",
        "--out",
        out_s,
    ]);
    assert_refused(&o, "5/4");
    assert!(!out.exists());

    assert!(batch(&out, &[]).status.success());
    let before = read(out.join("trials.jsonl"));
    let summary = read(out.join("summary.json"));
    let o = run(&[
        "batch",
        "--arena",
        "arenas/robot-obstacle.toml",
        "--controller",
        "pmoth",
        "--trials",
        "12",
        "--seed",
        "5",
        "--out",
        out_s,
        "--resume",
    ]);
    assert_refused(&o, "another experiment");
    assert_eq!(read(out.join("trials.jsonl")), before);
    assert_eq!(read(out.join("summary.json")), summary);
}

#[test]
fn compare_flags_a_worse_candidate_only() {
    let tmp = tempfile::tempdir().unwrap();
    let d = |n: &str| tmp.path().join(n);
    let mk = |out: &Path, arena: &str, controller: &str, seed: &str| {
        let o = run(&[
            "batch",
            "--arena",
            arena,
            "--controller",
            controller,
            "--trials",
            "16",
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    mk(&d("pmoth"), "arenas/robot-open.toml", "pmoth", "1");
    mk(&d("random"), "arenas/robot-open.toml", "random", "1");
    mk(&d("fresh"), "arenas/robot-open.toml", "pmoth", "2");
    mk(&d("obstacle"), "arenas/robot-obstacle.toml", "pmoth", "1");
    let cmp = |a: &str, b: &str, extra: &[&str]| {
        let mut args = vec!["compare", a, b, "--json"];
        args.extend_from_slice(extra);
        run(&args)
    };
    let p = d("pmoth");
    let (p, r, f, ob) = (
        p.to_str().unwrap(),
        d("random").to_str().unwrap().to_string(),
        d("fresh").to_str().unwrap().to_string(),
        d("obstacle").to_str().unwrap().to_string(),
    );
    let o = cmp(p, &r, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["test"], "mcnemar_exact");
    let o = cmp(p, &f, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["test"], "fisher_exact");
    let o = cmp(p, &ob, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--allow-different"), "{}", stderr(&o));
    let o = cmp(p, &ob, &["--allow-different"]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(1)),
        "{}",
        stderr(&o)
    );
}

/// A P-Moth sweep in robot-open into `out` with `extra` flags (which set the points). P-Moth,
/// because in the patchy plume (issue 15) Casting no longer finds the source there at any of
/// the scales below (0 of 30 each), while P-Moth has a clear best (seed 0: 0 %, 93 %, 73 %).
fn pmoth_sweep(out: &Path, extra: &[&str]) -> Output {
    bin()
        .args([
            "sweep",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
        ])
        .args(extra)
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap()
}

/// The rows of point `k` of the sweep in `out`, as JSON.
fn point_rows(out: &Path, k: usize) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join(format!("points/p{k:03}/trials.jsonl")))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn sweep_names_the_best_scale_and_writes_its_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let o = pmoth_sweep(
        &out,
        &["--scale", "0.5,10,30", "--trials", "30", "--seed", "0"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rates: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap().parse().unwrap())
        .collect();
    assert_eq!(rates.len(), 3);
    // Too small a scale crawls, too large a one overshoots the plume: the best lies between.
    assert!(rates[1] > rates[0] && rates[1] > rates[2], "{rates:?}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("best by rate: scale 10"), "{stdout}");
    // The choice is written, with the line that applies it to the robot file.
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("best.json")).unwrap()).unwrap();
    assert_eq!(best["objective"], "rate");
    assert_eq!(best["scale"], 10.0);
    let apply = best["apply"].as_str().unwrap();
    assert!(
        apply.contains("displacement_scale = 10") && apply.contains("mecanum.toml"),
        "{apply}"
    );
    assert!(stdout.contains(&format!("apply: {apply}")), "{stdout}");
    // Neighbouring points are tested on their shared seeds.
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with(",mcnemar_p_vs_previous")
    );
    let p: f64 = csv
        .lines()
        .nth(2)
        .unwrap()
        .rsplit(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((0.0..=1.0).contains(&p), "{csv}");
    // The chart marks the scale derived from the robot's speeds, beside the time to source.
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.contains("derived 27.7") && svg.contains("median time to source"));
    assert!(
        std::fs::read_to_string(out.join("sweep.svg"))
            .unwrap()
            .starts_with("<svg")
    );
    // Every point ran on the same seeds.
    let seeds = |k: usize| -> Vec<serde_json::Value> {
        point_rows(&out, k)
            .iter()
            .map(|r| r["seeds"].clone())
            .collect()
    };
    assert_eq!(seeds(0), seeds(2));
}

#[test]
fn a_wheel_spread_swept_from_the_command_line_draws_and_records_wheel_factors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("spread");
    let o = pmoth_sweep(
        &out,
        &[
            "--trials",
            "3",
            "--param",
            "robot.motor.wheel_spread=0,0.05",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = |k: usize| point_rows(&out, k);
    // Identical wheels write no factors (the rows stay as they were); a spread writes four per
    // trial, different between trials, all near 1.
    assert!(rows(0).iter().all(|r| r.get("wheel_factors").is_none()));
    let factors: Vec<Vec<f64>> = rows(1)
        .iter()
        .map(|r| serde_json::from_value(r["wheel_factors"].clone()).unwrap())
        .collect();
    assert_eq!(factors.len(), 3);
    assert!(
        factors
            .iter()
            .all(|f| f.len() == 4 && f.iter().all(|x| (0.85..=1.15).contains(x)))
    );
    assert_ne!(factors[0], factors[1]);
}

#[test]
fn rehearse_says_whether_the_paper_lies_inside_each_interval_and_warns_when_not() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run(&["rehearse", "--trials", "3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("reference (real)"), "{text}");
    assert!(text.contains("Reference: the paper's real robot"), "{text}");
    let err = stderr(&o);
    for name in ["gp", "pmoth"] {
        let row = text
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} row in {text}"));
        let outside = row.contains(" NO ");
        assert!(outside || row.contains(" yes "), "{row}");
        let warned = err.contains(&format!("real {name} rate of the paper's real robot"));
        assert_eq!(outside, warned, "{row}\n{err}");
    }
    // A note comes with the warnings only.
    assert_eq!(
        err.contains("noise_v"),
        err.contains("real robot,"),
        "{err}"
    );
    let casting = text.lines().find(|l| l.starts_with("casting")).unwrap();
    assert!(casting.contains("not in the reference"), "{casting}");
}

/// A rehearsal that cannot match the paper (clean air, a robot that barely moves: GP 0/3, whose
/// interval, 0-56 %, leaves out the paper's 60 %) warns, and one note says where the measured
/// reasons are and which of the robot's own figures to measure.
#[test]
fn a_warning_of_rehearse_comes_with_a_note_on_what_to_measure() {
    let tmp = tempfile::tempdir().unwrap();
    let arena = tmp.path().join("blank.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/arenas/robot-open.toml"
    ))
    .unwrap();
    let blank = text.replace("amount_ppm_m3 = 0.006 ", "amount_ppm_m3 = 0.0 ");
    assert_ne!(blank, text);
    std::fs::write(&arena, blank).unwrap();
    let out = tmp.path().join("r");
    let o = run(&[
        "rehearse",
        "--arena",
        arena.to_str().unwrap(),
        "--scale",
        "0.01",
        "--trials",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("real gp rate of the paper's real robot, 60 %"),
        "{err}"
    );
    let notes: Vec<&str> = err.lines().filter(|l| l.starts_with("note:")).collect();
    assert_eq!(notes.len(), 1, "{err}");
    assert!(
        notes[0].contains("noise_v") && notes[0].contains("What the simulator does not reproduce"),
        "{}",
        notes[0]
    );
}

/// Outside the paper's arena a rehearsal has no reference unless one is given, and says so;
/// with a lab's file its rows are held against the lab's trials (and a file naming a batch the
/// rehearsal does not run is refused before any trial).
#[test]
fn rehearse_holds_the_rates_against_your_own_reference_and_the_paper_only_in_its_arena() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run(&[
        "rehearse",
        "--arena",
        "arenas/robot-obstacle.toml",
        "--trials",
        "2",
        "--controls=false",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("Reference: none"), "{text}");
    assert!(!text.contains("12/20"), "{text}");
    assert!(!stderr(&o).contains("warning: the real"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("reference.json")).unwrap(),
        "null\n"
    );

    let reference = tmp.path().join("ours.toml");
    std::fs::write(
        &reference,
        "name = \"our lab\"\n[[controller]]\nname = \"pmoth\"\nsuccesses = 1\ntrials = 10\ntimes_to_source_s = [61.5]\n",
    )
    .unwrap();
    let out = tmp.path().join("r2");
    let o = run(&[
        "rehearse",
        "--arena",
        "arenas/robot-obstacle.toml",
        "--trials",
        "2",
        "--controls=false",
        "--reference",
        reference.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("Reference: our lab"), "{text}");
    let row = text.lines().find(|l| l.starts_with("pmoth")).unwrap();
    assert!(
        row.contains("1/10 = 10 %") && row.contains("(real 61.5 s)"),
        "{row}"
    );

    std::fs::write(
        &reference,
        "name = \"our lab\"\n[[controller]]\nname = \"pmoht\"\nsuccesses = 1\ntrials = 10\n",
    )
    .unwrap();
    let out = tmp.path().join("r3");
    let o = run(&[
        "rehearse",
        "--reference",
        reference.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("ours.toml") && err.contains("pmoht"), "{err}");
    assert!(!out.exists());
}

/// A robot file whose displacement scale is not the one derived from its speeds is rehearsed
/// with the file's, and the rehearsal says so, with the derived value and the flag to run it.
#[test]
fn rehearse_notes_a_robot_scale_that_is_not_the_derived_one() {
    let tmp = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        root.join("robots/mecanum.urdf"),
        tmp.path().join("mecanum.urdf"),
    )
    .unwrap();
    let text = std::fs::read_to_string(root.join("robots/mecanum.toml")).unwrap();
    let robot = tmp.path().join("mecanum.toml");
    std::fs::write(
        &robot,
        text.replace("displacement_scale = 27.7", "displacement_scale = 20.0"),
    )
    .unwrap();
    let out = tmp.path().join("r");
    let args = |robot: &std::path::Path| {
        vec![
            "rehearse".to_string(),
            "--robot".into(),
            robot.display().to_string(),
            "--trials".into(),
            "1".into(),
            "--controls=false".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    let a = args(&robot);
    let o = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("displacement scale, 20, is not the one derived")
            && err.contains("--scale 27.7"),
        "{err}"
    );
    // The shipped robot's scale is the derived one: no note.
    std::fs::remove_dir_all(&out).unwrap();
    let a = args(&root.join("robots/mecanum.urdf"));
    let o = run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        !stderr(&o).contains("is not the one derived"),
        "{}",
        stderr(&o)
    );
}

/// A swept key that the file does not have is the flag's fault: the error names the flag and
/// the user's own file, not the generated copy, and nothing runs.
#[test]
fn a_sweep_key_typo_names_the_flag_and_the_users_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sw");
    let o = run(&[
        "sweep",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--param",
        "robot.motor.mismach=1,2",
        "--trials",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("robots/mecanum.toml")
            && err.contains("--param robot.motor.mismach")
            && err.contains("unknown field `mismach`")
            && !err.contains("p000"),
        "{err}"
    );
    assert!(!out.join("sweep.csv").exists());
}

/// Rehearsing the robot in the wind tunnel is refused for what is wrong first: the robot does
/// not fit between the walls (not the model's inputs, which the tunnel's clocks also miss).
#[test]
fn rehearse_in_the_wind_tunnel_names_the_walls() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = run(&[
        "rehearse",
        "--arena",
        "arenas/tunnel-open.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("between this field's walls") && !err.contains("inputs"),
        "{err}"
    );
    assert!(!out.exists());
}

/// A reference's real trajectories (a folder of t_s,x_m,y_m CSVs beside the reference file)
/// are kept with the rehearsal and drawn by `view` over the batch's simulated paths.
#[test]
fn view_draws_a_references_real_trajectories_over_the_batch() {
    let tmp = tempfile::tempdir().unwrap();
    let real = tmp.path().join("real/gp");
    std::fs::create_dir_all(&real).unwrap();
    for (k, y) in [0.0, 0.1].into_iter().enumerate() {
        let rows: String = (0..20)
            .map(|i| format!("{},{},{y}\n", i as f64 * 0.5, 1.5 - 0.06 * i as f64))
            .collect();
        std::fs::write(
            real.join(format!("trial{k}.csv")),
            format!("t_s,x_m,y_m\n{rows}"),
        )
        .unwrap();
    }
    let reference = tmp.path().join("ours.toml");
    std::fs::write(
        &reference,
        "name = \"our lab\"\n[[controller]]\nname = \"gp\"\nsuccesses = 2\ntrials = 2\ntrajectories = \"real/gp\"\n",
    )
    .unwrap();
    let out = tmp.path().join("r");
    let o = run(&[
        "rehearse",
        "--trials",
        "2",
        "--controls=false",
        "--reference",
        reference.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["view", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Whichever file the gp batch's page is, its data carries the two real paths.
    let mut found = false;
    for e in walk(&out) {
        if e.extension().is_some_and(|x| x == "html") {
            let text = std::fs::read_to_string(&e).unwrap();
            if text.contains("\"real_label\":\"our lab\"") {
                assert!(text.contains("\"real\":[[1500,0,"), "{}", e.display());
                found = true;
            }
        }
    }
    assert!(found, "no page carries the real trajectories");
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// A swept key that reaches nothing simulated (the robot file's `urdf`, which every point's
/// copy pins to the original; an arena's `description`) is refused before any trial: its
/// points would run identical trials under two names.
#[test]
fn a_sweep_key_that_changes_nothing_simulated_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    for (param, file) in [
        ("robot.urdf=a.urdf,b.urdf", "mecanum"),
        ("arena.description=one,two", "robot-open.toml"),
    ] {
        let out = tmp.path().join(param.split('=').next().unwrap());
        let o = run(&[
            "sweep",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
            "--param",
            param,
            "--trials",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{param}");
        let err = stderr(&o);
        assert!(
            err.contains("identical trials") && err.contains(file),
            "{err}"
        );
        assert!(!out.join("sweep.csv").exists());
    }
}

/// A batch run by a SLURM job array's task: `--shard slurm`, or no `--shard` at all, takes
/// the task's shard from the environment and says so in `experiment.json`; the merged shards
/// are the local run, byte for byte; `--jobs` defaults to the task's CPUs.
#[test]
fn a_slurm_array_task_runs_its_own_shard_and_the_merge_is_the_local_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = |s: &str| dir.path().join(s).to_str().unwrap().to_string();
    let bin = env!("CARGO_BIN_EXE_cpt-arena");
    let root = env!("CARGO_MANIFEST_DIR");
    let batch = |out: &str, shard: Option<&str>, env: &[(&str, &str)]| {
        let mut c = std::process::Command::new(bin);
        c.current_dir(root).args([
            "batch",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
            "--trials",
            "8",
            "--seed",
            "4",
            "--out",
            out,
        ]);
        if let Some(s) = shard {
            c.args(["--shard", s]);
        }
        for k in [
            "SLURM_ARRAY_TASK_ID",
            "SLURM_ARRAY_TASK_COUNT",
            "SLURM_ARRAY_TASK_MIN",
            "SLURM_ARRAY_TASK_STEP",
            "SLURM_CPUS_PER_TASK",
        ] {
            c.env_remove(k);
        }
        c.envs(env.iter().copied());
        c.output().unwrap()
    };
    let local = d("local");
    assert!(batch(&local, None, &[]).status.success());
    // An array of 1-2 (MIN 1): task 1 is shard 0/2, task 2 shard 1/2; the first by --shard
    // slurm, the second with --shard left out.
    let array = |id: &str| {
        vec![
            ("SLURM_ARRAY_TASK_ID", id.to_string()),
            ("SLURM_ARRAY_TASK_COUNT", "2".to_string()),
            ("SLURM_ARRAY_TASK_MIN", "1".to_string()),
            ("SLURM_CPUS_PER_TASK", "1".to_string()),
        ]
    };
    let env1 = array("1");
    let env1: Vec<(&str, &str)> = env1.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let env2 = array("2");
    let env2: Vec<(&str, &str)> = env2.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let o = batch(&d("s0"), Some("slurm"), &env1);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = batch(&d("s1"), None, &env2);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a task of a SLURM job array"));
    let exp: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("s1/experiment.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(exp["shard"]["index"], 1);
    assert_eq!(exp["shard"]["count"], 2);
    assert!(
        exp["shard_from"]
            .as_str()
            .unwrap()
            .contains("SLURM_ARRAY_TASK_ID=2"),
        "{exp}"
    );
    let merged = d("merged");
    let o = std::process::Command::new(bin)
        .args(["merge", &d("s0"), &d("s1"), "--out", &merged])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["experiment.json", "trials.jsonl", "summary.json"] {
        assert_eq!(
            std::fs::read(dir.path().join("merged").join(f)).unwrap(),
            std::fs::read(dir.path().join("local").join(f)).unwrap(),
            "{f}"
        );
    }
    // --shard slurm outside a job array is refused, naming what is missing.
    let o = batch(&d("none"), Some("slurm"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("SLURM_ARRAY_TASK_ID"));
}

/// A sweep in shards: `--shard I/K` runs its trials of every point and writes no table (a SLURM
/// array's task takes its shard with --shard left out); `--merge` of a part of the shards
/// names the missing one and writes no point; of all of them it gives the local sweep's
/// `sweep.csv` and `sweep.svg`, byte for byte, and every point's rows.
#[test]
fn a_sweep_in_shards_merges_to_the_local_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let d = |s: &str| dir.path().join(s).to_str().unwrap().to_string();
    let sweep = |out: &str, extra: &[&str], env: &[(&str, &str)]| {
        let mut c = crate::support::cli::bin();
        c.args([
            "sweep",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
            "--param",
            "arena.wind.speed_mps=0.6,0.85",
            "--trials",
            "6",
            "--seed",
            "3",
            "--jobs",
            "1",
            "--out",
            out,
        ])
        .args(extra);
        for k in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT"] {
            c.env_remove(k);
        }
        c.envs(env.iter().copied());
        c.output().unwrap()
    };
    let o = sweep(&d("local"), &[], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = sweep(&d("s0"), &["--shard", "0/2"], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !dir.path().join("s0/sweep.csv").exists(),
        "a shard writes no table"
    );
    let o = sweep(
        &d("s1"),
        &[],
        &[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let exp = std::fs::read_to_string(dir.path().join("s1/points/p001/experiment.json")).unwrap();
    assert!(exp.contains("SLURM_ARRAY_TASK_ID=1"), "{exp}");
    // One shard of two: refused, naming the missing one; nothing merged.
    let o = sweep(&d("merged"), &["--merge", &d("s0")], &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("shard 1 of 2 is missing"), "{err}");
    assert!(!dir.path().join("merged/points/p000/trials.jsonl").exists());
    let o = sweep(&d("merged"), &["--merge", &d("s0"), &d("s1")], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["sweep.csv", "sweep.svg"] {
        assert_eq!(
            std::fs::read(dir.path().join("merged").join(f)).unwrap(),
            std::fs::read(dir.path().join("local").join(f)).unwrap(),
            "{f}"
        );
    }
    // (each summary.json names its point's swept copy of the arena, under its own --out)
    for p in ["p000", "p001"] {
        assert_eq!(
            std::fs::read_to_string(
                dir.path()
                    .join("merged/points")
                    .join(p)
                    .join("trials.jsonl")
            )
            .unwrap(),
            std::fs::read_to_string(dir.path().join("local/points").join(p).join("trials.jsonl"))
                .unwrap(),
            "{p}"
        );
    }
    // --merge with --shard is refused by the flags.
    let o = sweep(&d("both"), &["--shard", "0/2", "--merge", &d("s0")], &[]);
    assert_eq!(o.status.code(), Some(2));
}

/// `merge` lists every shard that is unfinished, torn or missing, in one message, and exits 2:
/// a job array's failed tasks are resubmitted at once.
#[test]
fn merge_names_every_unfinished_torn_or_missing_shard_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_cpt-arena");
    let shard = |i: u64| {
        let out = dir.path().join(format!("s{i}"));
        let o = std::process::Command::new(bin)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args([
                "batch",
                "--arena",
                "arenas/robot-open.toml",
                "--controller",
                "pmoth",
                "--trials",
                "8",
                "--seed",
                "4",
                "--shard",
            ])
            .arg(format!("{i}/4"))
            .arg("--out")
            .arg(&out)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (s0, s1, s2) = (shard(0), shard(1), shard(2));
    // s1 unfinished (one of its two rows), s2 torn (its last row cut); s3 never ran.
    let rows = std::fs::read_to_string(s1.join("trials.jsonl")).unwrap();
    std::fs::write(
        s1.join("trials.jsonl"),
        rows.lines().next().unwrap().to_string() + "\n",
    )
    .unwrap();
    let rows = std::fs::read_to_string(s2.join("trials.jsonl")).unwrap();
    std::fs::write(s2.join("trials.jsonl"), &rows[..rows.len() - 20]).unwrap();
    let o = std::process::Command::new(bin)
        .arg("merge")
        .args([&s0, &s1, &s2])
        .arg("--out")
        .arg(dir.path().join("all"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    assert!(err.contains("s1: shard 1/4 has 1 of its 2 trials"), "{err}");
    assert!(
        err.contains("s2/trials.jsonl") && err.contains("torn"),
        "{err}"
    );
    assert!(
        err.contains("shards 2, 3 of 4 are missing or unreadable"),
        "{err}"
    );
}
