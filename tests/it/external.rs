//! The external controller (`--controller external`): the two example programs through `run`,
//! `batch` and `rehearse`, determinism across `--jobs` and `--fresh-process`, a program over
//! TCP, realtime pacing, misbehaving programs (each a `controller_error` with its reason and no
//! process left behind), and the external GP client against the built-in model.
//!
//! Needs `python3` on the PATH (`.ci/run` installs it when missing).
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

use cpt_arena::controller::external::{ExternalSpec, Program};
use cpt_arena::experiment::{BodySpec, Setup};
use cpt_arena::gp::{FitOptions, GpModel};
use cpt_arena::trial::Outcome;

use crate::support::cli::{bin, run, stderr};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const UPWIND: &str = "python3 examples/external/upwind.py";

fn batch(out: &Path, exec: &str, trials: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "external",
        "--exec",
        exec,
        "--trials",
        trials,
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// `cpt-arena run` of the program `exec` in `arena`, with `extra` flags, into `out`.
fn run_trial(arena: &str, exec: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--arena",
        arena,
        "--controller",
        "external",
        "--exec",
        exec,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

fn rows(dir: &Path) -> Vec<serde_json::Value> {
    read(&dir.join("trials.jsonl"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn the_upwind_program_runs_one_trial_and_reaches_the_source_upwind() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = run_trial("arenas/robot-open.toml", UPWIND, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let trial: serde_json::Value = serde_json::from_str(&read(&out.join("trial.json"))).unwrap();
    assert_eq!(trial["inputs"]["controller"], "external");
    assert_eq!(trial["inputs"]["external"]["program"]["exec"], UPWIND);
    assert_eq!(trial["inputs"]["external"]["pacing"], "lockstep");
    // Straight upwind from 1.5 m: the source's 250 mm circle is reached along the centre line.
    assert_eq!(trial["outcome"], "success", "{trial}");
    let path = trial["path_length_m"].as_f64().unwrap();
    assert!((1.2..1.3).contains(&path), "path {path} m");
    // The program's state labels reach the trajectory.
    let traj = read(&out.join("trajectory.csv"));
    assert!(
        traj.lines().skip(2).all(|l| l.ends_with(",upwind")),
        "{traj}"
    );
}

#[test]
fn a_deterministic_program_gives_the_same_rows_for_any_jobs_and_with_fresh_processes() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two, fresh) = (
        tmp.path().join("one"),
        tmp.path().join("two"),
        tmp.path().join("fresh"),
    );
    let gp = gp_client_with_small_model(tmp.path());
    for (dir, extra) in [
        (&one, &["--jobs", "1"][..]),
        (&two, &["--jobs", "2"][..]),
        (&fresh, &["--jobs", "2", "--fresh-process"][..]),
    ] {
        let o = batch(dir, &gp, "4", extra);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let a = read(&one.join("trials.jsonl"));
    assert_eq!(a.lines().count(), 4);
    assert_eq!(a, read(&two.join("trials.jsonl")));
    assert_eq!(a, read(&fresh.join("trials.jsonl")));
    // The GP client draws from its seed: the four trials are not all the same.
    let r = rows(&one);
    assert!(
        r.iter()
            .any(|row| row["path_length_m"] != r[0]["path_length_m"]),
        "{a}"
    );
}

/// A copy of the shipped model on its first 200 training rows at its own hyperparameters, and
/// the command line of the GP client on it (its pure-Python factorisation is then instant).
fn gp_client_with_small_model(dir: &Path) -> String {
    let shipped = GpModel::load(&root().join("robots/moth-gp.json")).unwrap();
    let n = 200;
    let x = &shipped.train_inputs()[..n * 4];
    let y = &shipped.train_outputs()[..n * 2];
    let opts = FitOptions {
        initial: Some(shipped.kernel().clone()),
        optimize: false,
        ..FitOptions::default()
    };
    let small = GpModel::fit(x, 4, y, &opts).unwrap();
    let path = dir.join("small-gp.json");
    small.save(&path).unwrap();
    format!(
        "python3 examples/external/gp_client.py --model '{}'",
        path.display()
    )
}

#[test]
fn the_gp_client_runs_a_trial_and_a_batch() {
    let tmp = tempfile::tempdir().unwrap();
    let gp = gp_client_with_small_model(tmp.path());
    let out = tmp.path().join("run");
    let o = run_trial("arenas/robot-open.toml", &gp, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let traj = read(&out.join("trajectory.csv"));
    // A random walk until four samples exist, then the model.
    assert!(traj.contains(",random") && traj.contains(",gp"), "{traj}");
    let dir = tmp.path().join("batch");
    let o = batch(&dir, &gp, "4", &["--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
    assert_eq!(summary["n"], 4, "{summary}");
    assert!(summary["outcomes"].get("controller_error").is_none());
}

/// The mean and standard deviation of the external GP client match the library's exact
/// prediction to 1e-9 (relative); the built-in controller draws with the fast variance path,
/// within its documented 1e-3 of the exact one. The model is the shipped one cut to its first
/// 300 training rows (same kernel, same normalisation): the client's pure-Python Cholesky is
/// O(N^3), and the shipped 1500 rows take it half a minute for the same arithmetic.
#[test]
fn the_gp_client_predicts_what_the_built_in_model_predicts() {
    let tmp = tempfile::tempdir().unwrap();
    let model_path = crate::support::gp::shipped_model_cut(300, tmp.path());
    let mut model = GpModel::load(&model_path).unwrap();
    let inputs: Vec<[f64; 4]> = vec![
        [0.1221, 0.1221, 0.1221, 0.1221],
        [0.2, 0.15, 0.12, 0.12],
        [0.12, 0.2, 0.35, 0.5],
        [0.6, 0.6, 0.55, 0.4],
        [1.2, 0.9, 0.5, 0.3],
        [0.117, 0.13, 0.117, 0.14],
    ];
    let mut child = Command::new("python3")
        .args(["examples/external/gp_client.py", "--predict", "--model"])
        .arg(&model_path)
        .current_dir(root())
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("python3 on the PATH");
    {
        let mut stdin = child.stdin.take().unwrap();
        for x in &inputs {
            writeln!(stdin, "{},{},{},{}", x[0], x[1], x[2], x[3]).unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), inputs.len());
    model.prepare_fast_variance(1e-3, faer::Par::Seq).unwrap();
    let mut scratch = model.scratch();
    for (x, got) in inputs.iter().zip(&lines) {
        let exact = model.predict(x).unwrap();
        let fast = model.predict_fast_with(x, &mut scratch).unwrap();
        for o in 0..2 {
            let (m, s) = (
                got["mean"][o].as_f64().unwrap(),
                got["std"][o].as_f64().unwrap(),
            );
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
            // the mean against the predictive spread: a mirrored model's mean dy is zero up to
            // rounding, where a relative error means nothing
            let err = (m - exact.mean[o]).abs() / exact.mean[o].abs().max(exact.std[o]);
            assert!(err < 1e-9, "{x:?} mean {m} vs {}", exact.mean[o]);
            assert!(
                rel(s, exact.std[o]) < 1e-9,
                "{x:?} std {s} vs {}",
                exact.std[o]
            );
            assert_eq!(fast.mean[o], exact.mean[o]);
            assert!(
                rel(fast.std[o], s) <= 1e-3 + 1e-9,
                "{x:?} fast std {}",
                fast.std[o]
            );
        }
    }
}

/// A misbehaving program (a script written into `dir`): it notes its pid in `dir/pids`, answers
/// `good` commands, then does `then`.
fn bad_program(dir: &Path, name: &str, then: &str) -> String {
    let script = dir.join(format!("{name}.py"));
    let pids = dir.join(format!("{name}.pids"));
    std::fs::write(
        &script,
        format!(
            r#"import json, os, sys, time
with open({pids:?}, "a") as f:
    f.write(f"{{os.getpid()}}\n")
good = 0
for line in sys.stdin:
    if json.loads(line)["type"] != "samples":
        continue
    if good < 3:
        good += 1
        print(json.dumps({{"type": "command", "frame": "body", "velocity": {{"vx_mps": 0.01, "vy_mps": 0.0}}}}), flush=True)
        continue
    print("about to misbehave", file=sys.stderr, flush=True)
{then}
"#
        ),
    )
    .unwrap();
    format!("python3 '{}'", script.display())
}

fn assert_reaped(pids: &Path) {
    let text = read(pids);
    assert!(!text.trim().is_empty());
    for pid in text.lines() {
        let proc = PathBuf::from(format!("/proc/{pid}"));
        assert!(
            !proc.exists(),
            "process {pid} is still there: {:?}",
            std::fs::read_to_string(proc.join("stat"))
        );
    }
}

#[test]
fn misbehaving_programs_end_their_trials_as_controller_errors_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "crash",
            "    sys.exit(3)",
            "closed its stdout; it exited with status 3",
        ),
        (
            "garbage",
            "    print('hello there', flush=True)",
            "not a JSON object",
        ),
        ("silent", "    time.sleep(30)", "no answer within 0.5 s"),
        (
            "nan",
            "    print(json.dumps({'type': 'command', 'frame': 'body', 'velocity': {'vx_mps': float('nan'), 'vy_mps': 0.0}}), flush=True)",
            "NaN",
        ),
    ];
    for (name, then, reason) in cases {
        let exec = bad_program(tmp.path(), name, then);
        let dir = tmp.path().join(name);
        let o = batch(&dir, &exec, "2", &["--jobs", "1", "--reply-timeout", "0.5"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let rows = rows(&dir);
        assert_eq!(rows.len(), 2, "{name}");
        for row in &rows {
            assert_eq!(row["outcome"], "controller_error", "{name}: {row}");
            let e = &row["controller_error"];
            let got = e["reason"].as_str().unwrap();
            assert!(got.contains(reason), "{name}: {got}");
            // Three commands were answered: the fourth tick, at 1.2 s, failed.
            assert!(
                (e["t_s"].as_f64().unwrap() - 1.2).abs() < 1e-9,
                "{name}: {e}"
            );
            assert!(
                e["stderr"].as_str().unwrap().contains("about to misbehave"),
                "{name}: {e}"
            );
        }
        // Counted apart, like numerical errors.
        let summary: serde_json::Value =
            serde_json::from_str(&read(&dir.join("summary.json"))).unwrap();
        assert_eq!(summary["n"], 0, "{name}: {summary}");
        assert_eq!(summary["outcomes"]["controller_error"], 2, "{name}");
        // One program per trial: the first was killed after its failure.
        let pids = tmp.path().join(format!("{name}.pids"));
        assert_eq!(read(&pids).lines().count(), 2, "{name}");
        assert_reaped(&pids);
    }
}

#[test]
fn a_program_that_cannot_start_or_a_missing_program_flag_is_refused_clearly() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("b");
    let o = run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "external",
        "--trials",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--exec 'CMD ARGS'"), "{}", stderr(&o));
    let o = run(&[
        "run",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--exec",
        UPWIND,
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is for --controller external"),
        "{}",
        stderr(&o)
    );
    // A command that does not exist: the trial's row says so.
    let o = batch(&dir, "no-such-program-here --x", "1", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = rows(&dir);
    let reason = r[0]["controller_error"]["reason"].as_str().unwrap();
    assert!(
        reason.contains("cannot start `no-such-program-here`"),
        "{reason}"
    );
}

/// A program that listens on a loopback port: the simulator connects to it.
#[test]
fn a_program_reached_over_tcp_drives_the_robot() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        let (stream, _) = listener.accept().unwrap();
        let mut out = stream.try_clone().unwrap();
        let mut seen = Vec::new();
        for line in BufReader::new(stream).lines() {
            let line = line.unwrap();
            let msg: serde_json::Value = serde_json::from_str(&line).unwrap();
            let kind = msg["type"].as_str().unwrap().to_string();
            if kind == "samples" {
                // Upwind at 0.1 m/s, written as a displacement over the period.
                let d = 0.1 * 0.4;
                writeln!(
                    out,
                    r#"{{"type":"command","frame":"wind","displacement":{{"dx_m":{},"dy_m":0}}}}"#,
                    -d
                )
                .unwrap();
            }
            if !seen.contains(&kind) {
                seen.push(kind.clone());
            }
            if kind == "bye" {
                break;
            }
        }
        seen
    });
    let mut spec = ExternalSpec::new(Program::Connect(addr.to_string()));
    spec.reply_timeout_s = 10.0;
    let setup = Setup::builder(&root().join("arenas/robot-open.toml"))
        .body(BodySpec::Robot(&root().join("robots/mecanum.urdf")))
        .program(spec)
        .build()
        .unwrap();
    let run = setup.run(0, 0, false).unwrap();
    assert_eq!(run.result.outcome, Outcome::Success, "{:?}", run.result);
    drop(setup);
    let seen = server.join().unwrap();
    assert_eq!(seen, ["hello", "samples", "bye"]);
}

/// `--realtime`: the trial takes its simulated time in wall time, and the body takes each
/// command up a link latency (each way) after the tick.
#[test]
fn realtime_pacing_takes_wall_time_and_delays_the_commands() {
    let tmp = tempfile::tempdir().unwrap();
    let arena = tmp.path().join("short.toml");
    let text = read(&root().join("arenas/robot-open.toml"))
        .replace("time_limit_s = 300.0", "time_limit_s = 1.5");
    std::fs::write(&arena, text).unwrap();
    let trial = |extra: &[&str], out: &str| {
        let out = tmp.path().join(out);
        let t0 = std::time::Instant::now();
        let o = run_trial(arena.to_str().unwrap(), UPWIND, &out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        let traj = read(&out.join("trajectory.csv"));
        let x: Vec<f64> = traj
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        (t0.elapsed().as_secs_f64(), x)
    };
    let (_, lockstep) = trial(&[], "lockstep");
    let (wall, realtime) = trial(&["--realtime", "--link-latency", "0.15"], "realtime");
    // Paced at its ticks: the last, at 1.2 s, is answered after 1.2 s + the latency.
    assert!(wall >= 1.35, "a 1.5 s trial took {wall} s of wall time");
    // At 0.1 s the lockstep robot has begun to move upwind (-x); the realtime one, whose first
    // command arrives after 2 x 0.15 s, has not.
    let moved = |x: &[f64]| 1.5 - x[0];
    assert!(moved(&lockstep) > 1e-4, "{lockstep:?}");
    assert!(moved(&realtime).abs() < 1e-6, "{realtime:?}");
    assert!(realtime[realtime.len() - 1] < 1.5 - 0.02, "{realtime:?}");
}

#[test]
fn rehearse_takes_a_program_as_one_more_contender() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rehearsal");
    let o = run(&[
        "rehearse",
        "--trials",
        "2",
        "--exec",
        UPWIND,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8(o.stdout).unwrap();
    let line = table
        .lines()
        .find(|l| l.starts_with("external"))
        .unwrap_or_else(|| panic!("{table}"));
    assert!(line.contains("2/2"), "{line}");
    assert!(out.join("external/trials.jsonl").is_file());
}

/// Over 200 trials in robot-open the external GP client on the shipped model succeeds as
/// often as the built-in gp controller, within sampling noise (a two-proportion z-test at the
/// 1 % level). Slow (the client computes in pure Python; about 100 s here): `cargo test
/// --release --test it -- --ignored external::`.
#[test]
#[ignore]
fn the_gp_client_succeeds_as_often_as_the_built_in_gp() {
    let arena = root().join("arenas/robot-open.toml");
    let robot = root().join("robots/mecanum.urdf");
    let trials = 200u64;
    let count = |setup: &Setup| -> (u64, u64) {
        let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let dir = tempfile::tempdir().unwrap();
        let exp = cpt_arena::experiment::batch::Experiment::new(
            setup.inputs.clone(),
            11,
            trials,
            cpt_arena::experiment::batch::Shard::WHOLE,
        );
        let options = cpt_arena::experiment::batch::BatchOptions {
            jobs: 2,
            resume: false,
            record: false,
        };
        let s = cpt_arena::experiment::batch::run_batch(
            setup,
            &exp,
            dir.path(),
            &options,
            &mut (),
            &stop,
        )
        .unwrap();
        (s.successes, s.n)
    };
    let builtin = Setup::builder(&arena)
        .robot(&robot)
        .controller(cpt_arena::experiment::ControllerKind::Gp)
        .model(Some(&root().join("robots/moth-gp.json")))
        .build()
        .unwrap();
    let mut spec = ExternalSpec::new(Program::Exec(format!(
        "python3 {} --model {}",
        root().join("examples/external/gp_client.py").display(),
        root().join("robots/moth-gp.json").display()
    )));
    spec.start_timeout_s = 300.0;
    let external = Setup::builder(&arena)
        .body(BodySpec::Robot(&robot))
        .program(spec)
        .build()
        .unwrap();
    let (kb, nb) = count(&builtin);
    let (ke, ne) = count(&external);
    assert_eq!((nb, ne), (trials, trials));
    let (pb, pe) = (kb as f64 / nb as f64, ke as f64 / ne as f64);
    let p = (kb + ke) as f64 / (nb + ne) as f64;
    let se = (p * (1.0 - p) * (1.0 / nb as f64 + 1.0 / ne as f64)).sqrt();
    let z = (pb - pe) / se;
    eprintln!("built-in gp {kb}/{nb}, external gp client {ke}/{ne}, z = {z:.2}");
    assert!(z.abs() < 2.576, "built-in {pb} vs external {pe}: z = {z}");
}

/// Ctrl-C (SIGINT to the simulator alone) during a batch of a slow program: the batch stops
/// with exit code 130, keeps its finished rows (none a `controller_error`), leaves no program
/// running, and `--resume` finishes it with the rows of an uninterrupted run.
#[test]
fn ctrl_c_stops_a_batch_of_programs_and_leaves_none_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let script = tmp.path().join("slow.py");
    let pids = tmp.path().join("slow.pids");
    std::fs::write(
        &script,
        format!(
            r#"import json, os, sys, time
with open({pids:?}, "a") as f:
    f.write(f"{{os.getpid()}}\n")
for line in sys.stdin:
    kind = json.loads(line)["type"]
    if kind == "samples":
        time.sleep(0.01)
        print(json.dumps({{"type": "command", "frame": "wind", "velocity": {{"vx_mps": -0.1, "vy_mps": 0.0}}}}), flush=True)
    elif kind == "bye":
        break
"#
        ),
    )
    .unwrap();
    let exec = format!("python3 '{}'", script.display());
    let out = tmp.path().join("b");
    let mut child = bin()
        .args(["batch", "--arena", "arenas/robot-open.toml"])
        .args(["--controller", "external", "--exec", &exec])
        .args(["--trials", "16", "--jobs", "2", "--seed", "7"])
        .args(["--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let rows_path = out.join("trials.jsonl");
    let count = |p: &Path| std::fs::read_to_string(p).map_or(0, |t| t.lines().count());
    let t0 = std::time::Instant::now();
    while count(&rows_path) < 3 && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let kept = rows(&out);
    assert!(!kept.is_empty() && kept.len() < 16, "{} rows", kept.len());
    assert!(kept.iter().all(|r| r["outcome"] != "controller_error"));
    assert_reaped(&pids);
    // The rest, resumed, gives what one uninterrupted run gives.
    let o = batch(&out, &exec, "16", &["--jobs", "2", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = tmp.path().join("whole");
    let o = batch(&whole, &exec, "16", &["--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&rows_path), read(&whole.join("trials.jsonl")));
}

/// `view` of an external batch runs the program again for the paths of the trials it shows
/// (lockstep, so the same trials).
#[test]
fn view_runs_a_lockstep_program_again_for_the_paths() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("b");
    let o = batch(&dir, UPWIND, "2", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["view", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(said.contains("2 trials re-simulated"), "{said}");
    assert!(!said.contains("cannot re-simulate"), "{said}");
}

/// What a program starts ends with it: a child it spawned (here `sleep`, noted in a file)
/// is gone when its trial ends, whether the program failed or finished well.
#[test]
fn a_programs_own_children_do_not_outlive_its_trial() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, then) in [
        ("fails", "    sys.exit(3)"),
        (
            "finishes",
            "    print(json.dumps({'type': 'command', 'frame': 'body', 'velocity': {'vx_mps': 0.0, 'vy_mps': 0.0}}), flush=True)",
        ),
    ] {
        let kids = tmp.path().join(format!("{name}.kids"));
        let spawn = format!(
            "import subprocess\nkid = subprocess.Popen(['sleep', '300'])\nwith open({kids:?}, 'a') as f:\n    f.write(f'{{kid.pid}}\\n')\n"
        );
        let exec = bad_program(tmp.path(), name, then);
        // Start the child first thing, before the program's loop.
        let script = tmp.path().join(format!("{name}.py"));
        let text = std::fs::read_to_string(&script).unwrap();
        std::fs::write(&script, format!("{spawn}{text}")).unwrap();
        let dir = tmp.path().join(name);
        let o = batch(&dir, &exec, "2", &["--jobs", "1", "--reply-timeout", "0.5"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        // Give the kernel a moment to reap the orphans.
        std::thread::sleep(std::time::Duration::from_millis(200));
        let kids_text = read(&kids);
        assert!(!kids_text.trim().is_empty(), "{name}");
        for pid in kids_text.lines() {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
            // Gone, or at most a zombie waiting for init.
            assert!(
                stat.is_empty() || stat.split_whitespace().nth(2) == Some("Z"),
                "{name}: child {pid} outlived its trial: {stat}"
            );
        }
    }
}
