//! Puts the shipped arenas, robot and model into the Python package (`cpt_arena/data/`), so the
//! wheel carries them: maturin packs the package's files after this crate is built. The copies
//! are made from the repository's own `arenas/` and `robots/` on every build that changes them,
//! and are not committed (`python/.gitignore`).
use std::path::Path;

fn main() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let repo = here.parent().expect("python/ sits in the repository");
    for dir in ["arenas", "robots"] {
        let from = repo.join(dir);
        let to = here.join("cpt_arena").join("data").join(dir);
        println!("cargo:rerun-if-changed={}", from.display());
        std::fs::create_dir_all(&to).expect("the package's data directory");
        for entry in std::fs::read_dir(&from).expect("the repository's shipped files") {
            let path = entry.expect("a directory entry").path();
            if !path.is_file() {
                continue;
            }
            let name = path.file_name().expect("a file name");
            let target = to.join(name);
            let bytes = std::fs::read(&path).expect("a shipped file");
            if std::fs::read(&target).ok().as_deref() != Some(&bytes[..]) {
                std::fs::write(&target, &bytes).expect("a copy in the package");
            }
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
}
