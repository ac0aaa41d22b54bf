//! Physical checks of the synthetic plume (docs/MODELS.md sections 3 and 4).
//! Slow statistical versions: `cargo test --release --test it -- --ignored plume_physics::`.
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

/// Concentration-weighted arrival time of the first pulse on the cross-wind line d downwind
/// (the whole line, so that the meander cannot carry the pulse past a point), minus the middle of
/// its release, against d / U.
fn arrival_ratio(a: &Arena, d: f64) -> f64 {
    let u = a.wind.speed_mps;
    let mut p = Plume::from_seed(a, 7);
    let dt = a.steps.plume_s;
    let window_s = d / u + 0.6; // the next pulse arrives 1 s after the first
    let line: Vec<(f64, f64)> = (0..=200)
        .map(|k| {
            (
                a.source.x_m + d,
                a.field.y_min_m + k as f64 * a.field.height_m() / 200.0,
            )
        })
        .collect();
    let (mut m0, mut m1) = (0.0, 0.0);
    while p.time_s() < window_s {
        p.step(dt);
        let c: f64 = line.iter().map(|q| p.concentration_ppm(q.0, q.1)).sum();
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
    // leave a deficit (25-35 % in both arenas over 300 s; 60 s is too short for robot-open's
    // slow meander, which can keep the plume off the axis for most of a minute).
    for (open, obst, r, cx) in [
        ("robot-open", "robot-obstacle", 0.05, 0.75),
        ("tunnel-open", "tunnel-obstacle", 0.02, 0.25),
    ] {
        let pts: Vec<(f64, f64)> = [-3.0, 1.5, 2.0, 3.0, 4.0]
            .iter()
            .map(|k| (cx + k * r, 0.0))
            .collect();
        let without = mean_ppm(&arena(open), 2, 300.0, &pts);
        let with = mean_ppm(&arena(obst), 2, 300.0, &pts);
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
    // Anywhere downwind: the source's value a travel time ago, of std G sqrt(w / 4z).
    let expect = a.plume.meander_std_mps();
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
#[ignore = "slow: cargo test --release --test it -- --ignored plume_physics::"]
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

/// The lateral profile 1 m downwind: centre-line mean and spread, over `seeds` runs of
/// `duration_s` at the plume step `dt`.
fn profile_at_1m(dt: f64, seeds: u64, duration_s: f64) -> (f64, f64) {
    let ys: Vec<f64> = (-12..=12).map(|k| k as f64 * 0.025).collect();
    let pts: Vec<(f64, f64)> = ys.iter().map(|&y| (1.0, y)).collect();
    let mut a = arena("robot-open");
    a.steps.physics_s = dt;
    a.steps.plume_s = dt;
    a.validate().unwrap();
    let mut m = vec![0.0; pts.len()];
    for seed in 1..=seeds {
        for (s, v) in m.iter_mut().zip(mean_ppm(&a, seed, duration_s, &pts)) {
            *s += v / seeds as f64;
        }
    }
    let total: f64 = m.iter().sum();
    let sd = (m.iter().zip(&ys).map(|(c, y)| c * y * y).sum::<f64>() / total).sqrt();
    (total, sd)
}

#[test]
fn mean_plume_does_not_change_when_the_step_is_halved() {
    // The meander's correlation time is about 6 s, so the spread of the mean plume needs many
    // of them: 6 runs of 150 s at each step (900 s, about 80 correlation times) leave the
    // spread within 10 %.
    let (c1, s1) = profile_at_1m(0.005, 6, 150.0);
    let (c2, s2) = profile_at_1m(0.0025, 6, 150.0);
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

#[test]
fn a_turned_arena_sees_the_same_plume_turned() {
    // Every random force is drawn along and across the wind, the meander depends only on the
    // distance downwind and each filament carries its own stream, so an arena turned about its
    // source by any angle gives the same plume turned, to float noise. (A turned field is the
    // bounding box of the turned rectangle: filaments that left the original field may live
    // on in it, outside it, without touching the others.)
    use cpt_arena::experiment::plume_map::stats::{StatsOptions, probe_stats, wind_frame_point};
    for (name, angles) in [
        (
            "robot-obstacle",
            vec![0.65, std::f64::consts::FRAC_PI_2, 2.5, std::f64::consts::PI],
        ),
        ("robot-open", vec![-1.1, 4.0]),
        (
            "tunnel-open",
            vec![std::f64::consts::FRAC_PI_2, -std::f64::consts::PI],
        ),
    ] {
        let a = arena(name);
        let probes = |ar: &Arena| -> Vec<(f64, f64)> {
            let scale = a.field.width_m();
            [(0.2, 0.0), (0.45, 0.03), (0.8, -0.05), (0.6, 0.1)]
                .iter()
                .map(|&(d, s)| wind_frame_point(ar, d * scale, s * scale))
                .collect()
        };
        let base_pts = probes(&a);
        for angle in angles {
            let r = a.rotated_about_source(angle);
            r.validate().unwrap();
            let pts = probes(&r);
            let (mut p, mut q) = (Plume::from_seed(&a, 21), Plume::from_seed(&r, 21));
            let dt = a.steps.plume_s;
            let mut seen = 0.0;
            for _ in 0..(20.0 / dt) as usize {
                p.step(dt);
                q.step(dt);
                for (b, t) in base_pts.iter().zip(&pts) {
                    let (cb, ct) = (p.concentration_ppm(b.0, b.1), q.concentration_ppm(t.0, t.1));
                    assert!(
                        (cb - ct).abs() <= 1e-6 * cb + 1e-9,
                        "{name} turned by {angle}: {ct} ppm against {cb} at {b:?}"
                    );
                    seen += cb;
                }
            }
            assert!(seen > 0.0, "{name}: the probes saw nothing");
            // The same settling time (a turned field's crossing time is its bounding box's).
            let s = StatsOptions {
                settle_s: Some(5.0),
                ..StatsOptions::default()
            };
            let (sb, st) = (
                probe_stats(&a, 3, &base_pts, 60.0, &s),
                probe_stats(&r, 3, &pts, 60.0, &s),
            );
            for (b, t) in sb.iter().zip(&st) {
                assert_eq!(
                    (b.intermittency, b.hits_per_s, b.puff_fraction, b.peak_cv),
                    (t.intermittency, t.hits_per_s, t.puff_fraction, t.peak_cv),
                    "{name} turned by {angle}"
                );
                assert!((b.mean_ppm.unwrap() / t.mean_ppm.unwrap() - 1.0).abs() < 1e-9);
            }
        }
    }
}

/// Per seed: intermittency at 0.75 and 1.5 m on the axis, puff fraction and peak CV at 1.5 m,
/// in robot-open at the plume step `dt`.
fn probe_statistics(dt: f64, seeds: u64, duration_s: f64) -> Vec<[f64; 4]> {
    use cpt_arena::experiment::plume_map::stats::{StatsOptions, probe_stats};
    let mut a = arena("robot-open");
    a.steps.physics_s = dt;
    a.steps.plume_s = dt;
    a.validate().unwrap();
    (1..=seeds)
        .map(|seed| {
            let p = probe_stats(
                &a,
                seed,
                &[(0.75, 0.0), (1.5, 0.0)],
                duration_s,
                &StatsOptions::default(),
            );
            [
                p[0].intermittency,
                p[1].intermittency,
                p[1].puff_fraction,
                p[1].peak_cv,
            ]
        })
        .collect()
}

/// Halving the plume step leaves each statistic's mean over seeds within three standard errors
/// (plus 0.02) of the full step's.
fn check_statistics_dt_independence(seeds: u64, duration_s: f64) {
    let (full, half) = (
        probe_statistics(0.005, seeds, duration_s),
        probe_statistics(0.0025, seeds, duration_s),
    );
    let n = seeds as f64;
    let mean_se = |rows: &[[f64; 4]], k: usize| {
        let m = rows.iter().map(|r| r[k]).sum::<f64>() / n;
        let var = rows.iter().map(|r| (r[k] - m).powi(2)).sum::<f64>() / (n - 1.0);
        (m, (var / n).sqrt())
    };
    for (k, name) in [
        "intermittency 0.75 m",
        "intermittency 1.5 m",
        "puff fraction 1.5 m",
        "peak CV 1.5 m",
    ]
    .iter()
    .enumerate()
    {
        let ((m1, e1), (m2, e2)) = (mean_se(&full, k), mean_se(&half, k));
        let tol = 3.0 * e1.hypot(e2) + 0.02;
        eprintln!("{name}: {m1:.3} +- {e1:.3} at dt, {m2:.3} +- {e2:.3} at dt / 2");
        assert!(
            (m1 - m2).abs() <= tol,
            "{name}: {m1:.3} at dt, {m2:.3} at dt / 2 (tolerance {tol:.3})"
        );
    }
}

#[test]
fn probe_statistics_do_not_change_when_the_step_is_halved() {
    check_statistics_dt_independence(6, 300.0);
}

#[test]
#[ignore = "slow: cargo test --release --test it -- --ignored plume_physics::"]
fn probe_statistics_do_not_change_when_the_step_is_halved_long() {
    check_statistics_dt_independence(12, 600.0);
}

#[test]
fn the_robot_arenas_write_out_the_default_plume() {
    // robot-open and robot-obstacle list their [plume] values with sources; they are the
    // defaults of src/arena/plume.rs, documented there.
    for name in ["robot-open", "robot-obstacle"] {
        assert_eq!(
            arena(name).plume,
            cpt_arena::arena::PlumeConfig::default(),
            "{name}"
        );
    }
}

#[test]
fn a_blank_source_is_the_control_experiment_clean_air_everywhere() {
    // amount_ppm_m3 = 0 loads (the `sweep --param arena.plume.amount_ppm_m3=0` ablation): the
    // valve opens on its clock but releases nothing, so a sensor at the source reads clean air.
    let text = std::fs::read_to_string(format!(
        "{}/arenas/robot-open.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .replace("amount_ppm_m3 = 0.006", "amount_ppm_m3 = 0.0");
    let a = Arena::from_toml_str(&text, std::path::Path::new("blank.toml")).unwrap();
    assert_eq!(a.plume.amount_ppm_m3, 0.0);
    let mut p = Plume::from_seed(&a, 1);
    let params = Mics5524Params::default();
    let mut s = Mics5524::new(params.clone());
    let clean = Mics5524::new(params).volts();
    for _ in 0..(5.0 / a.steps.plume_s) as usize {
        p.step(a.steps.plume_s);
        assert_eq!(p.concentration_ppm(0.05, 0.0), 0.0);
        s.step(a.steps.plume_s, p.concentration_ppm(0.05, 0.0));
    }
    assert_eq!(p.counts().released, 0);
    assert_eq!(s.volts(), clean);
}

#[test]
fn a_turned_field_keeps_its_plume_turned_walls_and_outlet_included() {
    // Issue 19: Arena::turned_about_source keeps the field's shape (a polygon field), so the
    // filaments leave, reflect and are slowed by side walls at the turned edges exactly as in
    // the unturned field: the same plume turned, to float noise, open or walled, and in a
    // walled field no filament is ever outside the turned outline.
    use cpt_arena::experiment::plume_map::stats::wind_frame_point;
    for (name, angle) in [
        ("robot-obstacle", 0.7),
        ("tunnel-open", 0.7),
        ("tunnel-obstacle", -2.2),
    ] {
        let a = arena(name);
        let t = a.turned_about_source(angle);
        t.validate().unwrap();
        let scale = a.field.width_m();
        let probes = |ar: &Arena| -> Vec<(f64, f64)> {
            [(0.2, 0.0), (0.45, 0.03), (0.8, -0.05), (0.6, 0.1)]
                .iter()
                .map(|&(d, s)| wind_frame_point(ar, d * scale, s * scale))
                .collect()
        };
        let (base_pts, pts) = (probes(&a), probes(&t));
        let (mut p, mut q) = (Plume::from_seed(&a, 21), Plume::from_seed(&t, 21));
        let dt = a.steps.plume_s;
        let mut seen = 0.0;
        for _ in 0..(20.0 / dt) as usize {
            p.step(dt);
            q.step(dt);
            for (b, r) in base_pts.iter().zip(&pts) {
                let (cb, ct) = (p.concentration_ppm(b.0, b.1), q.concentration_ppm(r.0, r.1));
                assert!(
                    (cb - ct).abs() <= 1e-6 * cb + 1e-9,
                    "{name} turned by {angle}: {ct} ppm against {cb} at {b:?}"
                );
                seen += cb;
            }
            let f = q.filaments();
            for i in 0..f.x_m.len() {
                assert!(
                    t.field.contains(f.x_m[i], f.y_m[i]),
                    "{name} turned by {angle}: a filament at ({}, {}) is outside the field",
                    f.x_m[i],
                    f.y_m[i]
                );
            }
            assert_eq!(
                p.filaments().x_m.len(),
                f.x_m.len(),
                "{name}: live filaments"
            );
        }
        assert!(seen > 0.0, "{name}: the probes saw nothing");
    }
}

#[test]
fn no_filament_leaves_an_l_shaped_walled_field_except_through_its_outlet() {
    // A non-convex walled field (robot-open's 1.8 x 1.35 m with the upwind top corner cut
    // away), fan along +x: the outlet edges are those facing downwind; everywhere else the
    // filaments are mirrored back, so every live filament is inside the outline, and some leave.
    use cpt_arena::arena::{Boundary, Field};
    let mut a = arena("robot-open");
    a.field = Field::polygon(
        vec![
            [-0.15, -0.675],
            [1.65, -0.675],
            [1.65, 0.675],
            [0.6, 0.675],
            [0.6, 0.3],
            [-0.15, 0.3],
        ],
        Boundary::Walls,
    );
    a.validate().unwrap();
    let mut p = Plume::from_seed(&a, 4);
    let dt = a.steps.plume_s;
    let mut most = 0;
    for _ in 0..(15.0 / dt) as usize {
        p.step(dt);
        let f = p.filaments();
        most = most.max(f.x_m.len());
        for i in 0..f.x_m.len() {
            assert!(
                a.field.contains(f.x_m[i], f.y_m[i]),
                "a filament at ({}, {}) is outside the L",
                f.x_m[i],
                f.y_m[i]
            );
        }
    }
    assert!(most > 10, "the plume never grew: {most}");
    assert!(
        p.counts().left > 0,
        "no filament ever left through the outlet"
    );
}
