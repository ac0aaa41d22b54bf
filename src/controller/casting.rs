//! Casting [paper 5.1; lit: Lochmatter and Martinoli]: move upwind at the casting angle beta to
//! the wind while in the plume; once it is lost, go on for d_lost, then move crosswind back until
//! the plume is hit again, and head upwind at beta on the other side. The side of the first
//! cast (and of the first search leg) is drawn per trial from the controller's own stream: the
//! paper does not give it, and a fixed one makes the strategy handed.
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::{Controller, ControllerSetup, Motion, Observation};
use crate::motion::BodyVelocity;
use crate::sensor::EdgeDetector;

/// Casting parameters at moth scale.
#[derive(Debug, Clone, PartialEq)]
pub struct CastingParams {
    /// Angle to the upwind direction [ours: 45 degrees; the paper does not state it].
    pub beta_rad: f64,
    /// Distance travelled after losing the plume before turning crosswind [paper: 12 mm].
    pub d_lost_m: f64,
    /// Walking speed at moth scale [ours: the surge speed, 26 mm/s].
    pub speed_mps: f64,
    /// In the plume when, during a tick, the sensor voltage rises at least this much above its
    /// minimum over the last `hit_window_s` \[ours].
    pub hit_rise_v: f64,
    /// Window of that minimum, s \[ours].
    pub hit_window_s: f64,
}

impl Default for CastingParams {
    fn default() -> Self {
        CastingParams {
            beta_rad: std::f64::consts::FRAC_PI_4,
            d_lost_m: 0.012,
            speed_mps: 0.026,
            hit_rise_v: 0.03,
            hit_window_s: 0.5,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Never in the plume yet: sweep crosswind in legs that grow by d_lost each time, centred
    /// on the start, until the first hit.
    Search { leg: u32, along_m: f64 },
    /// In the plume, or lost for less than d_lost: upwind at side * beta.
    Upwind { since_lost_m: f64 },
    /// Lost for more than d_lost: crosswind toward -side.
    Cross,
}

/// Casting on the robot (posture held; directions from the wind frame).
#[derive(Debug, Clone)]
pub struct Casting {
    params: CastingParams,
    setup: Option<ControllerSetup>,
    phase: Phase,
    detector: EdgeDetector,
    /// +1: casting to the left of upwind, -1: to the right.
    side: f64,
    speed_mps: f64,
    d_lost_m: f64,
}

impl Casting {
    /// A casting controller with these parameters (scaled to the robot at each reset).
    pub fn new(params: CastingParams) -> Self {
        Casting {
            params,
            setup: None,
            phase: Phase::Search {
                leg: 0,
                along_m: 0.0,
            },
            detector: EdgeDetector::new(0.03, 5),
            side: 1.0,
            speed_mps: 0.0,
            d_lost_m: 0.0,
        }
    }

    /// Body velocity for a direction given in the wind frame as an angle from upwind.
    fn toward(&self, from_upwind_rad: f64) -> BodyVelocity {
        let setup = self.setup.as_ref().expect("reset before tick");
        let a = setup.upwind_body_rad + from_upwind_rad;
        BodyVelocity::new(self.speed_mps * a.cos(), self.speed_mps * a.sin(), 0.0)
    }
}

impl Default for Casting {
    fn default() -> Self {
        Casting::new(CastingParams::default())
    }
}

impl Controller for Casting {
    fn name(&self) -> &str {
        "casting"
    }
    fn reset(&mut self, setup: &ControllerSetup, mut rng: ChaCha8Rng) {
        self.speed_mps = self.params.speed_mps * setup.speed_factor();
        self.d_lost_m = self.params.d_lost_m * setup.displacement_scale;
        self.setup = Some(setup.clone());
        self.phase = Phase::Search {
            leg: 0,
            along_m: 0.0,
        };
        // The first cast's side, drawn per trial: a fixed side makes the strategy handed.
        self.side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let window = (self.params.hit_window_s / setup.sensor_period_s)
            .round()
            .max(1.0) as usize;
        self.detector = EdgeDetector::new(self.params.hit_rise_v, window);
    }
    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        let period = self
            .setup
            .as_ref()
            .expect("reset before tick")
            .control_period_s;
        let mut in_plume = false;
        for &v in obs.samples_v {
            in_plume |= self.detector.push(v);
        }
        self.phase = match (self.phase, in_plume) {
            (Phase::Search { .. } | Phase::Cross, true) => {
                // Reacquired: cast to the other side of the plume.
                self.side = -self.side;
                Phase::Upwind { since_lost_m: 0.0 }
            }
            (Phase::Upwind { .. }, true) => Phase::Upwind { since_lost_m: 0.0 },
            (Phase::Upwind { since_lost_m }, false) => {
                let d = since_lost_m + self.speed_mps * period;
                if d > self.d_lost_m {
                    Phase::Cross
                } else {
                    Phase::Upwind { since_lost_m: d }
                }
            }
            (Phase::Search { leg, along_m }, false) => {
                // Leg k runs (k + 1) d_lost from where leg k - 1 ended, alternating sides.
                let along = along_m + self.speed_mps * period;
                if along >= (leg + 1) as f64 * self.d_lost_m {
                    self.side = -self.side;
                    Phase::Search {
                        leg: leg + 1,
                        along_m: 0.0,
                    }
                } else {
                    Phase::Search {
                        leg,
                        along_m: along,
                    }
                }
            }
            (Phase::Cross, false) => Phase::Cross,
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        match self.phase {
            Phase::Search { .. } => Motion::new(self.toward(self.side * half_pi), "search"),
            Phase::Upwind { .. } => {
                Motion::new(self.toward(self.side * self.params.beta_rad), "upwind")
            }
            Phase::Cross => Motion::new(self.toward(-self.side * half_pi), "cross"),
        }
    }
}
