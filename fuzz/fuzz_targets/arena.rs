//! The arena TOML loader: any text is either refused with a typed error or gives an arena that
//! the plume can be built from and stepped (validation promises the core can trust it).
#![no_main]
use cpt_arena::arena::Arena;
use cpt_arena::plume::Plume;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(arena) = Arena::from_toml_str(text, "fuzz.toml") {
        // Round trip: what we write, we read back.
        let again = arena.to_toml_string();
        Arena::from_toml_str(&again, "fuzz-again.toml").expect("a valid arena round-trips");
        let mut plume = Plume::from_seed(&arena, 1);
        for _ in 0..3 {
            plume.step(0.05);
        }
        let _ = plume.concentration_ppm(0.0, 0.0);
    }
});
