//! Controllers: what the robot does with its sensor samples (paper section 6.1, docs/MODELS.md 9).
//!
//! At every control tick (0.4 s on the paper's robot) a controller receives the sensor samples
//! taken since the last tick (10 Hz, in volts) and returns a body-frame motion for the next
//! period, which the feedforward loop executes. It knows what the arena states about the fan
//! (the upwind direction, in its own body frame, at the start) and nothing else about the world.
//! It owns its random stream, seeded by the trial runner from the controller seed, so two
//! controllers can face the same plume and a trial stays a pure function of its seeds.
//!
//! Built in: [`GpController`] (the data-driven model), [`RandomWalk`] (the floor), [`PMoth`] and
//! [`Casting`] (the paper's baselines), [`Upwind`] (the blind upwind control). Implement
//! [`Controller`] to bring your own.
use rand_chacha::ChaCha8Rng;

use crate::motion::{BodyVelocity, Rot2};

mod casting;
pub mod external;
mod gp;
mod kind;
mod pmoth;
mod random;
mod upwind;

pub use casting::{Casting, CastingParams};
pub use gp::{GP_INPUTS, GpController};
pub use kind::{ControllerKind, NoModel};
pub use pmoth::{PMoth, PMothMachine, PMothParams, PMothPhase};
pub use random::{RandomWalk, RandomWalkParams};
pub use upwind::{Upwind, UpwindParams};

/// Moth-scale time over which the training displacement is measured: 3 camera frames at 15 Hz
/// (x_t - x_t-3) [paper 4.3].
pub const MOTH_WINDOW_S: f64 = 3.0 / 15.0;

/// The silkworm moth's top walking speed, m/s [lit: 0.023, Loudon and Koehl 2000, J. Exp. Biol.
/// 203:2977, "walking at top speed (0.023 m s-1)"].
pub const MOTH_TOP_SPEED_MPS: f64 = 0.023;

/// The displacement scale (body metres per moth metre) derived from moth and robot speeds
/// [paper 6.1: the displacements "were scaled according to the real environment"]: the moth's
/// top walking speed ([`MOTH_TOP_SPEED_MPS`]) becomes the body's top speed in every direction,
/// `body_speed_mps`, when a displacement over [`MOTH_WINDOW_S`] is executed over one control
/// period of `control_period_s` (the paper's robot: 0.4 s). So the moth's whole range of speeds
/// fits the robot's, in any direction it is asked to move, and faster draws of the GP's
/// N(mu, sigma) saturate the motors.
pub fn derived_displacement_scale(body_speed_mps: f64, control_period_s: f64) -> f64 {
    body_speed_mps * control_period_s / (MOTH_TOP_SPEED_MPS * MOTH_WINDOW_S)
}

/// What a controller is told once, before the first tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSetup {
    /// Time between ticks (s) [paper: 0.4 s].
    pub control_period_s: f64,
    /// Time between sensor samples (s) [paper: 0.1 s].
    pub sensor_period_s: f64,
    /// Upwind direction in the robot's body frame at the start (rad, counter-clockwise from
    /// the body's forward axis). The arena states the fan; the robot knows how it was placed.
    pub upwind_body_rad: f64,
    /// Body metres per moth metre. A moth displacement d over [`MOTH_WINDOW_S`] becomes S d
    /// executed over [`ControllerSetup::execution_s`], so moth speeds become body speeds times
    /// S * MOTH_WINDOW_S / execution_s (see [`ControllerSetup::speed_factor`]).
    pub displacement_scale: f64,
    /// Over what time a commanded displacement is executed.
    pub pace: Pace,
}

/// Over what time a body executes a displacement its controller asks for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pace {
    /// All of it within one control period: the paper's robot, which "goes to the target
    /// position" every 0.4 s control period [paper 6.1].
    #[default]
    PerControlPeriod,
    /// Over the moth time it spans ([`MOTH_WINDOW_S`], three 15 Hz frames): the body moves at
    /// the moth's own speed; with a one-frame control period (0.07 s, the paper's simulation)
    /// it moves about a third of each three-frame displacement per frame.
    MothSpeed,
}

impl ControllerSetup {
    /// The time over which a displacement is executed, s: the control period, or
    /// [`MOTH_WINDOW_S`] at [`Pace::MothSpeed`].
    pub fn execution_s(&self) -> f64 {
        match self.pace {
            Pace::PerControlPeriod => self.control_period_s,
            Pace::MothSpeed => MOTH_WINDOW_S,
        }
    }

    /// Factor from moth speeds (m/s) to body speeds (m/s) under the displacement scale and the
    /// pace.
    pub fn speed_factor(&self) -> f64 {
        self.displacement_scale * MOTH_WINDOW_S / self.execution_s()
    }

    /// Rotates a wind-frame vector (x downwind, y to the left of downwind) into the body frame.
    pub fn wind_to_body(&self, v: [f64; 2]) -> [f64; 2] {
        // Downwind in the body frame is upwind + pi.
        let (x, y) = Rot2::new(self.upwind_body_rad + std::f64::consts::PI).to_world(v[0], v[1]);
        [x, y]
    }
}

/// A displacement scale (robot metres per moth metre) that is not a finite positive number.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the displacement scale must be a positive number, got {0}")]
pub struct BadScale(pub f64);

/// Checks a displacement scale (robot metres per moth metre): the one rule every user of a
/// scale applies. Returns the scale when it is a finite positive number.
///
/// # Errors
/// [`BadScale`] holding the scale when it is zero, negative, NaN or infinite.
pub fn check_scale(scale: f64) -> Result<f64, BadScale> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(BadScale(scale))
    }
}

/// The samples a controller receives at one tick.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time of the tick since the trial started (s).
    pub t_s: f64,
    /// Sensor voltages sampled since the previous tick, oldest first (V).
    pub samples_v: &'a [f64],
}

/// A body-frame motion for the next control period, with a label of the controller's state
/// (written to trajectories and used to colour plots).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The body-frame velocity to hold over the next control period.
    pub velocity: BodyVelocity,
    /// Label of the controller's state (e.g. `surge`, `zigzag`).
    pub state: &'static str,
    /// Seconds after the tick at which the body takes the command up; the previous one holds
    /// until then. 0 for every built-in controller; a `--realtime` external program's link
    /// latency and reply time.
    pub delay_s: f64,
}

impl Motion {
    /// A motion from a velocity and a state label, taken up at once.
    pub fn new(velocity: BodyVelocity, state: &'static str) -> Self {
        Motion {
            velocity,
            state,
            delay_s: 0.0,
        }
    }
    /// Standing still (zero velocity), with a state label.
    pub fn stop(state: &'static str) -> Self {
        Motion::new(BodyVelocity::default(), state)
    }
}

/// Why a controller could not answer a tick: the trial ends with outcome `controller_error`
/// and this reason (an external program that exited, crashed, printed what is not a command or
/// was silent past its reply timeout).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ControllerFailure {
    /// Simulated time of the tick that failed, s.
    pub t_s: f64,
    /// What went wrong, in one line.
    pub reason: String,
    /// What the program wrote on its standard error during the trial (its last lines), when it
    /// has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr: Option<String>,
}

/// A plume-tracing strategy. Implement it in your own crate to run your strategy through the
/// trial runner, batches, sweeps and comparisons.
pub trait Controller: Send {
    /// Short name used in reports (`gp`, `pmoth`, ...).
    fn name(&self) -> &str;
    /// Called once before the first tick of every trial. `rng` is this trial's controller stream.
    fn reset(&mut self, setup: &ControllerSetup, rng: ChaCha8Rng);
    /// Called every control period with the samples since the last tick.
    fn tick(&mut self, obs: &Observation<'_>) -> Motion;
    /// [`Controller::tick`] for a controller that can fail (an external program): the trial
    /// runner calls this one, and a failure ends the trial as `controller_error`. The default
    /// never fails.
    ///
    /// # Errors
    /// [`ControllerFailure`] when the controller cannot answer.
    fn try_tick(&mut self, obs: &Observation<'_>) -> Result<Motion, ControllerFailure> {
        Ok(self.tick(obs))
    }
    /// Told the trial's index in its experiment before [`Controller::reset`] (an external
    /// program hears it in its `hello`). The default ignores it.
    fn set_trial_index(&mut self, _index: u64) {}
}

#[cfg(test)]
mod tests;
