//! The recording CSV reader. Input: one byte giving the expected sensor count, then the CSV.
#![no_main]
use cpt_arena::dataset::recording::Recording;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let _ = Recording::parse_csv(
        text,
        Path::new("fuzz.csv"),
        usize::from(n % 64),
        "fuzz-arena",
    );
});
