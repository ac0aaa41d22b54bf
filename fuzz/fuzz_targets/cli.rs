//! The command-line parser. Input: arguments separated by NUL bytes.
#![no_main]
use clap::Parser;
use cpt_arena::cli::Cli;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let args = std::iter::once("cpt-arena").chain(text.split('\0'));
    let _ = Cli::try_parse_from(args);
});
