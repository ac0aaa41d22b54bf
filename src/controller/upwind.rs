//! The blind upwind drive: a control, not a strategy. It heads straight upwind whatever the
//! sensor reads, at the speed Casting walks upwind (the moth's surge speed, 26 mm/s at moth
//! scale, scaled to the body like every built-in controller). From a start straight downwind of
//! the source it may well succeed: a rate that it matches is earned by the start, not the odour.
use rand_chacha::ChaCha8Rng;

use super::{Controller, ControllerSetup, Motion, Observation};
use crate::motion::BodyVelocity;

/// Parameters of the blind upwind drive, at moth scale.
#[derive(Debug, Clone, PartialEq)]
pub struct UpwindParams {
    /// Walking speed at moth scale [ours: the surge speed of P-Moth and Casting, 26 mm/s].
    pub speed_mps: f64,
}

impl Default for UpwindParams {
    fn default() -> Self {
        UpwindParams { speed_mps: 0.026 }
    }
}

/// Straight upwind at a constant speed, posture held, the odour ignored.
#[derive(Debug, Clone)]
pub struct Upwind {
    params: UpwindParams,
    velocity: BodyVelocity,
}

impl Upwind {
    /// A blind upwind drive with these moth-scale parameters (scaled at each reset).
    pub fn new(params: UpwindParams) -> Self {
        Upwind {
            params,
            velocity: BodyVelocity::new(0.0, 0.0, 0.0),
        }
    }
}

impl Default for Upwind {
    fn default() -> Self {
        Upwind::new(UpwindParams::default())
    }
}

impl Controller for Upwind {
    fn name(&self) -> &str {
        "upwind"
    }
    fn reset(&mut self, setup: &ControllerSetup, _rng: ChaCha8Rng) {
        let speed = self.params.speed_mps * setup.speed_factor();
        let a = setup.upwind_body_rad;
        self.velocity = BodyVelocity::new(speed * a.cos(), speed * a.sin(), 0.0);
    }
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        Motion::new(self.velocity, "upwind")
    }
}
