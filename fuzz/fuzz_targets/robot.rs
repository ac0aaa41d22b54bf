//! The URDF and robot TOML loaders. Input: robot TOML, a NUL byte, then URDF text.
#![no_main]
use cpt_arena::robot::{Robot, RobotParams};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (toml, urdf) = text.split_once('\0').unwrap_or((text, ""));
    let Ok(params) = RobotParams::from_toml_str(toml, Path::new("fuzz.toml")) else {
        return;
    };
    if let Ok(robot) =
        Robot::from_parts(urdf, Path::new("fuzz.urdf"), params, Path::new("fuzz.toml"))
    {
        let _ = robot.drive();
        let _ = robot.feedforward();
        let _ = robot.max_forward_speed_mps();
    }
});
