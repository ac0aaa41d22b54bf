//! Physics steps per second for the robot in `robot-open` and `robot-obstacle`, against a bare
//! rapier2d world with the same dynamic body and static colliders but no wheel model (the
//! baseline, measured in the same run). Run: `cargo bench --bench physics`.
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rapier2d::prelude::*;

use cpt_arena::arena::Arena;
use cpt_arena::robot::{BodyVelocity, Robot};
use cpt_arena::world::World;

const STEPS: u64 = 1000;

fn load(name: &str) -> Arena {
    Arena::load(Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("arenas/{name}.toml"))).unwrap()
}

fn bench(c: &mut Criterion) {
    let robot =
        Robot::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/mecanum.urdf")).unwrap();
    let mut group = c.benchmark_group("physics_steps");
    group.throughput(Throughput::Elements(STEPS));

    group.bench_function("bare_rapier_box", |b| {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = 0.005;
        world.insert_collider(
            ColliderBuilder::ball(0.05).translation(Vector::new(0.75, 0.0)),
            None,
        );
        let (body, _) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(1.5, 0.0))
                .ccd_enabled(true)
                .can_sleep(false),
            ColliderBuilder::cuboid(0.1, 0.11),
        );
        b.iter(|| {
            for _ in 0..STEPS {
                world.bodies[body].set_linvel(Vector::new(-0.1, 0.0), true);
                world.step();
            }
        })
    });
    for name in ["robot-open", "robot-obstacle"] {
        let arena = load(name);
        group.bench_function(format!("robot_{name}"), |b| {
            let mut world = World::new(&arena, &robot, arena.starts[0]).unwrap();
            world.command(BodyVelocity::new(0.05, 0.02, 0.0));
            b.iter(|| {
                for _ in 0..STEPS {
                    world.step();
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
