//! No lost results: an output directory that cannot take the results is refused with a clear
//! error BEFORE any trial runs, for every command that runs trials or simulations (issue 8).
use std::path::Path;
use std::process::{Command, Output};
use std::time::Instant;

use crate::support::cli::bin;

/// Each trial-running command with `OUT` standing for its output directory. The counts are
/// large so that starting the work by mistake would be slow and visible.
fn commands() -> Vec<(&'static str, Vec<&'static str>)> {
    let exp = ["--arena", "arenas/robot-open.toml", "--controller", "pmoth"];
    let mut v = Vec::new();
    let with = |head: &[&'static str], tail: &[&'static str]| {
        head.iter().chain(tail).copied().collect::<Vec<_>>()
    };
    v.push(("run", with(&["run"], &with(&exp, &["--out", "OUT"]))));
    v.push((
        "batch",
        with(
            &["batch"],
            &with(&exp, &["--trials", "5000", "--out", "OUT"]),
        ),
    ));
    v.push((
        "sweep",
        with(
            &["sweep"],
            &with(
                &exp,
                &["--trials", "5000", "--scale", "0.5,1", "--out", "OUT"],
            ),
        ),
    ));
    v.push((
        "rehearse",
        vec![
            "rehearse",
            "--arena",
            "arenas/robot-open.toml",
            "--trials",
            "5000",
            "--out",
            "OUT",
        ],
    ));
    v.push((
        "plume",
        vec![
            "plume",
            "--arena",
            "arenas/robot-open.toml",
            "--duration",
            "3000",
            "--out",
            "OUT",
        ],
    ));
    v.push((
        "dataset synth",
        vec![
            "dataset",
            "synth",
            "--arena",
            "arenas/tunnel-open.toml",
            "--moths",
            "500",
            "--out",
            "OUT",
        ],
    ));
    v
}

fn run_with_out(args: &[&str], out: &Path) -> Output {
    let args: Vec<String> = args
        .iter()
        .map(|a| {
            if *a == "OUT" {
                out.display().to_string()
            } else {
                a.to_string()
            }
        })
        .collect();
    bin().args(&args).output().unwrap()
}

fn assert_refused_early(name: &str, o: &Output, started: Instant, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
    assert_eq!(err.matches("error:").count(), 1, "{name}: {err}");
    assert!(err.contains("output directory"), "{name}: {err}");
    assert!(err.contains("nothing was run"), "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: `{n}` missing from: {err}");
    }
    // The work asked for takes minutes; a refusal takes well under that.
    assert!(
        started.elapsed().as_secs() < 20,
        "{name}: took {:?}",
        started.elapsed()
    );
}

#[test]
fn an_out_directory_that_cannot_be_created_is_refused_before_any_trial() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let out = file.join("results");
    for (name, args) in commands() {
        let t0 = Instant::now();
        let o = run_with_out(&args, &out);
        assert_refused_early(name, &o, t0, &["a-file/results", "cannot create it"]);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a directory");
}

#[test]
fn an_out_path_that_is_a_file_is_refused_before_any_trial() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("results.txt");
    std::fs::write(&file, "keep me").unwrap();
    for (name, args) in commands() {
        let t0 = Instant::now();
        let o = run_with_out(&args, &file);
        assert_refused_early(name, &o, t0, &["results.txt", "not a directory"]);
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}

/// A full disk, simulated with a file-size limit (`ulimit -f`, SIGXFSZ ignored so writes fail
/// with EFBIG as they would with ENOSPC): the probe of the expected output size fails first.
#[cfg(target_os = "linux")]
#[test]
fn no_room_for_the_results_is_refused_before_any_trial() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, args) in commands() {
        if name == "run" || name == "plume" {
            continue; // a few MiB: below the limit that lets the binary itself run
        }
        let out = tmp.path().join(name.replace(' ', "-"));
        let mut line = String::from("trap '' XFSZ; ulimit -f 512; exec \"$0\"");
        for a in &args {
            line.push_str(" '");
            line.push_str(&if *a == "OUT" {
                out.display().to_string()
            } else {
                a.to_string()
            });
            line.push('\'');
        }
        let t0 = Instant::now();
        let o = Command::new("bash")
            .arg("-c")
            .arg(&line)
            .arg(env!("CARGO_BIN_EXE_cpt-arena"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert_refused_early(name, &o, t0, &["cannot write", "of output"]);
        // Nothing but the (empty) directory is left behind.
        let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        assert!(left.is_empty(), "{name}: {left:?}");
    }
}
