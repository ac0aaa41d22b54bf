//! Paths that are not regular files (issue 18): an input that is a FIFO, a device or a directory
//! is refused at once (never a hang, never an endless read); an `--out` that is a device, a FIFO
//! or a symlink to one is refused before any work and left untouched. Linux (mkfifo, /dev).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

/// Runs the binary; a hang would be a failure, so it is killed after 20 s.
fn run(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(args)
        .current_dir(root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            panic!("{args:?} hung");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn assert_refused(o: &Output, expect: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in {err}");
    }
}

fn drive(arena: &str) -> Vec<String> {
    [
        "drive",
        "--arena",
        arena,
        "--velocity",
        "0,0,0",
        "--duration",
        "1",
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_without_hanging() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("arena.toml");
    mkfifo(&fifo);
    let fifo = fifo.to_str().unwrap();
    let dir = tmp.path().to_str().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (drive(fifo), "is a FIFO"),
        (drive(dir), "is a directory"),
        (drive("/dev/zero"), "is a character device"),
        (
            [
                "gp",
                "predict",
                "--model",
                fifo,
                "--input",
                "tests/fixtures/gp/small_query.csv",
            ]
            .map(String::from)
            .to_vec(),
            "is a FIFO",
        ),
        (
            [
                "gp",
                "predict",
                "--model",
                "robots/moth-gp.json",
                "--input",
                "/dev/zero",
            ]
            .map(String::from)
            .to_vec(),
            "is a character device",
        ),
        (
            [
                "gp",
                "fit",
                "--data",
                fifo,
                "--out",
                &format!("{dir}/m.json"),
            ]
            .map(String::from)
            .to_vec(),
            "is a FIFO",
        ),
        (
            [
                "run",
                "--arena",
                "arenas/robot-open.toml",
                "--controller",
                "pmoth",
                "--robot",
                fifo,
                "--out",
                &format!("{dir}/run"),
            ]
            .map(String::from)
            .to_vec(),
            "is a FIFO",
        ),
    ];
    for (args, expect) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_refused(&run(&args), &[expect]);
    }
}

#[test]
fn an_out_that_is_a_device_a_fifo_or_a_symlink_to_one_is_refused_and_left_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo");
    mkfifo(&fifo);
    let link = tmp.path().join("null");
    std::os::unix::fs::symlink("/dev/null", &link).unwrap();
    let exp = ["--arena", "arenas/robot-open.toml", "--controller", "pmoth"];
    for out in [fifo.to_str().unwrap(), link.to_str().unwrap(), "/dev/null"] {
        let commands: Vec<Vec<&str>> = vec![
            [&["run"][..], &exp, &["--out", out]].concat(),
            [&["batch"][..], &exp, &["--trials", "5000", "--out", out]].concat(),
            vec![
                "gp",
                "fit",
                "--data",
                "tests/fixtures/gp/small_train.csv",
                "--out",
                out,
            ],
            vec![
                "train",
                "--data",
                "tests/fixtures/gp/small_train.csv",
                "--out",
                out,
            ],
            vec![
                "gp",
                "predict",
                "--model",
                "robots/moth-gp.json",
                "--input",
                "tests/fixtures/gp/small_query.csv",
                "--out",
                out,
            ],
        ];
        for args in commands {
            let t0 = Instant::now();
            let o = run(&args);
            assert_refused(&o, &["left untouched"]);
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "{args:?}: work started"
            );
        }
    }
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

/// An argument that is not UTF-8 is refused before anything runs, naming it: every path and
/// name given is recorded as text in the outputs, where it would become something else.
#[test]
fn an_argument_that_is_not_utf8_is_refused_by_its_position() {
    use std::os::unix::ffi::OsStrExt;
    let tmp = tempfile::tempdir().unwrap();
    let mut out = tmp.path().as_os_str().to_owned();
    out.push(std::ffi::OsStr::from_bytes(b"/batch\xff"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args([
            "batch",
            "--arena",
            "arenas/robot-open.toml",
            "--controller",
            "pmoth",
        ])
        .args(["--trials", "1", "--out"])
        .arg(&out)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: argument 9") && err.contains("not valid UTF-8"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
}
