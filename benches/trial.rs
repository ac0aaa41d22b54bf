//! Closed-loop simulated seconds per wall second in `robot-open`, per controller, and where the
//! time goes: the same simulated time spent on physics alone, on plume + sensor alone, and on
//! the GP's predictions alone, measured in the same run. Single thread.
//! Run: `cargo bench --bench trial`.
use std::path::Path;
use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::plume::Plume;
use cpt_arena::robot::BodyVelocity;
use cpt_arena::sensor::Mics5524;
use cpt_arena::world::World;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena_path = root.join("arenas/robot-open.toml");
    let robot_path = root.join("robots/mecanum.urdf");
    let model_path = root.join("robots/moth-gp.json");
    let trials: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(40);

    println!("closed loop in robot-open, {trials} trials per controller, one thread");
    println!("controller  simulated s  wall s   sim-s per wall-s  success");
    let mut gp_rate = 0.0;
    for kind in [
        ControllerKind::Gp,
        ControllerKind::Pmoth,
        ControllerKind::Random,
    ] {
        let model = (kind == ControllerKind::Gp).then_some(model_path.as_path());
        let setup = Setup::builder(&arena_path)
            .robot(&robot_path)
            .controller(kind)
            .model(model)
            .build()
            .unwrap();
        let t0 = Instant::now();
        let mut sim = 0.0;
        let mut ok = 0;
        for i in 0..trials {
            let r = setup.run(1, i, false).unwrap();
            sim += r.result.end_time_s;
            ok += r.is_success() as u32;
        }
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "{:<10}  {:>11.0}  {:>6.2}  {:>16.0}  {ok}/{trials}",
            kind.as_str(),
            sim,
            wall,
            sim / wall
        );
        if kind == ControllerKind::Gp {
            gp_rate = sim / wall;
        }
    }

    // Where the time goes: each part alone for 300 simulated seconds.
    let setup = Setup::builder(&arena_path)
        .robot(&robot_path)
        .controller(ControllerKind::Gp)
        .model(Some(&model_path))
        .build()
        .unwrap();
    let arena = &setup.arena;
    let sim_s = 300.0;
    let steps = arena.steps.physics_steps_in(sim_s);

    let mut world = World::new(arena, setup.robot().unwrap(), arena.starts[0]).unwrap();
    world.command(BodyVelocity::new(0.0, 0.0, 0.0));
    let t0 = Instant::now();
    for _ in 0..steps {
        world.step();
    }
    let physics = t0.elapsed().as_secs_f64();

    let mut plume = Plume::new(arena, ChaCha8Rng::seed_from_u64(1));
    let mut sensor = Mics5524::new(setup.robot().unwrap().params.sensor.clone());
    let (sx, sy) = (arena.starts[0].x_m - 0.12, arena.starts[0].y_m);
    let t0 = Instant::now();
    for _ in 0..steps {
        let c = plume.concentration_ppm(sx, sy);
        sensor.step(arena.steps.plume_s, c);
        plume.step(arena.steps.plume_s);
    }
    let plume_s = t0.elapsed().as_secs_f64();

    let model = setup.model.clone().unwrap();
    let mut scratch = model.scratch();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let ticks = (sim_s / arena.steps.control_s) as usize;
    let t0 = Instant::now();
    let mut acc = 0.0;
    for k in 0..ticks {
        let v = 0.15 + 0.001 * (k % 50) as f64;
        let d = model
            .sample_with(&[v, v - 0.01, v - 0.02, v - 0.03], &mut scratch, &mut rng)
            .unwrap();
        acc += d[0];
    }
    let gp = t0.elapsed().as_secs_f64();
    std::hint::black_box(acc);

    let total = sim_s / gp_rate;
    println!();
    println!(
        "where a 300 s GP trial's {:.3} s go (each part alone, same simulated time; the rest is the loop, sampling and bookkeeping):",
        total
    );
    for (name, t) in [
        ("physics (rapier + wheels + motors)", physics),
        ("plume + sensor", plume_s),
        ("GP predictions (750, fast variance)", gp),
    ] {
        println!(
            "  {name:<38} {t:>7.4} s  {:>5.1} % of the trial",
            100.0 * t / total
        );
    }
}
