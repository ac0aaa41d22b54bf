//! P-Moth, the programmed silkworm moth [lit: Kanzaki 1992; docs/MODELS.md 9]: on a hit, surge; then
//! zigzag (pivot turns of 1.2, 1.9 and 2.1 s at about 1 rad/s, alternating, the first away from
//! the hit side); then loop (turn on the spot) until the next hit.
//!
//! With one sensor (the robot) a hit has no side. The paper's flowchart (figure 1c) does not say
//! which way the first zigzag turn goes then; a fixed first turn makes the strategy handed (in a
//! mirror-symmetric arena one wall start gets a different rate from the other), so the robot's
//! P-Moth draws the direction of its first turn per trial from its own random stream, and each
//! later hit alternates it as before.
//!
//! [`PMothMachine`] is the behaviour alone, at moth scale, shared by the robot controller
//! [`PMoth`] and the synthetic moth of the training pipeline.
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::{Controller, ControllerSetup, Motion, Observation};
use crate::motion::BodyVelocity;
use crate::sensor::EdgeDetector;

/// P-Moth's timing and speeds, at moth scale.
#[derive(Debug, Clone, PartialEq)]
pub struct PMothParams {
    /// Surge duration after a hit [lit: 0.5 s].
    pub surge_s: f64,
    /// Surge speed [lit: 26 mm/s].
    pub surge_speed_mps: f64,
    /// Turn rate while curving toward the hit side during a surge (rad/s) \[ours].
    pub surge_curve_radps: f64,
    /// Pivot-turn rate of zigzag and loop [lit: about 1 rad/s].
    pub turn_rate_radps: f64,
    /// Durations of the zigzag's pivot turns [lit: 1.2, 1.9, 2.1 s].
    pub zigzag_s: [f64; 3],
    /// A hit is a rise of the sensor voltage by at least this much above its minimum over the
    /// last `hit_window_s` (robot; a rising edge as the paper counts them) \[ours].
    pub hit_rise_v: f64,
    /// Window of that minimum, s \[ours].
    pub hit_window_s: f64,
}

impl Default for PMothParams {
    fn default() -> Self {
        PMothParams {
            surge_s: 0.5,
            surge_speed_mps: 0.026,
            surge_curve_radps: 0.3,
            turn_rate_radps: 1.0,
            zigzag_s: [1.2, 1.9, 2.1],
            hit_rise_v: 0.03,
            hit_window_s: 0.5,
        }
    }
}

/// The phase P-Moth is in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PMothPhase {
    /// Before the first hit: P-Moth waits where it was placed (a silkworm moth at rest).
    Search,
    /// After a hit: forward at the surge speed, curving toward the hit side.
    Surge {
        /// Surge time left, s.
        remaining_s: f64,
    },
    /// After the surge: pivot turns in place, alternating direction.
    Zigzag {
        /// Index of the current turn in `zigzag_s` (0, 1 or 2).
        turn: usize,
        /// Time left in this turn, s.
        remaining_s: f64,
    },
    /// After the zigzag: turning on the spot until the next hit.
    Loop,
}

impl PMothPhase {
    /// The phase's name as written to trajectories (`search`, `surge`, `zigzag`, `loop`).
    pub fn label(&self) -> &'static str {
        match self {
            PMothPhase::Search => "search",
            PMothPhase::Surge { .. } => "surge",
            PMothPhase::Zigzag { .. } => "zigzag",
            PMothPhase::Loop => "loop",
        }
    }
}

/// The P-Moth state machine at moth scale: hits in, (forward speed, turn rate) out.
#[derive(Debug, Clone)]
pub struct PMothMachine {
    /// The timing and speeds it runs with.
    pub params: PMothParams,
    phase: PMothPhase,
    /// +1 turns left (counter-clockwise), -1 right: the side of the last hit (0 = unknown).
    hit_side: f64,
    /// Direction of the current pivot turn.
    turn_sign: f64,
}

impl PMothMachine {
    /// A machine in the `Search` phase (at rest until the first hit).
    pub fn new(params: PMothParams) -> Self {
        PMothMachine {
            params,
            phase: PMothPhase::Search,
            hit_side: 0.0,
            turn_sign: 1.0,
        }
    }

    /// The same machine whose first side-less hit starts the zigzag turning `sign` (+1 left,
    /// counter-clockwise; -1 right); later side-less hits alternate.
    pub fn with_first_turn(mut self, sign: f64) -> Self {
        self.turn_sign = if sign < 0.0 { 1.0 } else { -1.0 };
        self
    }

    /// The current phase.
    pub fn phase(&self) -> PMothPhase {
        self.phase
    }

    /// A hit, on the left (`Some(1.0)`), right (`Some(-1.0)`) or unknown side (`None`, one
    /// sensor): the surge restarts. With an unknown side the first zigzag turn alternates.
    pub fn hit(&mut self, side: Option<f64>) {
        match side {
            Some(s) => {
                self.hit_side = s.signum();
                self.turn_sign = -self.hit_side;
            }
            None => {
                self.hit_side = 0.0;
                self.turn_sign = -self.turn_sign;
            }
        }
        self.phase = PMothPhase::Surge {
            remaining_s: self.params.surge_s,
        };
    }

    /// Advances by `dt_s`; returns (forward speed m/s, turn rate rad/s) over that interval.
    pub fn advance(&mut self, dt_s: f64) -> (f64, f64) {
        let p = &self.params;
        let out = match self.phase {
            PMothPhase::Search => (0.0, 0.0),
            PMothPhase::Loop => (0.0, self.turn_sign * p.turn_rate_radps),
            PMothPhase::Surge { .. } => (p.surge_speed_mps, self.hit_side * p.surge_curve_radps),
            PMothPhase::Zigzag { .. } => (0.0, self.turn_sign * p.turn_rate_radps),
        };
        self.phase = match self.phase {
            PMothPhase::Surge { remaining_s } if remaining_s - dt_s > 1e-9 => PMothPhase::Surge {
                remaining_s: remaining_s - dt_s,
            },
            PMothPhase::Surge { .. } => PMothPhase::Zigzag {
                turn: 0,
                remaining_s: p.zigzag_s[0],
            },
            PMothPhase::Zigzag { turn, remaining_s } if remaining_s - dt_s > 1e-9 => {
                PMothPhase::Zigzag {
                    turn,
                    remaining_s: remaining_s - dt_s,
                }
            }
            PMothPhase::Zigzag { turn, .. } if turn + 1 < p.zigzag_s.len() => {
                self.turn_sign = -self.turn_sign;
                PMothPhase::Zigzag {
                    turn: turn + 1,
                    remaining_s: p.zigzag_s[turn + 1],
                }
            }
            PMothPhase::Zigzag { .. } => {
                self.turn_sign = -self.turn_sign;
                PMothPhase::Loop
            }
            other => other,
        };
        out
    }
}

/// P-Moth on the robot: one sensor (so no hit side), speeds scaled by the displacement scale,
/// executed through the same feedforward loop. The motion for each period is the machine's mean
/// motion over that period, so surges and turns keep their lengths despite the 0.4 s ticks.
#[derive(Debug, Clone)]
pub struct PMoth {
    machine: PMothMachine,
    detector: EdgeDetector,
    speed_factor: f64,
    period_s: f64,
}

impl PMoth {
    /// A P-Moth controller with these moth-scale parameters (scaled to the robot at each reset).
    pub fn new(params: PMothParams) -> Self {
        let detector = EdgeDetector::new(params.hit_rise_v, 5);
        PMoth {
            machine: PMothMachine::new(params),
            detector,
            speed_factor: 1.0,
            period_s: 0.4,
        }
    }
}

impl Default for PMoth {
    fn default() -> Self {
        PMoth::new(PMothParams::default())
    }
}

impl Controller for PMoth {
    fn name(&self) -> &str {
        "pmoth"
    }
    fn reset(&mut self, setup: &ControllerSetup, mut rng: ChaCha8Rng) {
        let params = self.machine.params.clone();
        let window = (params.hit_window_s / setup.sensor_period_s)
            .round()
            .max(1.0) as usize;
        self.detector = EdgeDetector::new(params.hit_rise_v, window);
        let first_turn = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        self.machine = PMothMachine::new(params).with_first_turn(first_turn);
        self.speed_factor = setup.speed_factor();
        self.period_s = setup.control_period_s;
    }
    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        let mut hit = false;
        for &v in obs.samples_v {
            hit |= self.detector.push(v);
        }
        if hit {
            self.machine.hit(None);
        }
        let state = self.machine.phase().label();
        const SUBSTEPS: usize = 40;
        let dt = self.period_s / SUBSTEPS as f64;
        let (mut fwd, mut turn) = (0.0, 0.0);
        for _ in 0..SUBSTEPS {
            let (f, w) = self.machine.advance(dt);
            fwd += f / SUBSTEPS as f64;
            turn += w / SUBSTEPS as f64;
        }
        Motion::new(BodyVelocity::new(fwd * self.speed_factor, 0.0, turn), state)
    }
}
