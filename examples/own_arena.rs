//! An arena built in code, not from a file: a 2 x 1.2 m walled field, a fan blowing along +y,
//! a box and a cylinder between start and source, then a few P-Moth and GP trials in it.
//!
//! Run: `cargo run --release --example own_arena`
use std::path::Path;

use cpt_arena::arena::{Arena, Boundary, Emission, Field, Obstacle, Pose2, Source, Steps, Wind};
use cpt_arena::controller::{GpController, PMoth};
use cpt_arena::gp::GpModel;
use cpt_arena::robot::Robot;
use cpt_arena::trial::{TrialOptions, TrialSeeds, run_trial};

fn main() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = Arena {
        name: "hallway".into(),
        description: "built in code: fan along +y, two obstacles".into(),
        field: Field {
            x_min_m: -0.6,
            x_max_m: 0.6,
            y_min_m: -0.2,
            y_max_m: 1.8,
            polygon_m: None,
            boundary: Boundary::Walls,
            wall_thickness_m: 0.05,
        },
        source: Source { x_m: 0.0, y_m: 0.0 },
        starts: vec![Pose2 {
            x_m: 0.0,
            y_m: 1.5,
            heading_rad: -std::f64::consts::FRAC_PI_2,
        }],
        start_region: None,
        wind: Wind {
            speed_mps: 0.85,
            direction_rad: std::f64::consts::FRAC_PI_2,
        },
        emission: Emission {
            period_s: 1.0,
            open_s: 0.2,
            phase_s: 0.0,
        },
        obstacles: vec![
            Obstacle::Circle {
                x_m: 0.15,
                y_m: 0.8,
                radius_m: 0.05,
            },
            Obstacle::Box {
                x_m: -0.25,
                y_m: 1.1,
                size_x_m: 0.2,
                size_y_m: 0.1,
                angle_rad: 0.3,
            },
        ],
        success_radius_m: 0.25,
        time_limit_s: 120.0,
        steps: Steps::default(),
        plume: Default::default(),
        sensor_array: None,
        origin: None,
    };
    arena.validate()?;
    let robot = Robot::load(root.join("robots/mecanum.urdf"))?;
    let model = std::sync::Arc::new(GpModel::load(&root.join("robots/moth-gp.json"))?);
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: robot.params.displacement_scale,
        record_trajectory: false,
    };
    for seed in 0..4 {
        let seeds = TrialSeeds {
            environment: seed,
            controller: seed + 100,
        };
        let pm = run_trial(&arena, &robot, &mut PMoth::default(), seeds, &options)?;
        let gp = run_trial(
            &arena,
            &robot,
            &mut GpController::new(model.clone()),
            seeds,
            &options,
        )?;
        println!(
            "seed {seed}: pmoth {:<12} after {:>5.1} s   gp {:<12} after {:>5.1} s",
            pm.outcome.as_str(),
            pm.end_time_s,
            gp.outcome.as_str(),
            gp.end_time_s
        );
    }
    Ok(())
}
