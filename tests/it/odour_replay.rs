//! The odour of the paper's simulation experiment (issue 14): the tunnel's 9 x 5 array records
//! the synthetic plume; replayed, its interpolation returns each sensor's own value at the
//! sensor, a record read back from its CSV replays exactly as the live record, and the point
//! agent senses it.
use std::path::PathBuf;

use cpt_arena::arena::Arena;
use cpt_arena::controller::PMoth;
use cpt_arena::dataset::ArrayRecord;
use cpt_arena::dataset::interp::InterpOptions;
use cpt_arena::odour::{MeanField, ReplayField, record_array};
use cpt_arena::trial::{OdourField, PointAgent};
use cpt_arena::trial::{Sensing, TrialOptions, TrialSeeds, run_point_trial};

fn tunnel() -> Arena {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("arenas/tunnel-open.toml");
    Arena::load(path).unwrap()
}

/// The tunnel's array with its rows under the walls.
fn replay_array(arena: &Arena) -> cpt_arena::sensor::SensorArrayConfig {
    arena
        .sensor_array
        .as_ref()
        .unwrap()
        .with_wall_rows([arena.field.y_min_m, arena.field.y_max_m])
}

fn recorded(seconds: f64) -> (Arena, Vec<(f64, f64)>, ArrayRecord) {
    let arena = tunnel();
    let array = replay_array(&arena);
    let record = record_array(&arena, &array, 11, seconds);
    (arena, array.positions(), record)
}

#[test]
fn the_replay_array_is_nine_by_five_with_rows_under_the_walls() {
    let array = replay_array(&tunnel());
    assert_eq!(array.x_m.len(), 9);
    assert_eq!(array.y_m, vec![-0.10, -0.05, 0.0, 0.05, 0.10]);
    assert_eq!(array.len(), 45);
}

#[test]
fn the_record_has_a_frame_every_fifteenth_of_a_second_and_sees_the_pulses() {
    let (arena, positions, record) = recorded(10.0);
    assert_eq!(record.n_sensors, 45);
    assert_eq!(record.len(), 151, "frames 0..=150 in 10 s at 15 Hz");
    assert!((record.t_s[15] - 1.0).abs() < 0.006, "{}", record.t_s[15]);
    let vcc = 5.0;
    assert!(record.volts.iter().all(|v| (0.0..=vcc).contains(v)));
    // The centre-line sensor nearest the source (x = 0.05, y = 0) rises above clean air.
    let k = positions
        .iter()
        .position(|&(x, y)| (x - 0.05).abs() < 1e-9 && y.abs() < 1e-9)
        .unwrap();
    let trace: Vec<f64> = (0..record.len())
        .map(|f| record.frame_volts(f)[k])
        .collect();
    let clean = trace[0];
    assert!(
        trace.iter().any(|v| *v > clean + 0.2),
        "no pulse at (0.05, 0)"
    );
    let _ = arena;
}

#[test]
fn at_a_sensor_the_interpolation_returns_that_sensor_and_a_file_replays_as_memory() {
    let (_, positions, record) = recorded(3.0);
    let opts = InterpOptions::default();
    let replay = ReplayField::fit(&positions, &record, &opts).unwrap();
    for f in [0, 7, 20, record.len() - 1] {
        let t = record.t_s[f];
        for (i, &(x, y)) in positions.iter().enumerate() {
            let want = record.frame_volts(f)[i];
            let got = replay.volts(t + 0.01, x, y);
            assert!(
                (got - want).abs() < 1e-6,
                "frame {f}, sensor {i}: {got} vs {want}"
            );
        }
    }
    // Written and read back, the record replays bit for bit.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("array.csv");
    record.write_csv(&path).unwrap();
    let back = ArrayRecord::read_csv(&path, 45, "tunnel-open").unwrap();
    assert_eq!(back.volts, record.volts);
    let again = ReplayField::fit(&positions, &back, &opts).unwrap();
    for k in 0..200 {
        let t = 0.013 * k as f64;
        let (x, y) = (0.02 + 0.0025 * k as f64, -0.1 + 0.001 * k as f64);
        assert_eq!(again.volts(t, x, y), replay.volts(t, x, y), "t {t}");
    }
    // The mean map returns each sensor's mean at the sensor.
    let mean = MeanField::of(&positions, &record, &opts).unwrap();
    for (i, &(x, y)) in positions.iter().enumerate() {
        assert!((mean.volts(0.0, x, y) - mean.means_v[i]).abs() < 1e-6);
    }
}

#[test]
fn the_point_agent_senses_a_replayed_record_deterministically() {
    let (mut arena, positions, record) = recorded(20.0);
    arena.time_limit_s = 20.0;
    let replay = ReplayField::fit(&positions, &record, &InterpOptions::default()).unwrap();
    let options = TrialOptions {
        start_index: 0,
        displacement_scale: 1.0,
        record_trajectory: true,
    };
    let seeds = TrialSeeds {
        environment: 1,
        controller: 2,
    };
    let run = || {
        run_point_trial(
            &arena,
            &PointAgent::default(),
            Sensing::Field(&replay),
            &mut PMoth::default(),
            seeds,
            &options,
        )
        .unwrap()
    };
    let a = run();
    assert_eq!(a, run());
    assert!(a.trajectory.len() > 100);
    let (lo, hi) = a
        .trajectory
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| {
            (l.min(r.volts), h.max(r.volts))
        });
    assert!(hi > lo, "the agent sensed a constant {lo} V");
}
