//! The documents hold what they promise: every citation of the model document resolves to a
//! section of `docs/MODELS.md`, every relative link of the README and `docs/` to a file (and a
//! heading) of the repository, and the README's ten-minute tour, run as written, writes the
//! files it names.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every text file under the repository's sources, robot and arena files, examples, README and
/// docs (not `target/`), with its contents.
fn texts() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if let Ok(text) = std::fs::read_to_string(&p) {
                out.push((p, text));
            }
        }
    }
    let mut out = Vec::new();
    for d in ["src", "robots", "arenas", "examples", "docs", "benches"] {
        walk(&root().join(d), &mut out);
    }
    for f in ["README.md", "Cargo.toml"] {
        out.push((
            root().join(f),
            std::fs::read_to_string(root().join(f)).unwrap(),
        ));
    }
    out
}

/// The section numbers of `docs/MODELS.md` (`## 4b. Title` gives `4b`).
fn model_sections() -> BTreeSet<String> {
    let text = std::fs::read_to_string(root().join("docs/MODELS.md")).unwrap();
    text.lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|l| l.split_once(". ").map(|(n, _)| n.to_string()))
        .collect()
}

#[test]
fn every_citation_of_the_model_document_resolves() {
    let sections = model_sections();
    for n in [
        "1", "2", "3", "4", "4b", "5", "6", "7", "8", "9", "10", "11", "12",
    ] {
        assert!(sections.contains(n), "docs/MODELS.md has no section {n}");
    }
    let mut cited = 0;
    for (path, text) in texts() {
        let mut rest = text.as_str();
        while let Some(at) = rest.find("MODELS.md") {
            let before = &rest[..at];
            let after = &rest[at + "MODELS.md".len()..];
            rest = after;
            if path.ends_with("docs/MODELS.md") {
                continue;
            }
            assert!(
                before.ends_with("docs/") || path.starts_with(root().join("docs")),
                "{}: cites MODELS.md without its folder (docs/MODELS.md)",
                path.display()
            );
            // "section 6", "sections 3 and 4", "5", "9]", "section 8.2".
            let words: Vec<&str> = after
                .trim_start_matches([' ', ','])
                .trim_start_matches("sections ")
                .trim_start_matches("section ")
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '.'))
                .take(3)
                .collect();
            let mut numbers = vec![words[0]];
            if words.get(1) == Some(&"and") {
                numbers.push(words[2]);
            }
            for n in numbers {
                let n = n.trim_end_matches('.');
                let top = n.split('.').next().unwrap();
                if top.is_empty() || !top.starts_with(|c: char| c.is_ascii_digit()) {
                    continue;
                }
                cited += 1;
                assert!(
                    sections.contains(top),
                    "{}: cites docs/MODELS.md section {n}, which it does not have",
                    path.display()
                );
            }
        }
    }
    assert!(cited > 50, "only {cited} numbered citations found");
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(text: &str) -> BTreeSet<String> {
    let mut in_code = false;
    let mut out = BTreeSet::new();
    for l in text.lines() {
        if l.starts_with("```") {
            in_code = !in_code;
        } else if !in_code && l.starts_with('#') {
            out.insert(slug(l.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn every_relative_link_of_the_documents_resolves() {
    let mut docs = vec![root().join("README.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap().flatten() {
        docs.push(e.path());
    }
    let mut links = 0;
    for doc in docs {
        let text = std::fs::read_to_string(&doc).unwrap();
        let mut rest = text.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = &rest[..end];
            if target.contains("://") || target.starts_with("mailto:") || target.contains(' ') {
                continue;
            }
            links += 1;
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let file = if file.is_empty() {
                doc.clone()
            } else {
                doc.parent().unwrap().join(file)
            };
            assert!(
                file.exists(),
                "{}: links to {target}, which does not exist",
                doc.display()
            );
            if !anchor.is_empty() {
                let there = std::fs::read_to_string(&file).unwrap();
                assert!(
                    anchors(&there).contains(anchor),
                    "{}: links to {target}, but {} has no such heading",
                    doc.display(),
                    file.display()
                );
            }
        }
    }
    assert!(links > 5, "only {links} links");
}

/// The tour's commands: every `cpt-arena` line of the sh blocks of the README's section "A
/// ten-minute tour", with the files its `# -> ...` comment names.
fn tour() -> Vec<(Vec<String>, Vec<String>)> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = text
        .find("\n## A ten-minute tour")
        .expect("the README has a tour");
    let section = &text[start + 1..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |e| e + 3)];
    let mut steps = Vec::new();
    let mut in_sh = false;
    for l in section.lines() {
        if l.starts_with("```") {
            in_sh = l == "```sh" && !in_sh;
            continue;
        }
        if !in_sh || !l.starts_with("cpt-arena ") {
            continue;
        }
        let (command, files) = l.split_once("# ->").unwrap_or((l, ""));
        let args: Vec<String> = command
            .split_whitespace()
            .skip(1)
            .map(str::to_string)
            .collect();
        let files: Vec<String> = files
            .split(',')
            .map(|f| f.trim().to_string())
            .filter(|f| !f.is_empty() && !f.starts_with('('))
            .collect();
        steps.push((args, files));
    }
    steps
}

#[test]
fn the_readme_tour_runs_as_written_and_writes_what_it_names() {
    let steps = tour();
    assert!(steps.len() >= 5, "{steps:?}");
    // A fresh clone's root: the shipped files, and nothing written yet.
    let tmp = tempfile::tempdir().unwrap();
    for d in ["arenas", "robots", "tests", "examples"] {
        std::os::unix::fs::symlink(root().join(d), tmp.path().join(d)).unwrap();
    }
    for (args, files) in &steps {
        // No quoting in the tour's commands: each word is one argument.
        assert!(!args.iter().any(|a| a.contains(['\'', '"'])), "{args:?}");
        let o = Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
            .args(args)
            .current_dir(tmp.path())
            .output()
            .unwrap();
        // `compare` exits 1 when the candidate is worse: a verdict, not a failure.
        let ok = match args[0].as_str() {
            "compare" => matches!(o.status.code(), Some(0 | 1)),
            _ => o.status.success(),
        };
        assert!(
            ok,
            "cpt-arena {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr)
        );
        for f in files {
            assert!(
                tmp.path().join(f).exists(),
                "cpt-arena {} did not write {f}",
                args.join(" ")
            );
        }
    }
}
