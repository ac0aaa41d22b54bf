use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

fn setup(upwind_body_rad: f64) -> ControllerSetup {
    ControllerSetup {
        control_period_s: 0.4,
        sensor_period_s: 0.1,
        upwind_body_rad,
        displacement_scale: 20.0,
        pace: Pace::PerControlPeriod,
    }
}

#[test]
fn speed_factor_maps_the_moth_window_to_the_control_period() {
    // 20 x 0.2 s / 0.4 s: a moth at 11 mm/s becomes a robot at 0.11 m/s.
    assert!((setup(0.0).speed_factor() - 10.0).abs() < 1e-12);
}

#[test]
fn wind_to_body_for_a_robot_facing_upwind() {
    // Facing upwind: upwind is the body's +x, downwind its -x.
    let s = setup(0.0);
    let v = s.wind_to_body([-1.0, 0.0]);
    assert!((v[0] - 1.0).abs() < 1e-12 && v[1].abs() < 1e-12);
    // Upwind to the robot's left, so downwind to its right: "left of downwind" is body +x.
    let s = setup(std::f64::consts::FRAC_PI_2);
    let v = s.wind_to_body([0.0, 1.0]);
    assert!((v[0] - 1.0).abs() < 1e-12 && v[1].abs() < 1e-12, "{v:?}");
}

#[test]
fn pmoth_machine_surges_zigzags_then_loops() {
    let mut m = PMothMachine::new(PMothParams::default());
    m.hit(Some(1.0));
    let dt = 0.01;
    let mut t = 0.0;
    let mut turned = 0.0;
    let mut surged = 0.0;
    let mut turn_signs = Vec::new();
    while t < 0.5 + 1.2 + 1.9 + 2.1 - 1e-9 {
        let (v, w) = m.advance(dt);
        surged += v * dt;
        if v == 0.0 {
            turned += w * dt;
            if turn_signs.last() != Some(&w.signum()) {
                turn_signs.push(w.signum());
            }
        }
        t += dt;
    }
    assert!((surged - 0.5 * 0.026).abs() < 1e-9, "{surged}");
    // Right (away from a left hit), left, right: -1.2 + 1.9 - 2.1 rad.
    assert_eq!(turn_signs, vec![-1.0, 1.0, -1.0]);
    assert!((turned - (-1.2 + 1.9 - 2.1)).abs() < 0.02, "{turned}");
    assert_eq!(m.phase(), PMothPhase::Loop);
}

#[test]
fn pmoth_robot_surges_on_a_hit() {
    let mut c = PMoth::default();
    c.reset(&setup(0.0), ChaCha8Rng::seed_from_u64(1));
    let m = c.tick(&Observation {
        t_s: 0.4,
        samples_v: &[0.1, 0.2, 0.9, 1.0],
    });
    assert_eq!(m.state, "surge");
    // Surge 0.026 m/s x speed factor 10, for the whole first period.
    assert!((m.velocity.vx_mps - 0.26).abs() < 1e-9, "{:?}", m.velocity);
    let m = c.tick(&Observation {
        t_s: 0.8,
        samples_v: &[1.0, 1.0, 1.0, 1.0],
    });
    // A plateau is no new edge: 0.1 s of surge left in this period.
    assert!(
        (m.velocity.vx_mps - 0.26 / 4.0).abs() < 1e-9,
        "{:?}",
        m.velocity
    );
}

#[test]
fn casting_goes_upwind_at_beta_in_the_plume() {
    let mut c = Casting::default();
    c.reset(&setup(0.0), ChaCha8Rng::seed_from_u64(1));
    let m = c.tick(&Observation {
        t_s: 0.4,
        samples_v: &[0.1, 0.1, 0.1, 0.1],
    });
    assert_eq!(m.state, "search");
    assert!(
        m.velocity.vx_mps.abs() < 1e-12,
        "crosswind search: {:?}",
        m.velocity
    );
    let m = c.tick(&Observation {
        t_s: 0.8,
        samples_v: &[0.1, 0.2, 0.2, 0.2],
    });
    assert_eq!(m.state, "upwind");
    let angle = m.velocity.vy_mps.atan2(m.velocity.vx_mps).abs();
    assert!((angle - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
    // Lost: d_lost = 12 mm x 20 = 0.24 m at 0.26 m/s, so the third clean tick turns crosswind.
    let mut states = Vec::new();
    for k in 0..4 {
        states.push(
            c.tick(&Observation {
                t_s: 1.2 + 0.4 * k as f64,
                samples_v: &[0.2; 4],
            })
            .state,
        );
    }
    assert_eq!(states, vec!["upwind", "upwind", "cross", "cross"]);
}

#[test]
fn random_walk_is_a_pure_function_of_its_stream() {
    let run = |seed| {
        let mut c = RandomWalk::default();
        c.reset(&setup(0.0), ChaCha8Rng::seed_from_u64(seed));
        (0..5)
            .map(|_| {
                c.tick(&Observation {
                    t_s: 0.0,
                    samples_v: &[],
                })
                .velocity
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    let v = run(7)[0];
    assert!((v.vx_mps.hypot(v.vy_mps) - 0.11).abs() < 1e-12);
}

#[test]
fn a_repeated_gp_input_reuses_its_prediction_and_draws_the_same_as_the_model() {
    let model = std::sync::Arc::new(
        crate::gp::GpModel::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/moth-gp.json"),
        )
        .unwrap(),
    );
    let mut c = GpController::new(model.clone());
    let rng = ChaCha8Rng::seed_from_u64(5);
    c.reset(&setup(0.0), rng.clone());
    // Clean air at every sample: the same four inputs at every tick after the first.
    let clean = [0.1220703125; 4];
    let mut motions = Vec::new();
    for k in 0..4 {
        motions.push(c.tick(&Observation {
            t_s: 0.4 * k as f64,
            samples_v: &clean,
        }));
    }
    assert_eq!(c.cache_hits(), (3, 4));
    // The same draws as the model's own sampling on the same stream, bit for bit.
    let mut r = rng;
    let s = setup(0.0);
    for m in &motions {
        let d = model.sample(&clean, &mut r).unwrap();
        let k = s.displacement_scale / s.execution_s();
        let v = s.wind_to_body([d[0] * k, d[1] * k]);
        assert_eq!((m.velocity.vx_mps, m.velocity.vy_mps), (v[0], v[1]));
    }
}

/// The first zigzag turn of the one-sensor P-Moth after a hit, for the controller's stream
/// `seed`: +1 left, -1 right.
fn pmoth_first_turn(seed: u64) -> f64 {
    let mut p = PMoth::default();
    p.reset(&setup(0.0), ChaCha8Rng::seed_from_u64(seed));
    // clean air, then a puff: one rising edge
    let quiet = [0.12; 4];
    let puff = [0.12, 0.3, 0.5, 0.6];
    p.tick(&Observation {
        t_s: 0.4,
        samples_v: &quiet,
    });
    p.tick(&Observation {
        t_s: 0.8,
        samples_v: &puff,
    });
    // through the surge (0.5 s) into the first pivot turn
    for k in 0..3 {
        let m = p.tick(&Observation {
            t_s: 1.2 + 0.4 * k as f64,
            samples_v: &[0.6; 4],
        });
        if m.state == "zigzag" && m.velocity.wz_radps != 0.0 {
            return m.velocity.wz_radps.signum();
        }
    }
    panic!("no zigzag turn after a hit");
}

/// With one sensor a hit has no side: P-Moth's first turn is drawn per trial from its own
/// stream, so it turns either way across trials (not always the same way), and the same
/// stream gives the same turn.
#[test]
fn one_sensor_pmoth_turns_first_to_either_side_across_trials() {
    let turns: Vec<f64> = (0..40).map(pmoth_first_turn).collect();
    let left = turns.iter().filter(|&&t| t > 0.0).count();
    assert!((8..=32).contains(&left), "{left} of 40 first turns left");
    assert_eq!(turns, (0..40).map(pmoth_first_turn).collect::<Vec<_>>());
}

/// Casting's first search leg goes to either side across trials.
#[test]
fn casting_searches_first_to_either_side_across_trials() {
    let first_side = |seed: u64| {
        let mut c = Casting::default();
        c.reset(&setup(0.0), ChaCha8Rng::seed_from_u64(seed));
        let m = c.tick(&Observation {
            t_s: 0.4,
            samples_v: &[0.12; 4],
        });
        m.velocity.vy_mps.signum()
    };
    let left = (0..40).filter(|&s| first_side(s) > 0.0).count();
    assert!((8..=32).contains(&left), "{left} of 40 first legs left");
}
