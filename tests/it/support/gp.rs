//! The shipped model cut to fewer training rows, shared by the tests that need a model quick
//! to prepare (`crate::support::gp`).
#![allow(dead_code)] // each module uses its own subset

use std::path::{Path, PathBuf};

use cpt_arena::gp::{FitOptions, GpModel};

/// The shipped `robots/moth-gp.json` cut to its first `n` training rows, with the same kernel
/// and normalisation (not refitted), saved as `dir/moth-gp-N.json`.
pub fn shipped_model_cut(n: usize, dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shipped = GpModel::load(&root.join("robots/moth-gp.json")).unwrap();
    let opts = FitOptions {
        initial: Some(shipped.kernel().clone()),
        optimize: false,
        ..FitOptions::default()
    };
    let cut = GpModel::fit(
        &shipped.train_inputs()[..n * 4],
        4,
        &shipped.train_outputs()[..n * 2],
        &opts,
    )
    .unwrap();
    let path = dir.join(format!("moth-gp-{n}.json"));
    cut.save(&path).unwrap();
    path
}
