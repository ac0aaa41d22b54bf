//! The array-record CSV reader (`tunnel --record ENV=FILE`). Input: one byte choosing the
//! expected sensor count (even: the tunnel array's own, so that valid records reach the
//! odour fits; odd: any count below 64), then the CSV. A record that parses, and whose volts
//! the arena's sensors can read, is interpolated as the tunnel does (the mean field, then the
//! window fits), and its fields must give finite volts.
#![no_main]
use std::path::Path;
use std::sync::OnceLock;

use cpt_arena::arena::Arena;
use cpt_arena::dataset::interp::InterpOptions;
use cpt_arena::dataset::recording::ArrayRecord;
use cpt_arena::odour::{MeanField, ReplayField};
use cpt_arena::trial::OdourField;
use libfuzzer_sys::fuzz_target;

fn arena() -> &'static (Arena, Vec<(f64, f64)>) {
    static ARENA: OnceLock<(Arena, Vec<(f64, f64)>)> = OnceLock::new();
    ARENA.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../arenas/tunnel-open.toml");
        let arena = Arena::load(&path).expect("the shipped tunnel arena loads");
        let array = arena
            .sensor_array
            .as_ref()
            .expect("the tunnel has an array")
            .with_wall_rows([arena.field.y_min_m, arena.field.y_max_m]);
        let positions = array.positions();
        (arena, positions)
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let (arena, positions) = arena();
    let sensors = if n % 2 == 0 {
        positions.len()
    } else {
        usize::from(n % 64)
    };
    let file = Path::new("fuzz.csv");
    let Ok(record) = ArrayRecord::parse_csv(text, file, sensors, &arena.name) else {
        return;
    };
    if sensors != positions.len() || record.check_against(file, arena).is_err() {
        return;
    }
    let opts = InterpOptions::default();
    if let Ok(mean) = MeanField::of(positions, &record, &opts) {
        let v = mean.volts(0.0, 0.5, 0.0);
        assert!(v.is_finite(), "the mean field gave {v} V");
    }
    if record.len() <= 64
        && let Ok(replay) = ReplayField::fit(positions, &record, &opts)
    {
        for t in [0.0, 0.5, 3.0] {
            let v = replay.volts(t, 0.5, 0.0);
            assert!(v.is_finite(), "the replayed field gave {v} V at {t} s");
        }
    }
});
