//! Full-length trials: closed-loop simulated seconds per wall second per core when trials run
//! their whole 300 s (issue 20), with the world's free steps (rapier's pipeline skipped far
//! from walls and obstacles) and, in the same run, with every step through rapier (the figure
//! before free steps). Single thread, the same trials (seeds) both ways.
//!
//! The cases: a robot driving a small circle in robot-open (plume on, every trial runs its
//! 300 s, every step free: the closed loop's cost without rapier's contacts), the random walk
//! in robot-open walled in (a room it cannot leave, so nearly every
//! trial runs long, touching the walls now and then: the figure that counts), and P-Moth in
//! robot-open with no emission (clean air: it never gets a hit, so it stands where it started
//! for the whole 300 s; a floor for what a trial without motion costs).
//!
//! Run: `cargo bench --bench full_trials [TRIALS] [WORD]` (default 6 trials per case and mode;
//! WORD keeps the cases and modes whose name contains it, e.g. `random` or `free`).
use std::path::Path;
use std::time::Instant;

use cpt_arena::arena::Arena;
use cpt_arena::controller::{Controller, ControllerKind, ControllerSetup, Motion, Observation};
use cpt_arena::plume::Plume;
use cpt_arena::robot::BodyVelocity;
use cpt_arena::robot::Robot;
use cpt_arena::seeds::trial_seeds;
use cpt_arena::sensor::Mics5524;
use cpt_arena::trial::{Body, Clocks, Driver, Odour, Rules, run_agent};
use cpt_arena::trial::{controller_stream, environment_streams, wheel_factors};
use cpt_arena::world::World;
use rand_chacha::ChaCha8Rng;

/// A circle of 0.12 m radius at 0.06 m/s, whatever the odour: it stays inside robot-open's
/// field for the whole trial.
struct Circle;

impl Controller for Circle {
    fn name(&self) -> &str {
        "circle"
    }
    fn reset(&mut self, _setup: &ControllerSetup, _rng: ChaCha8Rng) {}
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        Motion::new(BodyVelocity::new(0.06, 0.0, 0.5), "circle")
    }
}

/// One trial through the stepping core as `run_trial` runs it (a built-in controller, or the
/// circle for None), the world's free steps on or off. Returns (simulated s, free steps, all
/// steps).
fn trial(
    arena: &Arena,
    robot: &Robot,
    kind: Option<ControllerKind>,
    index: u64,
    free: bool,
) -> (f64, u64, u64) {
    let seeds = trial_seeds(1, index);
    let start = arena.starts[0];
    let mut world = World::new(arena, robot, start).unwrap();
    world.set_free_steps(free);
    world.set_wheel_factors(wheel_factors(
        robot.params.motor.wheel_spread,
        seeds.environment,
    ));
    let mut body = Body::Robot(Box::new(world));
    let (plume_rng, noise) = environment_streams(seeds.environment);
    let mut plume = Plume::new(arena, plume_rng);
    let mut controller: Box<dyn Controller> = match kind {
        Some(k) => k.make(None).unwrap(),
        None => Box::new(Circle),
    };
    let setup = ControllerSetup {
        control_period_s: arena.steps.control_s,
        sensor_period_s: arena.steps.sensor_s,
        upwind_body_rad: arena.wind.direction_rad + std::f64::consts::PI - start.heading_rad,
        displacement_scale: robot.params.displacement_scale,
        pace: cpt_arena::controller::Pace::PerControlPeriod,
    };
    let driver = Driver::Controller {
        controller: controller.as_mut(),
        setup,
        rng: controller_stream(seeds.controller),
        odour: Odour::Live {
            sensor: Mics5524::new(robot.params.sensor.clone()),
            noise,
        },
    };
    let clocks = Clocks::of_arena(arena);
    let end = run_agent(
        arena,
        Some(&mut plume),
        &clocks,
        &Rules::ROBOT,
        &mut body,
        driver,
        &mut [],
    );
    let Body::Robot(world) = &body else {
        unreachable!()
    };
    (end.end_time_s, world.free_steps(), end.steps)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("arenas/robot-open.toml")).unwrap();
    let walled = Arena::from_toml_str(
        &text.replace("boundary = \"open\"", "boundary = \"walls\""),
        "robot-open-walled.toml",
    )
    .unwrap();
    let blank = Arena::from_toml_str(
        &text.replace("amount_ppm_m3 = 0.006", "amount_ppm_m3 = 0.0"),
        "robot-open-blank.toml",
    )
    .unwrap();
    let open = Arena::from_toml_str(&text, "robot-open.toml").unwrap();
    let robot = Robot::load(root.join("robots/mecanum.urdf")).unwrap();
    let trials: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(6);
    let word: Option<String> = std::env::args()
        .skip(1)
        .find(|a| a.parse::<u64>().is_err() && !a.starts_with('-'));
    let keep = |name: &str| word.as_ref().is_none_or(|w| name.contains(w.as_str()));
    println!("full-length trials, {trials} per case and mode, one thread");
    println!(
        "case                           mode               simulated s  wall s  sim-s per wall-s  free steps"
    );
    for (name, arena, kind) in [
        ("circle, robot-open", &open, None),
        (
            "random, robot-open walled in",
            &walled,
            Some(ControllerKind::Random),
        ),
        (
            "pmoth, robot-open, no emission",
            &blank,
            Some(ControllerKind::Pmoth),
        ),
    ] {
        let mut rates = [0.0; 2];
        for (m, free) in [(0, false), (1, true)] {
            let mode = if free {
                "free steps"
            } else {
                "rapier every step"
            };
            if !keep(name) && !keep(mode) {
                continue;
            }
            let t0 = Instant::now();
            let (mut sim, mut free_n, mut all) = (0.0, 0, 0);
            for i in 0..trials {
                let (s, f, a) = trial(arena, &robot, kind, i, free);
                sim += s;
                free_n += f;
                all += a;
            }
            let wall = t0.elapsed().as_secs_f64();
            rates[m] = sim / wall;
            let mode = if free {
                "free steps"
            } else {
                "rapier every step"
            };
            println!(
                "{name:<30} {mode:<17}  {sim:>9.0}  {wall:>6.2}  {:>16.0}  {:>5.1} %",
                sim / wall,
                100.0 * free_n as f64 / all as f64
            );
        }
        if rates.iter().all(|r| *r > 0.0) {
            println!("{name:<30} speed-up {:.2}x", rates[1] / rates[0]);
        }
    }
}
