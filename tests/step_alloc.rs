//! A free physics step allocates nothing (issue 20): the world's step far from walls, the
//! plume's step and a sensor read, after a warm-up. (A step through rapier's pipeline, near a
//! wall, allocates inside rapier: 5 times a step, measured here.) Its own test binary: the
//! counting allocator is global.
use std::path::Path;

use cpt_arena::arena::Arena;
use cpt_arena::plume::Plume;
use cpt_arena::robot::{BodyVelocity, Robot};
use cpt_arena::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn world_and_plume_steps_do_not_allocate() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("arenas/robot-open.toml")).unwrap();
    let arena = Arena::from_toml_str(&text, "robot-open.toml").unwrap();
    let robot = Robot::load(root.join("robots/mecanum.urdf")).unwrap();
    let mut world = World::new(&arena, &robot, arena.starts[0]).unwrap();
    // Slowly forward and turning: a circle inside the open field, every step free.
    world.command(BodyVelocity::new(0.03, 0.0, 0.2));
    let mut plume = Plume::new(&arena, ChaCha8Rng::seed_from_u64(3));
    let dt = arena.steps.plume_s;
    // Warm up: rapier sizes its buffers, the plume's filament arrays reach their steady size.
    for _ in 0..2000 {
        world.step();
        plume.step(dt);
    }
    let free_before = world.free_steps();
    let before = allocations();
    let mut acc = 0.0;
    for _ in 0..2000 {
        world.step();
        plume.step(dt);
        let (x, y) = world.sensor_position();
        acc += plume.concentration_ppm(x, y);
    }
    let after = allocations();
    assert!(acc.is_finite());
    let free = world.free_steps() - free_before;
    assert_eq!(free, 2000);
    assert_eq!(after - before, 0, "allocations during 2000 free steps");
}
