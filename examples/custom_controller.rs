//! A new strategy in about 50 lines, run through the same batches and statistics as the built-in
//! controllers: "surge upwind after a hit, else sweep crosswind", batched and compared against
//! the GP controller on the same seeds.
//!
//! Run: `cargo run --release --example custom_controller`
use std::path::Path;
use std::sync::atomic::AtomicBool;

use cpt_arena::controller::{Controller, ControllerSetup, Motion, Observation};
use cpt_arena::experiment::batch::{BatchOptions, Experiment, Shard, run_batch};
use cpt_arena::experiment::compare::compare;
use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::robot::BodyVelocity;
use cpt_arena::sensor::EdgeDetector;
use rand_chacha::ChaCha8Rng;

/// Upwind for 2 s after each hit, otherwise crosswind legs that reverse every 3 s.
struct SurgeSweep {
    setup: Option<ControllerSetup>,
    detector: EdgeDetector,
    surge_left_s: f64,
    leg_s: f64,
    side: f64,
}

impl Controller for SurgeSweep {
    fn name(&self) -> &str {
        "surge-sweep"
    }
    fn reset(&mut self, setup: &ControllerSetup, _rng: ChaCha8Rng) {
        self.setup = Some(setup.clone());
        self.detector = EdgeDetector::new(0.03, 5);
        (self.surge_left_s, self.leg_s, self.side) = (0.0, 0.0, 1.0);
    }
    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        let setup = self.setup.as_ref().unwrap();
        let hit = obs
            .samples_v
            .iter()
            .fold(false, |h, &v| self.detector.push(v) | h);
        if hit {
            self.surge_left_s = 2.0;
        }
        let dt = setup.control_period_s;
        let (angle, state) = if self.surge_left_s > 0.0 {
            self.surge_left_s -= dt;
            (setup.upwind_body_rad, "surge")
        } else {
            self.leg_s += dt;
            if self.leg_s >= 3.0 {
                (self.leg_s, self.side) = (0.0, -self.side);
            }
            (
                setup.upwind_body_rad + self.side * std::f64::consts::FRAC_PI_2,
                "sweep",
            )
        };
        let speed = 0.15;
        Motion::new(
            BodyVelocity::new(speed * angle.cos(), speed * angle.sin(), 0.0),
            state,
        )
    }
}

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = root.join("arenas/robot-open.toml");
    let robot = root.join("robots/mecanum.urdf");
    let out = std::env::temp_dir().join(format!("cpt-custom-{}", std::process::id()));
    let mine = Setup::builder(&arena)
        .robot(&robot)
        .custom("surge-sweep", || {
            Box::new(SurgeSweep {
                setup: None,
                detector: EdgeDetector::new(0.03, 5),
                surge_left_s: 0.0,
                leg_s: 0.0,
                side: 1.0,
            })
        })
        .build()?;
    let model = root.join("robots/moth-gp.json");
    let gp = Setup::builder(&arena)
        .robot(&robot)
        .controller(ControllerKind::Gp)
        .model(Some(&model))
        .build()?;
    let options = BatchOptions {
        jobs: 2,
        resume: false,
        record: false,
    };
    let stop = AtomicBool::new(false);
    for (name, setup) in [("gp", &gp), ("mine", &mine)] {
        let exp = Experiment::new(setup.inputs.clone(), 7, 40, Shard::WHOLE);
        let s = run_batch(setup, &exp, &out.join(name), &options, &mut (), &stop)?;
        println!(
            "{:<12} {:>2}/{} successes ({:.0} %, 95 % CI {:.0}-{:.0} %)",
            setup.inputs.controller,
            s.successes,
            s.n,
            100.0 * s.rate,
            100.0 * s.rate_ci95[0],
            100.0 * s.rate_ci95[1]
        );
    }
    let c = compare(&out.join("gp"), &out.join("mine"), 0.05, false)?;
    println!(
        "{} on the same seeds: one-sided p = {:.3} that surge-sweep is worse than gp{}",
        c.test,
        c.p_value,
        if c.regression { " (it is)" } else { "" }
    );
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
