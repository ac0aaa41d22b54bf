//! Issue 19: Mecanum URDFs published by other projects (tests/fixtures/foreign-robots/, with
//! their licences) load with a TOML beside them, calibrate, drive as Mecanum robots (a strafe
//! moves sideways) and run a GP trial in robot-open to an outcome.
use std::path::PathBuf;

use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::motion::{BodyVelocity, Pose2};
use cpt_arena::robot::Robot;
use cpt_arena::world::{calibrate, drive, free_floor};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn urdf(name: &str) -> PathBuf {
    root()
        .join("tests/fixtures/foreign-robots")
        .join(name)
        .join(format!("{name}.urdf"))
}

/// Loads, calibrates, strafes and runs one GP trial; `mass_kg` is the sum of the URDF's
/// inertial masses, `wheel_radius_m` its wheel cylinders' radius.
fn check(name: &str, mass_kg: f64, wheel_radius_m: f64) {
    let robot = Robot::load(urdf(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let g = &robot.geometry;
    assert!(
        (g.mass_kg - mass_kg).abs() < 1e-6 * mass_kg,
        "{name}: mass {} kg, the URDF's inertials sum to {mass_kg} kg",
        g.mass_kg
    );
    for w in &g.wheels {
        assert!(
            (w.radius_m - wheel_radius_m).abs() < 1e-9,
            "{name}: wheel {} radius {}",
            w.joint,
            w.radius_m
        );
    }

    // Calibration: a dead band below the stated 30 counts' neighbourhood, and full PWM reaches
    // most of the rim speed the TOML states (0.45 m/s), slip taken.
    let cal = calibrate(&robot);
    let dead = cal.deadband_pwm.expect("the robot moves at full PWM");
    assert!((20..=60).contains(&dead), "{name}: dead band {dead}");
    assert!(
        (0.35..0.47).contains(&cal.max_forward_speed_mps),
        "{name}: {} m/s at full PWM",
        cal.max_forward_speed_mps
    );

    // A strafe to the left moves the chassis left, not forward, without turning.
    let floor = free_floor(20.0, 0.005);
    let origin = Pose2 {
        x_m: 0.0,
        y_m: 0.0,
        heading_rad: 0.0,
    };
    let rep = drive(
        &floor,
        &robot,
        origin,
        BodyVelocity::new(0.0, 0.15, 0.0),
        3.0,
    )
    .unwrap();
    let [dx, dy] = rep.achieved_displacement_m;
    assert!(dy > 0.3, "{name}: strafed only {dy} m sideways in 3 s");
    assert!(
        dx.abs() < 0.05 * dy,
        "{name}: drifted {dx} m forward while strafing {dy} m"
    );
    assert!(
        rep.heading_drift_rad.abs() < 0.05,
        "{name}: turned {}",
        rep.heading_drift_rad
    );

    // One GP trial in robot-open ends with an outcome.
    let setup = Setup::builder(&root().join("arenas/robot-open.toml"))
        .robot(&urdf(name))
        .controller(ControllerKind::Gp)
        .model(Some(&root().join("robots/moth-gp.json")))
        .build()
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let run = setup.run(1, 0, false).unwrap();
    let r = &run.result;
    eprintln!("{name}: {:?} after {:.1} s", r.outcome, r.end_time_s);
    assert!(
        r.end_time_s > 0.0 && r.end_time_s <= 300.0 + 1e-9,
        "{}",
        r.end_time_s
    );
    assert!(r.path_length_m > 0.0, "{name}: the robot never moved");
}

#[test]
fn clearpath_dingo_o_loads_calibrates_strafes_and_runs_a_gp_trial() {
    // chassis 14 kg + four 0.4 kg wheels + the IMU's 1 g; wheels 0.050 m.
    check("dingo-o", 14.0 + 4.0 * 0.4 + 0.001, 0.050);
}

#[test]
fn clearpath_ridgeback_loads_calibrates_strafes_and_runs_a_gp_trial() {
    // chassis 165.304 kg + two rockers 10.267 kg + four 2.3 kg wheels + the IMU's 1 g; wheels
    // 0.0759 m, mounted on the rockers (one of them a revolute joint: passive suspension).
    check(
        "ridgeback",
        165.304 + 2.0 * 10.267 + 4.0 * 2.3 + 0.001,
        0.0759,
    );
}
