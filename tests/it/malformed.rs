//! Every malformed input in `tests/malformed/cases.toml` is refused through the binary with exit
//! code 2 and one message naming the file and the problem, shorter than 4 kB (an input's long
//! line is never echoed whole), and never a panic.
use std::path::PathBuf;
use std::process::Command;

use serde::Deserialize;

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    /// The malformed file (omitted for command-line cases, whose message names the flag).
    file: Option<String>,
    args: Vec<String>,
    expect: Vec<String>,
}

#[test]
fn every_malformed_input_is_refused_with_a_clear_message() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("tests/malformed");
    let cases: Cases =
        toml::from_str(&std::fs::read_to_string(dir.join("cases.toml")).unwrap()).unwrap();
    assert!(cases.case.len() >= 130, "{} cases", cases.case.len());
    let mut failures = Vec::new();
    for case in &cases.case {
        let tmp = tempfile::tempdir().unwrap();
        let file = case
            .file
            .as_ref()
            .map_or(String::new(), |f| format!("tests/malformed/{f}"));
        assert!(
            file.is_empty() || root.join(&file).exists(),
            "{}: {file} is missing",
            case.name
        );
        let dir = file.rsplit_once('/').map_or("", |(d, _)| d);
        let args: Vec<String> = case
            .args
            .iter()
            .map(|a| {
                a.replace("{file}", &file)
                    .replace("{dir}", dir)
                    .replace("{tmp}", tmp.path().to_str().unwrap())
            })
            .collect();
        let o = Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
            .args(&args)
            .current_dir(&root)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let name = file.rsplit('/').next().unwrap();
        let ok = o.status.code() == Some(2)
            && !err.contains("panicked")
            && err.matches("error:").count() == 1
            && err.len() < 4096
            && err.contains(name)
            && case.expect.iter().all(|e| err.contains(e.as_str()));
        if !ok {
            failures.push(format!("{} (exit {:?}): {err}", case.name, o.status.code()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
