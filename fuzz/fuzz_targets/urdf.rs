//! The URDF loader alone (issue 18): the shipped robot TOML, so every input reaches the XML
//! parser, the nesting-depth pre-scan, the attribute parsing and the geometry checks. Input:
//! URDF text.
#![no_main]
use cpt_arena::robot::{Robot, RobotParams};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

const PARAMS: &str = include_str!("../../robots/mecanum.toml");

fuzz_target!(|data: &[u8]| {
    let Ok(urdf) = std::str::from_utf8(data) else {
        return;
    };
    let params = RobotParams::from_toml_str(PARAMS, Path::new("mecanum.toml"))
        .expect("the shipped robot TOML loads");
    if let Ok(robot) = Robot::from_parts(
        urdf,
        Path::new("fuzz.urdf"),
        params,
        Path::new("mecanum.toml"),
    ) {
        let _ = robot.drive();
        let _ = robot.feedforward();
        let _ = robot.max_omnidirectional_speed_mps();
    }
});
