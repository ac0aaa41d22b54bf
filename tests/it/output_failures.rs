//! Writing fails (issue 18): standard output closed by its reader (`... | head -1`) never
//! panics and exits quietly with the command's own code (0, or compare's verdict); a full
//! device (/dev/full) is exit 2 with one `error:` line naming standard output.
use std::process::Stdio;

use crate::support::cli::bin;

const BASE: &str = "tests/baselines/robot-open-gp";

/// Commands that print to standard output, quickly.
fn printing_commands() -> Vec<Vec<&'static str>> {
    let drive = [
        "drive",
        "--arena",
        "arenas/robot-open.toml",
        "--velocity",
        "0.1,0,0",
        "--duration",
        "1",
    ];
    vec![
        drive.to_vec(),
        [&drive[..], &["--json"]].concat(),
        vec!["compare", BASE, BASE],
        vec!["compare", BASE, BASE, "--json"],
        vec!["--help"],
        vec!["batch", "--help"],
        vec!["--version"],
    ]
}

/// Runs `args` with standard output a pipe whose reader is closed before the child writes.
fn with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_on_standard_output_exits_quietly_with_the_commands_own_code() {
    for args in printing_commands() {
        let (code, err) = with_closed_stdout(&args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("error:"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_closed_pipe_on_standard_error_never_panics() {
    let mut child = bin()
        .args(["compare", BASE, "tests/baselines/missing"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(2));
}

#[test]
fn a_full_device_on_standard_output_is_exit_2_naming_standard_output() {
    if !std::path::Path::new("/dev/full").exists() {
        return;
    }
    for args in printing_commands() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = bin().args(&args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.matches("error:").count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output") && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// A candidate that is worse than the base on the same seeds: the baseline with every success
/// turned into a failure (left the field).
fn worse_candidate(dir: &std::path::Path) -> std::path::PathBuf {
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(BASE);
    let cand = dir.join("worse");
    std::fs::create_dir(&cand).unwrap();
    for f in ["experiment.json", "summary.json"] {
        std::fs::copy(base.join(f), cand.join(f)).unwrap();
    }
    let rows = std::fs::read_to_string(base.join("trials.jsonl")).unwrap();
    assert!(rows.contains("\"outcome\":\"success\""));
    let worse = rows.replace("\"outcome\":\"success\"", "\"outcome\":\"left_field\"");
    std::fs::write(cand.join("trials.jsonl"), worse).unwrap();
    cand
}

#[test]
fn compare_keeps_its_verdict_when_standard_output_is_closed() {
    let tmp = tempfile::tempdir().unwrap();
    let cand = worse_candidate(tmp.path());
    let cand = cand.to_str().unwrap();
    let open = bin().args(["compare", BASE, cand]).output().unwrap();
    assert_eq!(
        open.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&open.stderr)
    );
    for json in [false, true] {
        let mut args = vec!["compare", BASE, cand];
        if json {
            args.push("--json");
        }
        let (code, err) = with_closed_stdout(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

#[test]
fn predictions_to_a_closed_or_full_standard_output() {
    let args = [
        "gp",
        "predict",
        "--model",
        "robots/moth-gp.json",
        "--input",
        "tests/fixtures/gp/small_query.csv",
    ];
    let (code, err) = with_closed_stdout(&args);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
    if std::path::Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = bin().args(args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("cannot write to standard output"), "{err}");
    }
}

/// A rehearsal never writes over one of its inputs: an arena given as the very file the
/// no-odour control's arena would be written to is refused, and left as it was.
#[test]
fn a_rehearsal_refuses_to_write_its_control_arena_over_its_input() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let input = out.join("gp-no-odour/arena.toml");
    std::fs::create_dir_all(input.parent().unwrap()).unwrap();
    let text = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/arenas/robot-open.toml"
    ))
    .unwrap();
    std::fs::write(&input, &text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(["rehearse", "--trials", "1", "--arena"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("which is its input"));
    assert_eq!(std::fs::read(&input).unwrap(), text);
}
