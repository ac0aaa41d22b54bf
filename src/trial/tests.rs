use std::path::Path;

use rand_chacha::ChaCha8Rng;

use super::*;
use crate::controller::{Motion, Observation, PMoth};
use crate::robot::BodyVelocity;

fn arena(name: &str) -> Arena {
    Arena::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("arenas/{name}.toml"))).unwrap()
}

fn robot() -> Robot {
    Robot::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/mecanum.urdf")).unwrap()
}

/// Drives one fixed wind-frame direction: upwind (+1) or downwind (-1), at `speed`.
struct Straight {
    sign: f64,
    speed: f64,
    setup: Option<ControllerSetup>,
}

impl Controller for Straight {
    fn name(&self) -> &str {
        "straight"
    }
    fn reset(&mut self, setup: &ControllerSetup, _rng: ChaCha8Rng) {
        self.setup = Some(setup.clone());
    }
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        let a = self.setup.as_ref().unwrap().upwind_body_rad;
        let v = self.sign * self.speed;
        Motion::new(BodyVelocity::new(v * a.cos(), v * a.sin(), 0.0), "straight")
    }
}

fn options() -> TrialOptions {
    TrialOptions {
        start_index: 0,
        displacement_scale: 20.0,
        record_trajectory: true,
    }
}

const SEEDS: TrialSeeds = TrialSeeds {
    environment: 11,
    controller: 12,
};

#[test]
fn straight_upwind_reaches_the_source() {
    let a = arena("robot-open");
    let mut c = Straight {
        sign: 1.0,
        speed: 0.2,
        setup: None,
    };
    let r = run_trial(&a, &robot(), &mut c, SEEDS, &options()).unwrap();
    assert_eq!(r.outcome, Outcome::Success);
    // 1.25 m at 0.2 m/s, plus the motors' 80 ms lag and the first tick's wait.
    let t = r.time_to_source_s.unwrap();
    assert!((t - 1.25 / 0.2).abs() < 0.3, "{t}");
    // Straight to the success circle: a sinuosity of one [paper eq. 5.1].
    assert!((r.sinuosity - 1.0).abs() < 0.02, "{}", r.sinuosity);
    assert!(r.final_distance_m <= 0.25);
    assert!(!r.trajectory.is_empty());
}

#[test]
fn leaving_an_open_field_fails_at_that_moment() {
    let a = arena("robot-open");
    let mut c = Straight {
        sign: -1.0,
        speed: 0.2,
        setup: None,
    };
    let r = run_trial(&a, &robot(), &mut c, SEEDS, &options()).unwrap();
    assert_eq!(r.outcome, Outcome::LeftField);
    assert!(
        (r.end.x_m - a.field.x_max_m).abs() < 0.2 * a.steps.physics_s + 1e-9,
        "{:?}",
        r.end
    );
    assert!((r.end_time_s - 0.15 / 0.2).abs() < 0.2, "{}", r.end_time_s);
}

#[test]
fn a_trial_never_runs_past_its_time_limit() {
    let mut a = arena("robot-open");
    a.time_limit_s = 7.0;
    let mut c = Straight {
        sign: 1.0,
        speed: 0.0,
        setup: None,
    };
    let r = run_trial(&a, &robot(), &mut c, SEEDS, &options()).unwrap();
    assert_eq!(r.outcome, Outcome::Timeout);
    assert!((r.end_time_s - 7.0).abs() < 1e-9, "{}", r.end_time_s);
    let last = r.trajectory.last().unwrap();
    assert!(last.t_s <= 7.0 + 1e-9);
    assert_eq!(r.trajectory.len(), 70);
}

#[test]
fn the_sensor_sees_the_plume_at_the_start() {
    let a = arena("robot-open");
    let mut c = Straight {
        sign: 1.0,
        speed: 0.0,
        setup: None,
    };
    let mut a_short = a.clone();
    a_short.time_limit_s = 20.0;
    let r = run_trial(&a_short, &robot(), &mut c, SEEDS, &options()).unwrap();
    let clean = robot().params.sensor.clean_air_volts();
    let max = r.trajectory.iter().map(|t| t.volts).fold(0.0, f64::max);
    assert!(max > clean + 0.03, "max {max} V, clean air {clean} V");
}

#[test]
fn same_seeds_same_result_and_environment_is_shared() {
    let a = arena("robot-obstacle");
    let run = |seeds| {
        let mut c = PMoth::default();
        let mut a = a.clone();
        a.time_limit_s = 30.0;
        run_trial(&a, &robot(), &mut c, seeds, &options()).unwrap()
    };
    let one = run(SEEDS);
    let two = run(SEEDS);
    assert_eq!(one, two);
    assert_eq!(one.trajectory, two.trajectory);
    let other = run(TrialSeeds {
        environment: 11,
        controller: 99,
    });
    // P-Moth draws nothing from its stream: same environment, same trial.
    assert_eq!(one.trajectory, other.trajectory);
    let elsewhere = run(TrialSeeds {
        environment: 12,
        controller: 12,
    });
    assert_ne!(one.trajectory, elsewhere.trajectory);
}

#[test]
fn bad_scale_and_start_are_refused() {
    let a = arena("robot-open");
    let mut c = PMoth::default();
    for scale in [0.0, -1.0, f64::NAN] {
        let o = TrialOptions {
            displacement_scale: scale,
            ..options()
        };
        assert!(matches!(
            run_trial(&a, &robot(), &mut c, SEEDS, &o),
            Err(TrialError::BadScale(_))
        ));
    }
    let o = TrialOptions {
        start_index: 3,
        ..options()
    };
    assert!(matches!(
        run_trial(&a, &robot(), &mut c, SEEDS, &o),
        Err(TrialError::NoSuchStart { .. })
    ));
}

/// The per-step checks, reached past validation (as an internal bug would reach them).
fn unchecked(edit: impl FnOnce(&mut Arena, &mut Robot)) -> TrialResult {
    let mut arena = arena("robot-open");
    let mut robot = robot();
    edit(&mut arena, &mut robot);
    let mut controller = PMoth::default();
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: robot.params.displacement_scale,
        record_trajectory: false,
    };
    let seeds = TrialSeeds {
        environment: 1,
        controller: 2,
    };
    run_validated(&arena, &robot, &mut controller, seeds, &options, &mut []).unwrap()
}

#[test]
fn a_nan_plume_and_a_nan_sensor_are_each_named() {
    let plume = unchecked(|a, _| a.plume.amount_ppm_m3 = f64::NAN);
    assert_eq!(plume.outcome, Outcome::NumericalError);
    assert_eq!(plume.numerical_error.unwrap().module, "plume");

    let sensor = unchecked(|_, r| r.params.sensor.vcc_v = f64::NAN);
    assert_eq!(sensor.outcome, Outcome::NumericalError);
    assert_eq!(sensor.numerical_error.unwrap().module, "sensor");
}

/// Drives straight forward for `secs` seconds and returns the result (trajectory recorded).
fn forward_with_spread(spread: f64, environment: u64) -> TrialResult {
    let mut arena = arena("robot-open");
    arena.time_limit_s = 4.0;
    let mut robot = robot();
    robot.params.motor.wheel_spread = spread;
    let mut controller = Straight {
        sign: 1.0,
        speed: 0.1,
        setup: None,
    };
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: 1.0,
        record_trajectory: true,
    };
    let seeds = TrialSeeds {
        environment,
        controller: 2,
    };
    run_trial(&arena, &robot, &mut controller, seeds, &options).unwrap()
}

#[test]
fn identical_wheels_hold_the_heading_and_a_wheel_spread_turns_the_robot() {
    let nominal = forward_with_spread(0.0, 1);
    assert_eq!(nominal.wheel_factors, None);
    let turn = |r: &TrialResult| {
        let d = r.end.heading_rad - r.start.heading_rad;
        d.sin().atan2(d.cos()).abs()
    };
    assert!(turn(&nominal) < 1e-5, "{:?}", nominal.end);
    // With a 10 % spread the feedforward loop's straight line turns: the wheels differ and
    // nothing corrects the heading.
    let mut turned = Vec::new();
    for seed in 1..=5 {
        let r = forward_with_spread(0.1, seed);
        let f = r.wheel_factors.expect("a spread draws factors");
        assert_eq!(Some(f), forward_with_spread(0.1, seed).wheel_factors);
        assert_eq!(f, wheel_factors(0.1, seed));
        assert!(f.iter().all(|x| (0.7..=1.3).contains(x)), "{f:?}");
        turned.push(turn(&r));
    }
    assert!(
        turned.iter().any(|&t| t > 0.05),
        "heading changes over 4 s: {turned:?}"
    );
    assert_ne!(wheel_factors(0.1, 1), wheel_factors(0.1, 2));
    assert_eq!(wheel_factors(0.0, 1), [1.0; 4]);
}

#[test]
fn the_result_reports_the_start_pose_as_given_not_as_rapier_rounds_it() {
    let a = arena("robot-open");
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: 20.0,
        record_trajectory: false,
    };
    let seeds = TrialSeeds {
        environment: 1,
        controller: 2,
    };
    let r = run_trial(&a, &robot(), &mut PMoth::default(), seeds, &options).unwrap();
    assert_eq!(r.start, a.starts[0]);
}

#[test]
fn the_shipped_displacement_scale_is_derived_from_moth_and_robot_speeds() {
    let robot = robot();
    // 45-degree rollers: the worst direction gets rim / sqrt(2)
    let rim = robot.max_forward_speed_mps();
    assert!((robot.max_omnidirectional_speed_mps() - rim / 2f64.sqrt()).abs() < 1e-12);
    // the paper's 0.4 s control period
    let derived = derived_displacement_scale(&robot, 0.4);
    assert!(
        (robot.params.displacement_scale - derived).abs() < 0.05,
        "shipped {} against derived {derived:.3}: update robots/mecanum.toml",
        robot.params.displacement_scale
    );
    // at that scale the moth's top walking speed is the robot's speed in every direction
    let body =
        crate::controller::MOTH_TOP_SPEED_MPS * derived * crate::controller::MOTH_WINDOW_S / 0.4;
    assert!((body - robot.max_omnidirectional_speed_mps()).abs() < 1e-12);
}
