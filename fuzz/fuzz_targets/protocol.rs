//! The external controller protocol's parser of a program's replies (one JSON line each).
//! A reply that parses as a command is turned into a body velocity as the simulator does
//! (both frames, the displacement over the 0.4 s loop); whatever the line, the outcome is a
//! command with finite velocities or a one-line reason, never a panic.
#![no_main]
use cpt_arena::controller::external::protocol::{parse_command, to_body_velocity, valid_state};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(line) = std::str::from_utf8(data) else {
        return;
    };
    match parse_command(line) {
        Ok(cmd) => {
            if let Some(state) = &cmd.state {
                let _ = valid_state(state);
            }
            for upwind in [0.0, 1.0, -3.0] {
                if let Ok(v) = to_body_velocity(&cmd, upwind, 0.4) {
                    let (x, y, w) = (v.vx_mps, v.vy_mps, v.wz_radps);
                    assert!(
                        x.is_finite() && y.is_finite() && w.is_finite(),
                        "velocity ({x}, {y}, {w})"
                    );
                }
            }
        }
        Err(reason) => assert!(!reason.contains('\n'), "a reason of more than one line"),
    }
});
