//! Physical checks of the synthetic plume (MODELS.md sections 3 and 4).
//! Slow statistical versions: `cargo test --release --test plume_physics -- --ignored`.
use cpt_arena::arena::{Arena, Obstacle};
use cpt_arena::plume::{Plume, WindField};
use cpt_arena::sensor::{EdgeDetector, Mics5524, Mics5524Params, SampleClock};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn arena(name: &str) -> Arena {
    Arena::load(format!("{}/arenas/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Time-averaged concentration (ppm) at `points` over `duration_s`.
fn mean_ppm(arena: &Arena, seed: u64, duration_s: f64, points: &[(f64, f64)]) -> Vec<f64> {
    let mut p = Plume::from_seed(arena, seed);
    let dt = arena.steps.plume_s;
    let n = (duration_s / dt).round() as usize;
    let mut sum = vec![0.0; points.len()];
    for _ in 0..n {
        p.step(dt);
        for (s, &(x, y)) in sum.iter_mut().zip(points) {
            *s += p.concentration_ppm(x, y);
        }
    }
    sum.iter().map(|s| s / n as f64).collect()
}

/// Concentration-weighted arrival time of the first pulse at (d, 0), minus the middle of its
/// release, against d / U.
fn arrival_ratio(a: &Arena, d: f64) -> f64 {
    let u = a.wind.speed_mps;
    let mut p = Plume::from_seed(a, 7);
    let dt = a.steps.plume_s;
    let window_s = d / u + 0.6; // the next pulse arrives 1 s after the first
    let (mut m0, mut m1) = (0.0, 0.0);
    while p.time_s() < window_s {
        p.step(dt);
        let c = p.concentration_ppm(a.source.x_m + d, a.source.y_m);
        m0 += c;
        m1 += c * p.time_s();
    }
    assert!(m0 > 0.0, "nothing reached {d} m downwind");
    let release_mid = a.emission.phase_s + 0.5 * a.emission.open_s;
    (m1 / m0 - release_mid) / (d / u)
}

#[test]
fn first_pulse_arrives_after_distance_over_speed() {
    for (name, d) in [
        ("robot-open", 1.0),
        ("robot-open", 1.5),
        ("tunnel-open", 0.4),
    ] {
        let r = arrival_ratio(&arena(name), d);
        assert!(
            (r - 1.0).abs() < 0.2,
            "{name}, d = {d} m: arrival / (d/U) = {r:.3}"
        );
    }
}

#[test]
fn mean_concentration_falls_downwind_and_off_axis() {
    let a = arena("robot-open");
    let pts = [(0.3, 0.0), (0.8, 0.0), (1.4, 0.0), (0.8, 0.3), (0.8, -0.3)];
    let m = mean_ppm(&a, 3, 60.0, &pts);
    assert!(m[0] > m[1] && m[1] > m[2], "downwind: {m:?}");
    assert!(m[3] < 0.1 * m[1] && m[4] < 0.1 * m[1], "off axis: {m:?}");
}

#[test]
fn released_amount_is_conserved_until_filaments_leave() {
    for name in ["robot-open", "tunnel-open", "robot-obstacle"] {
        let a = arena(name);
        let mut p = Plume::from_seed(&a, 11);
        let dt = a.steps.plume_s;
        // 0.6 s: nothing has reached an edge yet, three quarters of the first pulse is out.
        while p.time_s() < 0.6 - 1e-9 {
            p.step(dt);
        }
        let c = p.counts();
        assert_eq!(c.left + c.faded, 0, "{name}");
        assert_eq!(c.released as usize, p.live_filaments(), "{name}");
        // The concentration field holds the amount: its plane integral (at the filaments'
        // height) is sum Q / (sqrt(2 pi) R_i) when nothing has been lost or duplicated.
        let f = p.filaments();
        let expect: f64 = f
            .r2_m2
            .iter()
            .map(|r2| p.amount_per_filament() / ((2.0 * std::f64::consts::PI).sqrt() * r2.sqrt()))
            .sum();
        let h = 0.001;
        let (xs, ys) = (a.source.x_m - 0.3, a.source.y_m - 0.3);
        let mut sum = 0.0;
        for i in 0..1200 {
            for j in 0..600 {
                sum += p.concentration_ppm(xs + i as f64 * h, ys + j as f64 * h) * h * h;
            }
        }
        assert!(
            (sum / expect - 1.0).abs() < 0.01,
            "{name}: {sum} vs {expect}"
        );
        // Later, every released filament is live, has left, or has faded.
        while p.time_s() < 20.0 {
            p.step(dt);
        }
        let c = p.counts();
        assert!(c.left > 0, "{name}");
        assert_eq!(
            c.released,
            p.live_filaments() as u64 + c.left + c.faded,
            "{name}"
        );
    }
}

#[test]
fn no_filament_centre_is_ever_inside_an_obstacle() {
    let mut boxed = arena("robot-open");
    boxed.obstacles = vec![
        Obstacle::Box {
            x_m: 0.4,
            y_m: 0.0,
            size_x_m: 0.08,
            size_y_m: 0.2,
            angle_rad: 0.5,
        },
        Obstacle::Circle {
            x_m: 0.9,
            y_m: 0.03,
            radius_m: 0.06,
        },
    ];
    boxed.validate().unwrap();
    for a in [arena("robot-obstacle"), arena("tunnel-obstacle"), boxed] {
        let mut p = Plume::from_seed(&a, 5);
        let dt = a.steps.plume_s;
        let mut touched = 0usize;
        for _ in 0..(20.0 / dt) as usize {
            p.step(dt);
            let f = p.filaments();
            for i in 0..f.x_m.len() {
                for o in &a.obstacles {
                    let d = o.signed_distance(f.x_m[i], f.y_m[i]);
                    assert!(
                        d >= -1e-12,
                        "{}: filament at ({}, {}) is {d} m inside",
                        a.name,
                        f.x_m[i],
                        f.y_m[i]
                    );
                    if d < 0.005 {
                        touched += 1;
                    }
                }
            }
        }
        assert!(
            touched > 0,
            "{}: the plume never reached the obstacle",
            a.name
        );
    }
}

#[test]
fn cylinder_wake_is_visible_in_the_mean_map() {
    // Same seed with and without the cylinder: upstream the mean is unchanged, on the centre
    // line 2-4 radii behind it the filaments diverted round the cylinder and mixed by its wake
    // leave a deficit (20-30 % in both arenas).
    for (open, obst, r, cx) in [
        ("robot-open", "robot-obstacle", 0.05, 0.75),
        ("tunnel-open", "tunnel-obstacle", 0.02, 0.25),
    ] {
        let pts: Vec<(f64, f64)> = [-3.0, 1.5, 2.0, 3.0, 4.0]
            .iter()
            .map(|k| (cx + k * r, 0.0))
            .collect();
        let without = mean_ppm(&arena(open), 2, 60.0, &pts);
        let with = mean_ppm(&arena(obst), 2, 60.0, &pts);
        let upstream = with[0] / without[0];
        let behind = with[1..].iter().sum::<f64>() / without[1..].iter().sum::<f64>();
        assert!(
            (0.85..1.15).contains(&upstream),
            "{obst}: upstream ratio {upstream:.2}"
        );
        assert!(behind < 0.85, "{obst}: wake ratio {behind:.2}");
    }
}

#[test]
fn flow_goes_around_a_cylinder_and_along_side_walls() {
    let mut a = arena("tunnel-obstacle");
    a.plume.meander_gain = 0.0;
    let w = WindField::new(&a);
    let (u, _) = w.velocity(0.25 - 0.02 - 1e-9, 0.0);
    assert!(u.abs() < 1e-6, "front stagnation point: u = {u}");
    let (u, _) = w.velocity(0.25, 0.02 + 1e-9);
    assert!((u - 2.0 * 0.68).abs() < 1e-6, "shoulder: u = {u}");
    // Side walls: no wall-normal flow at the wall.
    let a = arena("tunnel-open");
    let w = WindField::new(&a);
    for x in [0.1, 0.3, 0.5] {
        assert_eq!(w.velocity(x, 0.10).1, 0.0);
        assert_eq!(w.velocity(x, -0.10).1, 0.0);
    }
}

/// Runs one MiCS5524 at `at` and counts detected pulses (rising edges of 0.05 V over a 0.5 s
/// minimum), as `cpt-arena plume` does.
fn detection_rate(a: &Arena, seed: u64, pulses: u32, at: (f64, f64)) -> f64 {
    let params = Mics5524Params::default();
    let mut sensor = Mics5524::new(params.clone());
    let mut det = EdgeDetector::new(0.05, 5);
    let mut clock = SampleClock::new(params.sample_period_s);
    let mut noise = ChaCha8Rng::seed_from_u64(seed);
    noise.set_stream(1);
    let mut p = Plume::from_seed(a, seed);
    let dt = a.steps.plume_s;
    for _ in 0..((pulses as f64 * a.emission.period_s) / dt).round() as usize {
        let c = p.concentration_ppm(at.0, at.1);
        if clock.due_then_advance(dt) {
            det.push(sensor.sample(&mut noise));
        }
        sensor.step(dt, c);
        p.step(dt);
    }
    (det.edges() as f64 / pulses as f64).min(1.0)
}

#[test]
fn most_pulses_are_detected_near_the_source_and_none_far_off_axis() {
    let a = arena("robot-open");
    for seed in [1, 2] {
        let near = detection_rate(&a, seed, 10, (0.15, 0.0));
        assert!(near >= 0.8, "seed {seed}: near the source {near}");
        let far = detection_rate(&a, seed, 10, (0.8, 0.5));
        assert!(far <= 0.1, "seed {seed}: far off axis {far}");
    }
    let t = arena("tunnel-open");
    assert!(detection_rate(&t, 1, 10, (0.05, 0.0)) >= 0.8);
}

/// Standard deviation and 1-s autocorrelation of the meander at the centre of the field.
fn meander_stats(a: &Arena, dt: f64, duration_s: f64, seed: u64) -> (f64, f64) {
    let mut w = WindField::new(a);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    w.randomise_meander(&mut rng);
    let (cx, cy) = a.field.centre();
    let every = (0.1 / dt).round() as usize;
    let mut series = Vec::new();
    for k in 0..(duration_s / dt).round() as usize {
        if k % every == 0 {
            series.push(w.meander_mps(cx, cy));
        }
        w.step(dt, &mut rng);
    }
    let n = series.len() as f64;
    let mean = series.iter().sum::<f64>() / n;
    let var = series.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let lag = 10; // 1 s at 0.1 s
    let cov = series
        .windows(lag + 1)
        .map(|w| (w[0] - mean) * (w[lag] - mean))
        .sum::<f64>()
        / (n - lag as f64);
    (var.sqrt(), cov / var)
}

fn check_meander_dt_independence(duration_s: f64, tol: f64) {
    let a = arena("robot-open");
    let (mut s1, mut r1, mut s2, mut r2) = (0.0, 0.0, 0.0, 0.0);
    let seeds = [1, 2, 3, 4];
    for seed in seeds {
        let (s, r) = meander_stats(&a, 0.01, duration_s, seed);
        s1 += s / 4.0;
        r1 += r / 4.0;
        let (s, r) = meander_stats(&a, 0.005, duration_s, seed + 100);
        s2 += s / 4.0;
        r2 += r / 4.0;
    }
    assert!((s2 / s1 - 1.0).abs() < tol, "std {s1} (dt) vs {s2} (dt/2)");
    assert!((r2 - r1).abs() < tol, "1-s autocorrelation {r1} vs {r2}");
    // Centre = mean of four independent corners: std / 2 of one corner's G sqrt(w / 4z).
    let expect = 0.5 * a.plume.meander_std_mps();
    assert!(
        (s2 / expect - 1.0).abs() < tol,
        "std {s2} vs theory {expect}"
    );
}

#[test]
fn meander_statistics_do_not_change_when_the_step_is_halved() {
    check_meander_dt_independence(1500.0, 0.1);
}

#[test]
#[ignore = "slow: cargo test --release --test plume_physics -- --ignored"]
fn meander_statistics_do_not_change_when_the_step_is_halved_long() {
    check_meander_dt_independence(20_000.0, 0.03);
}

#[test]
fn same_seed_same_plume() {
    let a = arena("robot-obstacle");
    let run = |seed| {
        let mut p = Plume::from_seed(&a, seed);
        for _ in 0..2000 {
            p.step(0.005);
        }
        (p.filaments().x_m.to_vec(), p.concentration_ppm(0.5, 0.01))
    };
    assert_eq!(run(9), run(9));
    assert_ne!(run(9), run(10));
}

#[test]
fn mean_plume_does_not_change_when_the_step_is_halved() {
    // The lateral profile 1 m downwind: centre-line mean and spread, at dt and dt / 2.
    let ys: Vec<f64> = (-8..=8).map(|k| k as f64 * 0.025).collect();
    let pts: Vec<(f64, f64)> = ys.iter().map(|&y| (1.0, y)).collect();
    let profile = |dt: f64| {
        let mut a = arena("robot-open");
        a.steps.physics_s = dt;
        a.steps.plume_s = dt;
        a.validate().unwrap();
        let mut m = vec![0.0; pts.len()];
        for seed in [1, 2, 3] {
            for (s, v) in m.iter_mut().zip(mean_ppm(&a, seed, 40.0, &pts)) {
                *s += v / 3.0;
            }
        }
        let total: f64 = m.iter().sum();
        let sd = (m.iter().zip(&ys).map(|(c, y)| c * y * y).sum::<f64>() / total).sqrt();
        (total, sd)
    };
    let (c1, s1) = profile(0.005);
    let (c2, s2) = profile(0.0025);
    assert!(
        (c2 / c1 - 1.0).abs() < 0.1,
        "integrated profile {c1} vs {c2}"
    );
    assert!((s2 / s1 - 1.0).abs() < 0.1, "lateral spread {s1} vs {s2} m");
}

#[test]
fn the_plume_turns_with_the_fan() {
    // Nothing assumes a fan along +x: rotate an arena by 90 and 180 degrees about the source and
    // the mean map turns with it (open field with a cylinder; walled tunnel, whose side walls
    // and outlet are found from the fan direction).
    for (name, pts) in [
        ("robot-obstacle", [(0.5, 0.0), (0.95, 0.0), (1.3, 0.1)]),
        ("tunnel-open", [(0.1, 0.0), (0.3, 0.02), (0.45, -0.03)]),
    ] {
        let a = arena(name);
        let base = mean_ppm(&a, 4, 40.0, &pts);
        for angle in [std::f64::consts::FRAC_PI_2, std::f64::consts::PI] {
            let r = a.rotated_about_source(angle);
            r.validate().unwrap();
            let (s, c) = angle.sin_cos();
            let turned: Vec<(f64, f64)> = pts
                .iter()
                .map(|&(x, y)| (c * x - s * y, s * x + c * y))
                .collect();
            let m = mean_ppm(&r, 4, 40.0, &turned);
            for k in 0..pts.len() {
                assert!(
                    (m[k] / base[k] - 1.0).abs() < 0.2,
                    "{name} rotated by {angle}: {:.2} ppm against {:.2} at {:?}",
                    m[k],
                    base[k],
                    pts[k]
                );
            }
        }
    }
}
