//! The replay reader (`view` of a run or a recorded batch: `replay.json`). Any input that
//! parses and passes the format's checks is drawn into a page without a panic.
#![no_main]
use std::path::Path;

use cpt_arena::view::{parse_replay, replay_page};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(replay) = parse_replay(text, Path::new("replay.json")) {
        let page = replay_page(&replay);
        assert!(page.starts_with("<!DOCTYPE html>"), "not a page");
    }
});
