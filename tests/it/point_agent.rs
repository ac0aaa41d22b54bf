//! The moth-scale point agent (issue 13): every built-in controller and a custom one runs as a
//! kinematic point in the wind tunnel from each of its start poses, including the two on the
//! walls; the walls and the obstacle stop it.
use std::path::PathBuf;
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use cpt_arena::arena::Arena;
use cpt_arena::controller::{
    Casting, Controller, ControllerSetup, GpController, Motion, Observation, PMoth, RandomWalk,
};
use cpt_arena::gp::GpModel;
use cpt_arena::motion::BodyVelocity;
use cpt_arena::sensor::Mics5524Params;
use cpt_arena::trial::PointAgent;
use cpt_arena::trial::{Outcome, Sensing, TrialOptions, TrialResult, TrialSeeds, run_point_trial};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tunnel(name: &str, time_limit_s: f64) -> Arena {
    let mut arena = Arena::load(root().join(format!("arenas/{name}.toml"))).unwrap();
    arena.time_limit_s = time_limit_s;
    arena
}

/// A fixed body-frame velocity, always.
struct Constant(BodyVelocity);

impl Controller for Constant {
    fn name(&self) -> &str {
        "constant"
    }
    fn reset(&mut self, _setup: &ControllerSetup, _rng: ChaCha8Rng) {}
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        Motion::new(self.0, "constant")
    }
}

fn run(arena: &Arena, controller: &mut dyn Controller, start: usize, seed: u64) -> TrialResult {
    let options = TrialOptions {
        start_index: start,
        displacement_scale: 1.0,
        record_trajectory: true,
    };
    let seeds = TrialSeeds {
        environment: seed,
        controller: seed + 1,
    };
    run_point_trial(
        arena,
        &PointAgent::default(),
        Sensing::Live(&Mics5524Params::default()),
        controller,
        seeds,
        &options,
    )
    .unwrap()
}

/// Every sample of the path keeps the body's radius from the walls and the obstacles.
fn assert_clear(arena: &Arena, r: &TrialResult, what: &str) {
    let radius = PointAgent::default().body_radius_m;
    let f = &arena.field;
    for row in &r.trajectory {
        let (x, y) = (row.x_m, row.y_m);
        let inside = x >= f.x_min_m && x <= f.x_max_m && y >= f.y_min_m && y <= f.y_max_m;
        assert!(
            inside,
            "{what}: ({x}, {y}) at {} s left the tunnel",
            row.t_s
        );
        if row.t_s > 0.2 {
            let wall = (x - f.x_min_m)
                .min(f.x_max_m - x)
                .min(y - f.y_min_m)
                .min(f.y_max_m - y);
            assert!(wall >= radius - 1e-9, "{what}: {wall} m from a wall");
        }
        for o in &arena.obstacles {
            let d = o.signed_distance(x, y);
            assert!(d >= radius - 1e-6, "{what}: {d} m from the obstacle");
        }
    }
}

#[test]
fn every_controller_runs_as_a_point_agent_from_every_tunnel_start() {
    let model = Arc::new(GpModel::load(&root().join("robots/moth-gp.json")).unwrap());
    for name in ["tunnel-open", "tunnel-obstacle"] {
        let arena = tunnel(name, 40.0);
        assert_eq!(arena.starts.len(), 3);
        for start in 0..arena.starts.len() {
            let mut controllers: Vec<Box<dyn Controller>> = vec![
                Box::new(GpController::new(model.clone())),
                Box::new(PMoth::default()),
                Box::new(Casting::default()),
                Box::new(RandomWalk::default()),
                Box::new(Constant(BodyVelocity::new(0.02, 0.01, 0.0))),
            ];
            for c in &mut controllers {
                let what = format!("{} in {name} from start {start}", c.name());
                let r = run(&arena, c.as_mut(), start, 7 + start as u64);
                assert_ne!(r.outcome, Outcome::NumericalError, "{what}");
                assert_ne!(
                    r.outcome,
                    Outcome::LeftField,
                    "{what}: the tunnel has walls"
                );
                assert!(!r.trajectory.is_empty(), "{what}");
                assert_clear(&arena, &r, &what);
                assert!(
                    r.path_length_m > 0.05,
                    "{what}: moved only {} m",
                    r.path_length_m
                );
            }
        }
    }
}

#[test]
fn a_start_on_a_wall_line_is_valid_and_the_wall_stops_the_agent() {
    let arena = tunnel("tunnel-open", 10.0);
    let radius = PointAgent::default().body_radius_m;
    // Start 2 lies on the wall y = +0.10 facing upwind (-x): its right (-y in the body) is +y,
    // into the wall.
    assert_eq!(arena.starts[2].y_m, arena.field.y_max_m);
    let r = run(
        &arena,
        &mut Constant(BodyVelocity::new(0.0, -0.03, 0.0)),
        2,
        1,
    );
    assert_eq!(r.outcome, Outcome::Timeout);
    assert!(
        (r.end.y_m - (arena.field.y_max_m - radius)).abs() < 1e-12,
        "{:?}",
        r.end
    );
    assert!(
        (r.end.x_m - arena.starts[2].x_m).abs() < 1e-9,
        "{:?}",
        r.end
    );
    // Straight downwind (+x) into the outlet: it stops there and slides nowhere.
    let r = run(
        &arena,
        &mut Constant(BodyVelocity::new(-0.03, 0.0, 0.0)),
        0,
        1,
    );
    assert!(
        (r.end.x_m - (arena.field.x_max_m - radius)).abs() < 1e-12,
        "{:?}",
        r.end
    );
}

#[test]
fn the_obstacle_stops_an_agent_driving_at_it() {
    let arena = tunnel("tunnel-obstacle", 20.0);
    let radius = PointAgent::default().body_radius_m;
    let obstacle = &arena.obstacles[0];
    let (cx, _) = obstacle.centre();
    // Start 0 at (0.5, 0) faces upwind; the cylinder at (0.25, 0) is straight ahead.
    let r = run(
        &arena,
        &mut Constant(BodyVelocity::new(0.04, 0.0, 0.0)),
        0,
        3,
    );
    assert_eq!(
        r.outcome,
        Outcome::Timeout,
        "the source is behind the obstacle"
    );
    let gap = obstacle.signed_distance(r.end.x_m, r.end.y_m);
    assert!(
        (gap - radius).abs() < 1e-6,
        "stopped {gap} m from the surface"
    );
    assert!(r.end.x_m > cx, "{:?} passed the obstacle", r.end);
    assert_clear(&arena, &r, "straight at the obstacle");
}

#[test]
fn the_agent_moves_within_its_limits() {
    let arena = tunnel("tunnel-open", 2.0);
    let agent = PointAgent::default();
    // Ten times the speed limit, sideways: it moves at the limit.
    let r = run(
        &arena,
        &mut Constant(BodyVelocity::new(0.0, -0.5, 0.0)),
        0,
        1,
    );
    let moved = r.path_length_m;
    assert!(
        moved <= agent.max_speed_mps * 2.0 + 1e-9,
        "{moved} m in 2 s"
    );
    assert!(moved > 0.9 * agent.max_speed_mps * 2.0, "{moved} m in 2 s");
}

#[test]
fn a_turned_tunnel_stops_the_agent_at_its_turned_wall() {
    // Issue 19: the tunnel turned 0.5 rad about its source (a polygon field): start 2, on the
    // wall line, strafing into the wall, stays put one body radius inside the turned wall,
    // as in the unturned tunnel.
    let base = tunnel("tunnel-open", 10.0);
    let angle: f64 = 0.5;
    let arena = base.turned_about_source(angle);
    arena.validate().unwrap();
    let radius = PointAgent::default().body_radius_m;
    let r = run(
        &arena,
        &mut Constant(BodyVelocity::new(0.0, -0.03, 0.0)),
        2,
        1,
    );
    assert_eq!(r.outcome, Outcome::Timeout);
    // Back in the tunnel's own frame.
    let (ox, oy) = (base.source.x_m, base.source.y_m);
    let (s, c) = angle.sin_cos();
    let (dx, dy) = (r.end.x_m - ox, r.end.y_m - oy);
    let (x, y) = (ox + c * dx + s * dy, oy - s * dx + c * dy);
    assert!(
        (y - (base.field.y_max_m - radius)).abs() < 1e-9,
        "({x}, {y})"
    );
    assert!((x - base.starts[2].x_m).abs() < 1e-6, "({x}, {y})");
    for row in &r.trajectory {
        assert!(arena.field.contains(row.x_m, row.y_m), "{row:?}");
    }
}

/// The robot (0.20 m at its narrowest) in the 0.20 m tunnel is refused with the reason and the
/// way out, on `drive` and `run`; the same `run` with `--agent point` works.
#[test]
fn the_robot_is_refused_in_the_tunnel_with_the_point_agent_named() {
    let bin = env!("CARGO_BIN_EXE_cpt-arena");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let out_s = out.to_str().unwrap();
    let arena = root().join("arenas/tunnel-open.toml");
    let arena_s = arena.to_str().unwrap();
    for args in [
        vec![
            "drive",
            "--arena",
            arena_s,
            "--velocity",
            "0.1,0,0",
            "--duration",
            "1",
        ],
        vec![
            "run",
            "--arena",
            arena_s,
            "--controller",
            "pmoth",
            "--out",
            out_s,
        ],
    ] {
        let o = std::process::Command::new(bin)
            .current_dir(root())
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("needs more room than the 0.200 m between this field's walls")
                && err.contains("--agent point"),
            "{err}"
        );
    }
    let o = std::process::Command::new(bin)
        .current_dir(root())
        .args([
            "run",
            "--arena",
            arena_s,
            "--controller",
            "pmoth",
            "--agent",
            "point",
        ])
        .args(["--out", out_s])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
