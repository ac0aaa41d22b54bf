//! Property tests of the simulator's invariants (issue 8), through the public APIs, with arenas
//! built in code from the shipped ones. Quick in the default profile; the `#[ignore]`d `_many`
//! variants run the same properties with more and longer cases (`cargo test -- --ignored`).
use std::path::Path;

use cpt_arena::arena::{Arena, Boundary, Obstacle, Pose2};
use cpt_arena::controller::{Casting, Controller, PMoth, RandomWalk};
use cpt_arena::gp::{FitOptions, GpModel, Kernel};
use cpt_arena::plume::Plume;
use cpt_arena::robot::{BodyVelocity, Robot};
use cpt_arena::sensor::{Mics5524, Mics5524Params};
use cpt_arena::trial::{Outcome, TrialOptions, TrialSeeds, run_trial};
use cpt_arena::world::World;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn shipped(name: &str) -> Arena {
    Arena::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("arenas/{name}.toml"))).unwrap()
}

fn robot() -> Robot {
    Robot::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/mecanum.toml")).unwrap()
}

/// `cases` cases, the shrunk failures kept beside this file, in
/// `properties.proptest-regressions`. (proptest's default, `SourceParallel`, looks for the
/// nearest folder with a `main.rs`, here `tests/it/`, and would read
/// `tests/proptest-regressions/properties.txt` instead.)
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..ProptestConfig::with_cases(cases)
    }
}

/// An obstacle between the source and the start of robot-open (x 0.15..1.2 m).
fn obstacle() -> impl Strategy<Value = Obstacle> {
    prop_oneof![
        (0.15..1.2f64, -0.5..0.5f64, 0.02..0.2f64)
            .prop_map(|(x_m, y_m, radius_m)| Obstacle::Circle { x_m, y_m, radius_m }),
        (
            0.15..1.2f64,
            -0.5..0.5f64,
            0.02..0.3f64,
            0.02..0.3f64,
            -3.2..3.2f64
        )
            .prop_map(|(x_m, y_m, size_x_m, size_y_m, angle_rad)| Obstacle::Box {
                x_m,
                y_m,
                size_x_m,
                size_y_m,
                angle_rad,
            }),
    ]
}

/// robot-open with the given obstacles, boundary and wind; `None` when validation refuses it
/// (an obstacle over the source or a start pose).
fn arena_with(
    obstacles: Vec<Obstacle>,
    walls: bool,
    wind_speed_mps: f64,
    wind_dir_rad: f64,
) -> Option<Arena> {
    let mut a = shipped("robot-open");
    a.origin = None;
    a.obstacles = obstacles;
    a.field.boundary = if walls {
        Boundary::Walls
    } else {
        Boundary::Open
    };
    a.wind.speed_mps = wind_speed_mps;
    a.wind.direction_rad = wind_dir_rad;
    a.validate().ok().map(|()| a)
}

fn check_no_filament_in_obstacles(
    arena: &Arena,
    seed: u64,
    steps: usize,
) -> Result<(), TestCaseError> {
    let mut plume = Plume::from_seed(arena, seed);
    let dt = arena.steps.plume_s;
    for step in 0..steps {
        plume.step(dt);
        let f = plume.filaments();
        for i in 0..f.x_m.len() {
            let (x, y) = (f.x_m[i], f.y_m[i]);
            prop_assert!(x.is_finite() && y.is_finite() && f.r2_m2[i].is_finite());
            for (k, o) in arena.obstacles.iter().enumerate() {
                prop_assert!(
                    !o.contains(x, y),
                    "step {step}: filament {i} at ({x}, {y}) inside obstacle {k} {o:?}"
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(24))]

    #[test]
    fn no_filament_centre_is_ever_inside_an_obstacle(
        obstacles in prop::collection::vec(obstacle(), 1..5),
        walls in any::<bool>(),
        speed in 0.1..1.5f64,
        dir in -0.6..0.6f64,
        seed in any::<u64>(),
    ) {
        let Some(arena) = arena_with(obstacles, walls, speed, dir) else {
            return Ok(());
        };
        // 4 s: filaments cross the obstacles' region at these wind speeds.
        check_no_filament_in_obstacles(&arena, seed, 800)?;
    }

    #[test]
    fn the_robot_never_leaves_a_walled_arena(
        commands in prop::collection::vec((-3.0..3.0f64, -3.0..3.0f64, -20.0..20.0f64), 1..12),
        heading in -3.2..3.2f64,
        obstacles in prop::collection::vec(obstacle(), 0..3),
    ) {
        let Some(mut arena) = arena_with(obstacles, true, 0.85, 0.0) else {
            return Ok(());
        };
        arena.starts[0].heading_rad = heading;
        check_robot_stays_inside(&arena, &commands, 200)?;
    }

    #[test]
    fn sensor_voltage_stays_within_zero_and_vcc(
        vcc in 1.0..12.0f64,
        load in 1.0e3..1.0e6f64,
        r0 in 1.0e4..2.0e6f64,
        a in 0.1..10.0f64,
        b in 0.05..2.0f64,
        tau_rise in 0.01..5.0f64,
        tau_decay in 0.01..5.0f64,
        ppm in prop::collection::vec(prop_oneof![Just(0.0), 0.0..1.0f64, 0.0..1.0e3f64, 1.0e3..1.0e12f64], 1..200),
        dt in 1.0e-4..0.5f64,
        seed in any::<u64>(),
    ) {
        let params = Mics5524Params {
            vcc_v: vcc,
            adc_reference_v: vcc,
            load_ohm: load,
            r0_ohm: r0,
            curve_a: a,
            curve_b: b,
            tau_rise_s: tau_rise,
            tau_decay_s: tau_decay,
            ..Mics5524Params::default()
        };
        let Ok(mut sensor) = Mics5524::try_new(params) else {
            return Ok(());
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for &c in &ppm {
            sensor.step(dt, c);
            let v = sensor.volts();
            prop_assert!((0.0..=vcc).contains(&v), "{v} V at {c} ppm, Vcc {vcc}");
            let s = sensor.sample(&mut rng);
            prop_assert!((0.0..=vcc).contains(&s), "sample {s} V at {c} ppm, Vcc {vcc}");
        }
    }

    #[test]
    fn gp_variance_is_never_negative(
        d in 1usize..5,
        rows in prop::collection::vec(prop::collection::vec(-1.0..6.0f64, 6), 3..25),
        duplicate in any::<bool>(),
        length in 1.0e-3..1.0e3f64,
        constant in 1.0e-4..1.0e3f64,
        noise in 1.0e-10..1.0f64,
        queries in prop::collection::vec(prop::collection::vec(-1.0e3..1.0e3f64, 4), 1..10),
    ) {
        let mut x = Vec::new();
        let mut y = Vec::new();
        for r in &rows {
            x.extend_from_slice(&r[..d]);
            y.extend_from_slice(&r[4..6]);
        }
        if duplicate {
            // The same input twice: the kernel matrix is singular without noise.
            let first = x[..d].to_vec();
            x.extend_from_slice(&first);
            y.extend_from_slice(&[y[0] + 0.1, y[1] - 0.1]);
        }
        let opts = FitOptions {
            initial: Some(Kernel { constant, length_scales: vec![length], noise_level: noise }),
            optimize: false,
            ..FitOptions::default()
        };
        let Ok(model) = GpModel::fit(&x, d, &y, &opts) else {
            return Ok(());
        };
        let mut points: Vec<Vec<f64>> = queries.iter().map(|q| q[..d].to_vec()).collect();
        points.push(x[..d].to_vec()); // a training input itself
        for p in &points {
            let pred = model.predict(p).unwrap();
            for k in 0..2 {
                prop_assert!(pred.std[k].is_finite() && pred.std[k] >= 0.0, "std {} at {p:?}", pred.std[k]);
                prop_assert!(pred.mean[k].is_finite(), "mean {} at {p:?}", pred.mean[k]);
            }
        }
    }

    #[test]
    fn every_metric_of_a_trial_is_finite(
        kind in 0usize..3,
        env_seed in any::<u64>(),
        ctl_seed in any::<u64>(),
        heading in -3.2..3.2f64,
        obstacles in prop::collection::vec(obstacle(), 0..3),
        walls in any::<bool>(),
    ) {
        let Some(mut arena) = arena_with(obstacles, walls, 0.85, 0.0) else {
            return Ok(());
        };
        arena.time_limit_s = 20.0;
        arena.starts[0].heading_rad = heading;
        check_trial_metrics(&arena, kind, env_seed, ctl_seed)?;
    }
}

fn check_robot_stays_inside(
    arena: &Arena,
    commands: &[(f64, f64, f64)],
    steps_per_command: usize,
) -> Result<(), TestCaseError> {
    let robot = robot();
    let start: Pose2 = arena.starts[0];
    // The robot's footprint may overlap a generated obstacle: a typed refusal, not a case.
    let Ok(mut world) = World::new(arena, &robot, start) else {
        return Ok(());
    };
    let f = &arena.field;
    for &(vx, vy, wz) in commands {
        world.command(BodyVelocity {
            vx_mps: vx,
            vy_mps: vy,
            wz_radps: wz,
        });
        for _ in 0..steps_per_command {
            world.step();
            let p = world.pose();
            prop_assert!(world.is_finite());
            prop_assert!(
                f.contains(p.x_m, p.y_m),
                "t = {:.3} s: robot at ({}, {}) outside the field {:?}",
                world.time_s(),
                p.x_m,
                p.y_m,
                f
            );
        }
    }
    Ok(())
}

fn check_trial_metrics(
    arena: &Arena,
    kind: usize,
    env: u64,
    ctl: u64,
) -> Result<(), TestCaseError> {
    let robot = robot();
    let mut controller: Box<dyn Controller> = match kind {
        0 => Box::new(PMoth::default()),
        1 => Box::new(Casting::default()),
        _ => Box::new(RandomWalk::default()),
    };
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: robot.params.displacement_scale,
        record_trajectory: false,
    };
    let seeds = TrialSeeds {
        environment: env,
        controller: ctl,
    };
    let Ok(r) = run_trial(arena, &robot, controller.as_mut(), seeds, &options) else {
        return Ok(()); // the footprint overlaps a generated obstacle (a typed refusal)
    };
    prop_assert!(
        r.outcome != Outcome::NumericalError,
        "{:?}",
        r.numerical_error
    );
    for (name, v) in [
        ("end_time_s", r.end_time_s),
        ("path_length_m", r.path_length_m),
        ("sinuosity", r.sinuosity),
        ("final_distance_m", r.final_distance_m),
        ("end.x_m", r.end.x_m),
        ("end.y_m", r.end.y_m),
        ("end.heading_rad", r.end.heading_rad),
    ] {
        prop_assert!(v.is_finite(), "{name} = {v}");
    }
    prop_assert!(r.path_length_m >= 0.0 && r.final_distance_m >= 0.0 && r.sinuosity >= 0.0);
    prop_assert!(r.end_time_s <= arena.time_limit_s + 1e-9);
    if let Some(t) = r.time_to_source_s {
        prop_assert!(t.is_finite() && t >= 0.0 && t <= r.end_time_s + 1e-9);
        prop_assert_eq!(r.outcome, Outcome::Success);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    #[ignore = "heavier: 256 cases of 20 s of plume"]
    fn no_filament_centre_is_ever_inside_an_obstacle_many(
        obstacles in prop::collection::vec(obstacle(), 1..8),
        walls in any::<bool>(),
        speed in 0.05..2.0f64,
        dir in -0.8..0.8f64,
        seed in any::<u64>(),
    ) {
        let Some(arena) = arena_with(obstacles, walls, speed, dir) else {
            return Ok(());
        };
        check_no_filament_in_obstacles(&arena, seed, 4000)?;
    }

    #[test]
    #[ignore = "heavier: 256 cases of 24 s of driving"]
    fn the_robot_never_leaves_a_walled_arena_many(
        commands in prop::collection::vec((-10.0..10.0f64, -10.0..10.0f64, -50.0..50.0f64), 1..24),
        heading in -3.2..3.2f64,
        obstacles in prop::collection::vec(obstacle(), 0..5),
    ) {
        let Some(mut arena) = arena_with(obstacles, true, 0.85, 0.0) else {
            return Ok(());
        };
        arena.starts[0].heading_rad = heading;
        check_robot_stays_inside(&arena, &commands, 200)?;
    }

    #[test]
    #[ignore = "heavier: 256 full 300 s trials"]
    fn every_metric_of_a_trial_is_finite_many(
        kind in 0usize..3,
        env_seed in any::<u64>(),
        ctl_seed in any::<u64>(),
        heading in -3.2..3.2f64,
        obstacles in prop::collection::vec(obstacle(), 0..5),
        walls in any::<bool>(),
    ) {
        let Some(mut arena) = arena_with(obstacles, walls, 0.85, 0.0) else {
            return Ok(());
        };
        arena.starts[0].heading_rad = heading;
        check_trial_metrics(&arena, kind, env_seed, ctl_seed)?;
    }
}

/// The case the property found (proptest shrank it to two overlapping boxes at 0.1 m/s): a
/// filament pushed out of the second box landed in the first, which had been checked already.
#[test]
fn issue_8_overlapping_boxes_keep_filaments_out() {
    let obstacles = vec![
        Obstacle::Box {
            x_m: 0.2920945450069614,
            y_m: 0.42919184232952756,
            size_x_m: 0.278983591570202,
            size_y_m: 0.16576081035756665,
            angle_rad: -0.6741868597888927,
        },
        Obstacle::Box {
            x_m: 0.4168667894583418,
            y_m: 0.15876239920513047,
            size_x_m: 0.27744601153734305,
            size_y_m: 0.28717675328039094,
            angle_rad: 0.0,
        },
    ];
    let arena = arena_with(obstacles, false, 0.1, 0.0).unwrap();
    check_no_filament_in_obstacles(&arena, 4348040345366144794, 800).unwrap();
}
