//! Issue 19: an arena turned about its source by any angle (field, starts, obstacles and fan
//! together) is the same experiment. Success rates of every controller in robot-open and in
//! robot-open turned must agree within sampling noise (two-sided Fisher test), and so must the
//! mean final distance to the source (Student's t-test), which still says something for a
//! controller that never succeeds there (Casting).
//!
//! Slow (800 trials per arena and angle; robot-open, robot-obstacle and robot-open with walls);
//! run it in release:
//!   cargo test --release --test it -- --ignored --nocapture turned_arena::
//! `TURNED_TRIALS` (default 200) sets the trials per controller and arena, `TURNED_ANGLES_DEG`
//! (default "30,137") the angles.
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use cpt_arena::arena::{Arena, Boundary};
use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::stats::{RateTable, fisher_exact_two_sided, student_t_test};
use cpt_arena::trial::Outcome;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Level of each test: 1 % for the four controllers of one arena, turned by one angle, and one
/// measure (Bonferroni).
const LEVEL: f64 = 0.01 / 4.0;
/// The master seed of both arenas' trials (the same seeds face the same plume, turned).
const MASTER: u64 = 19;

/// Per trial: success, and the final distance to the source (m).
fn outcomes(arena: &Path, kind: ControllerKind, n: u64) -> Vec<(bool, f64)> {
    let model = root().join("robots/moth-gp.json");
    let setup = Setup::builder(arena)
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(kind)
        .model((kind == ControllerKind::Gp).then_some(model.as_path()))
        .build()
        .unwrap();
    (0..n)
        .into_par_iter()
        .map(|i| {
            let r = setup.run(MASTER, i, false).unwrap().result;
            (r.outcome == Outcome::Success, r.final_distance_m)
        })
        .collect()
}

#[test]
#[ignore = "slow statistical check: cargo test --release --test it -- --ignored turned_arena::"]
fn a_turned_arena_gives_every_controller_the_same_success_rate() {
    let n: u64 = std::env::var("TURNED_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    let angles: Vec<f64> = std::env::var("TURNED_ANGLES_DEG")
        .unwrap_or_else(|_| "30,137".into())
        .split(',')
        .map(|a| a.trim().parse().unwrap())
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    // robot-open; robot-obstacle, for an obstacle that turns with the rest; robot-open walled,
    // for walls along the turned edges (the robot's colliders and the plume's mirrors).
    for (name, kind) in ["robot-open", "robot-obstacle", "robot-walled"]
        .into_iter()
        .flat_map(|name| {
            [
                ControllerKind::Gp,
                ControllerKind::Pmoth,
                ControllerKind::Casting,
                ControllerKind::Random,
            ]
            .map(|kind| (name, kind))
        })
    {
        let (base, base_path) = if name == "robot-walled" {
            let mut a = Arena::load(root().join("arenas/robot-open.toml")).unwrap();
            a.field.boundary = Boundary::Walls;
            a.name = name.into();
            let path = tmp.path().join(format!("{name}.toml"));
            std::fs::write(&path, a.to_toml_string()).unwrap();
            (a, path)
        } else {
            let path = root().join(format!("arenas/{name}.toml"));
            (Arena::load(&path).unwrap(), path)
        };
        let base_runs = outcomes(&base_path, kind, n);
        let unturned: Vec<bool> = base_runs.iter().map(|r| r.0).collect();
        let d0: Vec<f64> = base_runs.iter().map(|r| r.1).collect();
        let k0 = unturned.iter().filter(|s| **s).count() as u64;
        for &deg in &angles {
            let turned = base.turned_about_source(deg.to_radians());
            let path = tmp.path().join(format!("{name}-turned{deg}.toml"));
            std::fs::write(&path, turned.to_toml_string()).unwrap();
            let runs = outcomes(&path, kind, n);
            let t: Vec<bool> = runs.iter().map(|r| r.0).collect();
            let d1: Vec<f64> = runs.iter().map(|r| r.1).collect();
            let k1 = t.iter().filter(|s| **s).count() as u64;
            let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
            let p_distance = student_t_test(&d0, &d1).map_or(1.0, |(_, p)| p);
            let p = fisher_exact_two_sided(RateTable {
                base_successes: k0,
                base_n: n,
                cand_successes: k1,
                cand_n: n,
            });
            // Paired by seed: how often the two arenas' trials of one seed disagree.
            let only_base = unturned.iter().zip(&t).filter(|(a, b)| **a && !**b).count();
            let only_turned = unturned.iter().zip(&t).filter(|(a, b)| !**a && **b).count();
            eprintln!(
                "{name} {kind:?}: unturned {k0}/{n} ({:.3}), turned {deg} deg {k1}/{n} ({:.3}); Fisher two-sided p = {p:.3}; seeds that succeed in one only: {only_base} unturned, {only_turned} turned; mean final distance {:.3} against {:.3} m, t-test p = {p_distance:.3}",
                k0 as f64 / n as f64,
                k1 as f64 / n as f64,
                mean(&d0),
                mean(&d1)
            );
            if p < LEVEL {
                failures.push(format!(
                    "{name} {kind:?} at {deg} deg: {k0}/{n} against {k1}/{n} successes, p = {p:.4}"
                ));
            }
            if p_distance < LEVEL {
                failures.push(format!(
                    "{name} {kind:?} at {deg} deg: mean final distance {:.3} against {:.3} m, p = {p_distance:.4}",
                    mean(&d0),
                    mean(&d1)
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "the turned arena differs beyond sampling noise (level {LEVEL}): {failures:?}"
    );
}

#[test]
fn the_shipped_turned_arena_runs_every_controller_and_its_replay_carries_the_outline() {
    let path = root().join("arenas/robot-open-turned30.toml");
    let arena = Arena::load(&path).unwrap();
    assert!(!arena.field.is_rectangle());
    let s = &arena.starts[0];
    assert!((arena.distance_to_source(s.x_m, s.y_m) - 1.5).abs() < 1e-12);
    for kind in [
        ControllerKind::Gp,
        ControllerKind::Pmoth,
        ControllerKind::Casting,
        ControllerKind::Random,
    ] {
        let model = root().join("robots/moth-gp.json");
        let setup = Setup::builder(&path)
            .robot(&root().join("robots/mecanum.urdf"))
            .controller(kind)
            .model((kind == ControllerKind::Gp).then_some(model.as_path()))
            .build()
            .unwrap();
        let r = setup.run(3, 0, false).unwrap().result;
        assert!(
            r.end_time_s > 0.0 && r.path_length_m > 0.0,
            "{kind:?}: {r:?}"
        );
        // Left the field: the end lies outside the turned outline, not merely its box.
        if r.outcome == Outcome::LeftField {
            assert!(
                !arena.field.contains(r.end.x_m, r.end.y_m),
                "{kind:?}: {:?}",
                r.end
            );
        }
    }
    // What the viewer draws: the outline, not the box.
    let shape = cpt_arena::experiment::replay::ArenaShape::of(&arena);
    assert_eq!(shape.polygon_m.as_ref(), arena.field.polygon_m.as_ref());
    let json = serde_json::to_string(&shape).unwrap();
    assert!(json.contains("\"polygon_m\""), "{json}");
    let plain = Arena::load(root().join("arenas/robot-open.toml")).unwrap();
    let json =
        serde_json::to_string(&cpt_arena::experiment::replay::ArenaShape::of(&plain)).unwrap();
    assert!(
        !json.contains("polygon_m"),
        "the rectangle's replay is unchanged: {json}"
    );
}
