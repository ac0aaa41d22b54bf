//! The displacement-scale sweep from code: the GP controller at several scales on the same
//! seeds, printing the success rate at each and the best scale.
//!
//! Run: `cargo run --release --example scale_sweep`
use std::path::Path;

use rayon::prelude::*;

use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::stats::{Z_95, wilson_interval};

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = root.join("arenas/robot-open.toml");
    let robot = root.join("robots/mecanum.urdf");
    let model = root.join("robots/moth-gp.json");
    let trials = 16;
    let mut best = (0.0, -1.0);
    for scale in [5.0, 10.0, 20.0, 40.0] {
        let setup = Setup::builder(&arena)
            .robot(&robot)
            .controller(ControllerKind::Gp)
            .model(Some(&model))
            .scale(Some(scale))
            .build()?;
        // Trials are independent: run them on all cores (the seeds make the order irrelevant).
        let k = (0..trials)
            .into_par_iter()
            .map(|i| setup.run(11, i, false).map(|r| r.is_success() as u64))
            .sum::<Result<u64, _>>()?;
        let rate = k as f64 / trials as f64;
        let (lo, hi) = wilson_interval(k, trials, Z_95);
        println!(
            "scale {scale:>5}: {k:>2}/{trials} ({:>3.0} %, 95 % CI {:.0}-{:.0} %)",
            100.0 * rate,
            100.0 * lo,
            100.0 * hi
        );
        if rate > best.1 {
            best = (scale, rate);
        }
    }
    println!("best scale: {} ({:.0} %)", best.0, 100.0 * best.1);
    Ok(())
}
