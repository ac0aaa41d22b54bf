//! Non-finite state: a controller that returns NaN stops its trial with `numerical_error`, the
//! step and the module named, and the batch's `summary.json` counts it apart from successes and
//! failures (issue 8). Also: an absurd but finite command does not turn into a silent success.
use std::path::Path;
use std::sync::atomic::AtomicBool;

use cpt_arena::controller::{Controller, ControllerSetup, Motion, Observation};
use cpt_arena::experiment::Setup;
use cpt_arena::experiment::batch::{
    BatchOptions, Experiment, Shard, Summary, read_rows, run_batch,
};
use cpt_arena::robot::BodyVelocity;
use cpt_arena::trial::Outcome;
use rand::RngExt as _;
use rand_chacha::ChaCha8Rng;

/// Drives upwind, then from tick `bad_tick` on returns `velocity` (NaN, or absurd); with
/// `only_some` it goes bad only in about half the trials (chosen from its seeded stream).
struct Faulty {
    tick: u32,
    bad_tick: u32,
    bad: bool,
    only_some: bool,
    velocity: BodyVelocity,
}

impl Controller for Faulty {
    fn name(&self) -> &str {
        "faulty"
    }
    fn reset(&mut self, _setup: &ControllerSetup, mut rng: ChaCha8Rng) {
        self.tick = 0;
        self.bad = !self.only_some || rng.random_bool(0.5);
    }
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        self.tick += 1;
        if self.bad && self.tick >= self.bad_tick {
            Motion::new(self.velocity, "faulty")
        } else {
            Motion::new(
                BodyVelocity {
                    vx_mps: 0.05,
                    vy_mps: 0.0,
                    wz_radps: 0.0,
                },
                "upwind",
            )
        }
    }
}

fn setup(only_some: bool, velocity: BodyVelocity) -> Setup {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    Setup::builder(&root.join("arenas/robot-open.toml"))
        .robot(&root.join("robots/mecanum.toml"))
        .custom("faulty", move || {
            Box::new(Faulty {
                tick: 0,
                bad_tick: 3,
                bad: true,
                only_some,
                velocity,
            })
        })
        .build()
        .unwrap()
}

fn batch(setup: &Setup, trials: u64, dir: &Path) -> Summary {
    let exp = Experiment::new(setup.inputs.clone(), 7, trials, Shard::WHOLE);
    let opts = BatchOptions {
        jobs: 2,
        resume: false,
        record: false,
    };
    run_batch(setup, &exp, dir, &opts, &mut (), &AtomicBool::new(false)).unwrap()
}

const NAN: BodyVelocity = BodyVelocity {
    vx_mps: f64::NAN,
    vy_mps: 0.0,
    wz_radps: 0.0,
};

#[test]
fn a_nan_controller_gives_numerical_error_with_step_and_module_in_summary_and_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let s = batch(&setup(false, NAN), 4, tmp.path());
    assert_eq!(
        s.outcomes.get("numerical_error"),
        Some(&4),
        "{:?}",
        s.outcomes
    );
    assert_eq!(s.successes, 0);
    assert_eq!(s.n, 0, "numerical errors are not trials of the strategy");
    assert!(s.time_to_source_s.is_none());
    assert!(
        s.sinuosity_mean.is_none(),
        "truncated paths are not averaged"
    );

    // summary.json on disk says the same.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["outcomes"]["numerical_error"], 4);
    assert_eq!(json["successes"], 0);

    // Every row names the step (the third tick: 2 control periods of 80 physics steps) and the
    // module, and its metrics are finite.
    let rows = read_rows(&tmp.path().join("trials.jsonl"), false).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        assert_eq!(r.outcome, Outcome::NumericalError);
        let e = r.numerical_error.as_ref().expect("the error is described");
        assert_eq!(e.module, "controller");
        assert!(e.step > 0 && (e.t_s - 0.8).abs() < 1e-6, "{e:?}");
        assert!(r.path_length_m.is_finite() && r.final_distance_m.is_finite());
        assert!(r.end_time_s.is_finite());
    }
    let text = std::fs::read_to_string(tmp.path().join("trials.jsonl")).unwrap();
    assert!(text.contains(r#""outcome":"numerical_error""#), "{text}");
    assert!(!text.contains("NaN"), "{text}");
}

#[test]
fn numerical_errors_are_counted_apart_from_successes_and_failures() {
    let tmp = tempfile::tempdir().unwrap();
    let s = batch(&setup(true, NAN), 12, tmp.path());
    let errors = s.outcomes.get("numerical_error").copied().unwrap_or(0);
    assert!(errors > 0 && errors < 12, "{:?}", s.outcomes);
    let total: u64 = s.outcomes.values().sum();
    assert_eq!(total, 12);
    assert_eq!(s.n, 12 - errors);
    assert!(s.successes <= s.n);
    if s.n > 0 {
        assert!((s.rate - s.successes as f64 / s.n as f64).abs() < 1e-12);
    }
}

#[test]
fn an_absurd_finite_command_is_either_finite_or_reported() {
    // 1e300 m/s: the feedforward saturates the PWM; whatever happens, no NaN reaches the rows.
    let huge = BodyVelocity {
        vx_mps: 1e300,
        vy_mps: -1e300,
        wz_radps: 1e300,
    };
    let tmp = tempfile::tempdir().unwrap();
    batch(&setup(false, huge), 2, tmp.path());
    for r in read_rows(&tmp.path().join("trials.jsonl"), false).unwrap() {
        if r.outcome == Outcome::NumericalError {
            assert!(r.numerical_error.is_some());
        } else {
            assert!(
                r.path_length_m.is_finite() && r.final_distance_m.is_finite(),
                "{r:?}"
            );
            assert!(r.sinuosity.is_none_or(f64::is_finite));
        }
    }
}

#[test]
fn a_nan_set_in_code_is_refused_with_its_field_named_before_the_trial_runs() {
    use cpt_arena::trial::{TrialError, TrialOptions, TrialSeeds, run_trial};
    let base = setup(false, BodyVelocity::new(0.0, 0.0, 0.0));
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: 20.0,
        record_trajectory: false,
    };
    let seeds = TrialSeeds {
        environment: 1,
        controller: 2,
    };
    let mut controller = base.make_controller();
    // Geometry, parameters and arena each set to NaN in code.
    let mut mass = base.robot().unwrap().clone();
    mass.geometry.mass_kg = f64::NAN;
    let mut wheel = base.robot().unwrap().clone();
    wheel.geometry.wheels[2].radius_m = f64::NAN;
    let mut tau = base.robot().unwrap().clone();
    tau.params.motor.tau_s = f64::NAN;
    for (robot, field) in [
        (&mass, "mass_kg"),
        (&wheel, "wheel radius"),
        (&tau, "motor.tau_s"),
    ] {
        let e = run_trial(&base.arena, robot, controller.as_mut(), seeds, &options).unwrap_err();
        assert!(matches!(e, TrialError::Robot(_)), "{e:?}");
        assert!(e.to_string().contains(field), "`{field}` not in: {e}");
    }
    let mut arena = base.arena.clone().into_inner();
    arena.wind.speed_mps = f64::NAN;
    let e = run_trial(
        &arena,
        base.robot().unwrap(),
        controller.as_mut(),
        seeds,
        &options,
    )
    .unwrap_err();
    assert!(matches!(e, TrialError::Arena(_)), "{e:?}");
    assert!(e.to_string().contains("speed_mps"), "{e}");
    // The untouched inputs still run.
    assert!(
        run_trial(
            &base.arena,
            base.robot().unwrap(),
            controller.as_mut(),
            seeds,
            &options
        )
        .is_ok()
    );
}
