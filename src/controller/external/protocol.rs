//! The line protocol between the simulator and an external controller program, version
//! [`PROTOCOL_VERSION`] (JSON Lines: one JSON object per line, UTF-8, ended by `\n`; every
//! message has a `type`). The reference with an example of each message is in
//! [`crate::formats`] ("External controller protocol").
//!
//! Simulator to program: [`Hello`] (once, first), [`SamplesMsg`] (every control period, answered
//! by one [`CommandMsg`]), [`Hello`] again as `reset` (before every further trial on the same
//! program), `bye` (at the end). Program to simulator: `command` only.
use serde::{Deserialize, Serialize};

use crate::motion::BodyVelocity;

/// The protocol version this simulator speaks (in every `hello`).
pub const PROTOCOL_VERSION: u32 = 1;

/// What a program is told before a trial: the `hello` (first trial of a program) or `reset`
/// (every further trial) message. Units are SI; angles are radians counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// `hello` or `reset`.
    #[serde(rename = "type")]
    pub kind: String,
    /// [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// The simulator and its version, e.g. `cpt-arena 0.1.0`.
    pub simulator: String,
    /// The arena's `name`.
    pub arena: String,
    /// What moves: `robot` (the Mecanum robot) or `point` (the moth-scale point agent).
    pub body: String,
    /// The trial's index in its experiment (0, 1, 2, ...).
    pub trial: u64,
    /// A seed for the program's own randomness, drawn from the trial's controller stream: the
    /// same trial gets the same seed, so a program that uses only it is deterministic.
    pub seed: u64,
    /// Upwind in the body frame at the start (rad, counter-clockwise from the body's forward
    /// axis).
    pub upwind_body_rad: f64,
    /// Time between sensor samples, s [paper: 0.1].
    pub sample_period_s: f64,
    /// Time between commands, s [paper: 0.4].
    pub control_period_s: f64,
    /// Time over which a commanded displacement is executed, s (the control period on the
    /// robot).
    pub execution_s: f64,
    /// Body metres per moth metre: the factor the built-in controllers apply to a moth-scale
    /// displacement. A command is in body units; a program that thinks in moth units multiplies
    /// by it.
    pub displacement_scale: f64,
    /// The ADC's resolution, bits (counts run 0 ..= 2^bits - 1).
    pub adc_bits: u32,
    /// The ADC's reference, V: volts = counts x reference / 2^bits.
    pub adc_reference_v: f64,
}

/// A simulated time as the protocol writes it: rounded to the nanosecond, so that a sample at
/// 0.3 s reads `0.3`, not the `0.30000000000000004` that summing 0.1 s steps gives.
pub fn wire_time(t_s: f64) -> f64 {
    (t_s * 1e9).round() / 1e9
}

/// One sensor sample in a `samples` message.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleMsg {
    /// Simulated time of the sample, s (to the nanosecond, [`wire_time`]).
    pub t_s: f64,
    /// The ADC's reading in volts.
    pub volts: f64,
    /// The ADC's reading in counts.
    pub adc: u32,
}

/// The `samples` message: the samples since the last tick, oldest first (none at the tick at
/// t = 0), answered by one `command`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SamplesMsg {
    /// `samples`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Simulated time of the tick, s (to the nanosecond, [`wire_time`]).
    pub t_s: f64,
    /// The samples.
    pub samples: Vec<SampleMsg>,
}

/// The frame a command's vector is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// The body's own axes: x forward, y to the left.
    Body,
    /// The wind frame as the body was placed at the start: x downwind, y to the left of
    /// downwind (the GP model's frame); turned into the body frame with `upwind_body_rad`.
    Wind,
}

/// A displacement to cover over the hello's `execution_s`, m and rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Displacement {
    /// Along the frame's x, m.
    pub dx_m: f64,
    /// Along the frame's y, m.
    pub dy_m: f64,
    /// Turn, rad (counter-clockwise; default 0).
    #[serde(default)]
    pub dtheta_rad: f64,
}

/// The `command` message, the program's answer to `samples`: exactly one of `velocity` (held
/// until the next command) or `displacement` (covered over `execution_s`), in `frame`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandMsg {
    /// `command`.
    #[serde(rename = "type")]
    pub kind: String,
    /// `body` or `wind`.
    pub frame: Frame,
    /// A velocity: `vx_mps`, `vy_mps` (m/s) and `wz_radps` (rad/s, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<VelocityMsg>,
    /// A displacement over `execution_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<Displacement>,
    /// A label of the program's state (letters, digits, `_` and `-`, at most 24), written to
    /// trajectories and replays; default `external`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state: Option<String>,
}

/// A velocity in a `command`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocityMsg {
    /// Along the frame's x, m/s.
    pub vx_mps: f64,
    /// Along the frame's y, m/s.
    pub vy_mps: f64,
    /// Yaw rate, rad/s (counter-clockwise; default 0).
    #[serde(default)]
    pub wz_radps: f64,
}

/// The `bye` message: the program should exit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bye {
    /// `bye`.
    #[serde(rename = "type")]
    pub kind: String,
}

/// A command turned into a body velocity: the body frame, velocities as given, a displacement
/// over `execution_s`; `upwind_body_rad` turns the wind frame into the body's.
///
/// # Errors
/// A one-line reason when the command names neither or both of `velocity` and `displacement`,
/// or holds a number that is not finite.
pub fn to_body_velocity(
    cmd: &CommandMsg,
    upwind_body_rad: f64,
    execution_s: f64,
) -> Result<BodyVelocity, String> {
    let (x, y, w) = match (&cmd.velocity, &cmd.displacement) {
        (Some(v), None) => (v.vx_mps, v.vy_mps, v.wz_radps),
        (None, Some(d)) => (
            d.dx_m / execution_s,
            d.dy_m / execution_s,
            d.dtheta_rad / execution_s,
        ),
        (None, None) => {
            return Err("the command has neither `velocity` nor `displacement`".into());
        }
        (Some(_), Some(_)) => {
            return Err("the command has both `velocity` and `displacement`: give one".into());
        }
    };
    if !(x.is_finite() && y.is_finite() && w.is_finite()) {
        return Err(format!(
            "the command holds a number that is not finite ({x}, {y}, {w})"
        ));
    }
    let (bx, by) = match cmd.frame {
        Frame::Body => (x, y),
        Frame::Wind => {
            // Downwind in the body frame is upwind + pi.
            let a = upwind_body_rad + std::f64::consts::PI;
            let (s, c) = a.sin_cos();
            (c * x - s * y, s * x + c * y)
        }
    };
    Ok(BodyVelocity::new(bx, by, w))
}

/// Parses one line from the program as a `command`.
///
/// # Errors
/// A one-line reason naming what is wrong: not JSON (with NaN and Infinity named, which JSON
/// cannot hold), another message type, a missing or unknown field.
pub fn parse_command(line: &str) -> Result<CommandMsg, String> {
    // A field name or a type decoded from the line may hold a line break (`\n` in JSON).
    parse_command_text(line).map_err(|reason| crate::util::one_line(&reason))
}

fn parse_command_text(line: &str) -> Result<CommandMsg, String> {
    let shown = crate::util::excerpt(line.trim_end());
    let value: serde_json::Value = match serde_json::from_str(line) {
        Ok(v) => v,
        Err(e) => {
            let bad_number = ["NaN", "Infinity"].iter().any(|w| line.contains(w));
            return Err(if bad_number {
                format!(
                    "the reply holds NaN or Infinity, which JSON cannot hold (every number must be finite): `{shown}`"
                )
            } else {
                format!("the reply is not a JSON object ({e}): `{shown}`")
            });
        }
    };
    match value.get("type").and_then(|t| t.as_str()) {
        Some("command") => {}
        Some(other) => {
            return Err(format!(
                "expected a `command` in answer to `samples`, got type `{other}`: `{shown}`"
            ));
        }
        None => {
            return Err(format!(
                "the reply has no string `type` (expected {{\"type\":\"command\",...}}): `{shown}`"
            ));
        }
    }
    serde_json::from_value(value).map_err(|e| format!("a bad command ({e}): `{shown}`"))
}

/// A state label a program may give: letters, digits, `_` and `-`, 1 to 24 characters.
pub fn valid_state(label: &str) -> bool {
    (1..=24).contains(&label.len())
        && label
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wind_frame_displacement_upwind_becomes_the_body_velocity_toward_upwind() {
        // Upwind lies along the body's -x (the fan blows along the body's +x).
        let upwind = std::f64::consts::PI;
        let cmd = parse_command(
            r#"{"type":"command","frame":"wind","displacement":{"dx_m":-0.004,"dy_m":0.0}}"#,
        )
        .unwrap();
        let v = to_body_velocity(&cmd, upwind, 0.4).unwrap();
        assert!((v.vx_mps + 0.01).abs() < 1e-12, "{v:?}");
        assert!(v.vy_mps.abs() < 1e-12);
        // Left of downwind is the body's +y... turned by pi: -y.
        let cmd = parse_command(
            r#"{"type":"command","frame":"wind","velocity":{"vx_mps":0.0,"vy_mps":0.02}}"#,
        )
        .unwrap();
        let v = to_body_velocity(&cmd, std::f64::consts::FRAC_PI_2, 0.4).unwrap();
        // Upwind is the body's +y, so downwind is -y and its left is +x.
        assert!(
            (v.vx_mps - 0.02).abs() < 1e-12 && v.vy_mps.abs() < 1e-12,
            "{v:?}"
        );
    }

    #[test]
    fn bad_replies_are_named() {
        for (line, words) in [
            ("hello there", "not a JSON object"),
            (
                r#"{"type":"command","frame":"body","velocity":{"vx_mps":NaN,"vy_mps":0}}"#,
                "NaN",
            ),
            (r#"{"type":"ready"}"#, "got type `ready`"),
            (r#"{"frame":"body"}"#, "no string `type`"),
            (
                r#"{"type":"command","frame":"up","velocity":{"vx_mps":0,"vy_mps":0}}"#,
                "unknown variant",
            ),
            (
                r#"{"type":"command","frame":"body","velocity":{"vx":0,"vy_mps":0}}"#,
                "unknown field",
            ),
        ] {
            let e = parse_command(line).unwrap_err();
            assert!(e.contains(words), "{line}: {e}");
        }
        let neither = parse_command(r#"{"type":"command","frame":"body"}"#).unwrap();
        assert!(
            to_body_velocity(&neither, 0.0, 0.4)
                .unwrap_err()
                .contains("neither")
        );
    }

    #[test]
    fn state_labels_are_short_words() {
        assert!(valid_state("surge") && valid_state("cast-2") && valid_state("a_b"));
        assert!(!valid_state("") && !valid_state("has space") && !valid_state(&"x".repeat(25)));
    }
}
