//! The paper's robot experiment from the library API: GP and P-Moth, 20 trials each on the
//! same seeds in the 1.8 x 1.35 m arena, beside the paper's real-robot results.
//!
//! Run: `cargo run --release --example paper_robot`
use std::path::Path;

use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::stats::{Z_95, mcnemar_exact_worse, wilson_interval};

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = root.join("arenas/robot-open.toml");
    let robot = root.join("robots/mecanum.urdf");
    let model = root.join("robots/moth-gp.json");
    let (trials, master_seed) = (20, 0);

    let mut outcomes = Vec::new();
    for (kind, paper) in [(ControllerKind::Gp, 12), (ControllerKind::Pmoth, 8)] {
        let model = (kind == ControllerKind::Gp).then_some(model.as_path());
        let setup = Setup::builder(&arena)
            .robot(&robot)
            .controller(kind)
            .model(model)
            .build()?;
        let wins: Vec<bool> = (0..trials)
            .map(|i| setup.run(master_seed, i, false).map(|r| r.is_success()))
            .collect::<Result<_, _>>()?;
        let k = wins.iter().filter(|w| **w).count() as u64;
        let (lo, hi) = wilson_interval(k, trials, Z_95);
        println!(
            "{:<6} simulated {k:>2}/{trials} ({:.0} %, 95 % CI {:.0}-{:.0} %)   paper (real robot) {paper}/20",
            kind.as_str(),
            100.0 * k as f64 / trials as f64,
            100.0 * lo,
            100.0 * hi
        );
        outcomes.push(wins);
    }
    // Paired by trial: the same seeds gave both controllers the same plumes.
    let gp_only = (0..trials as usize)
        .filter(|&i| outcomes[0][i] && !outcomes[1][i])
        .count();
    let pm_only = (0..trials as usize)
        .filter(|&i| !outcomes[0][i] && outcomes[1][i])
        .count();
    println!(
        "McNemar exact, one-sided, \"P-Moth succeeds less often than GP\": p = {:.3} ({gp_only} solved by GP only, {pm_only} by P-Moth only)",
        mcnemar_exact_worse(gp_only as u64, pm_only as u64)
    );
    Ok(())
}
