//! The data-driven controller [paper 4.3, 6.1; docs/MODELS.md 7]: random walk until four samples
//! exist; then, every control period, the last four sensor values (C_t, C_t-1, C_t-2, C_t-3)
//! go through the GP model, a displacement (dx, dy) is drawn from N(mu, sigma) [paper eq. 4.5],
//! multiplied by the displacement scale, and executed as the velocity that covers it in one
//! period. The model speaks the wind frame (x downwind, y left of it), so the controller works
//! whatever the fan's direction: the arena's fan direction rotates the displacement into the
//! robot's frame.
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::random::RandomWalk;
use super::{Controller, ControllerSetup, Motion, Observation, RandomWalkParams};
use crate::gp::{GpModel, PredictScratch, Prediction};
use crate::motion::BodyVelocity;

/// Number of past samples the model reads [paper: four, 0.28 s of moth time].
pub const GP_INPUTS: usize = 4;

/// How many recent (input, prediction) pairs a controller keeps. The sensor's ADC quantises the
/// inputs (4.9 mV steps), so the same four values come back again and again (clean air above
/// all): a repeated input reuses its prediction, bit for bit, instead of computing it again.
const CACHE: usize = 32;

/// The GP controller. The model is shared (read-only) between trials and threads; each
/// controller has its own prediction buffers and random stream.
pub struct GpController {
    model: Arc<GpModel>,
    scratch: PredictScratch,
    setup: Option<ControllerSetup>,
    /// The last samples, newest last.
    history: Vec<f64>,
    input: [f64; GP_INPUTS],
    rng: ChaCha8Rng,
    random_speed_mps: f64,
    random: RandomWalkParams,
    /// Recent inputs (as bits) and their predictions; `next` is the slot to replace.
    cache: Vec<([u64; GP_INPUTS], Prediction)>,
    next: usize,
    hits: u64,
    queries: u64,
}

impl GpController {
    /// A controller for `model`, which must take [`GP_INPUTS`] inputs (checked by the caller
    /// against the robot's sensor and control clocks).
    pub fn new(model: Arc<GpModel>) -> Self {
        let scratch = model.scratch();
        GpController {
            model,
            scratch,
            setup: None,
            history: Vec::with_capacity(2 * GP_INPUTS),
            input: [0.0; GP_INPUTS],
            rng: rand::SeedableRng::seed_from_u64(0),
            random_speed_mps: 0.0,
            random: RandomWalkParams::default(),
            cache: Vec::with_capacity(CACHE),
            next: 0,
            hits: 0,
            queries: 0,
        }
    }

    /// (predictions reused, predictions asked for) since the controller was made.
    pub fn cache_hits(&self) -> (u64, u64) {
        (self.hits, self.queries)
    }

    /// The model's prediction at `self.input`, from the cache when the same input was asked
    /// for recently.
    fn predict(&mut self) -> Result<Prediction, crate::gp::GpError> {
        self.queries += 1;
        let key = self.input.map(f64::to_bits);
        if let Some((_, p)) = self.cache.iter().find(|(k, _)| *k == key) {
            self.hits += 1;
            return Ok(*p);
        }
        let p = self
            .model
            .predict_fast_with(&self.input, &mut self.scratch)?;
        if self.cache.len() < CACHE {
            self.cache.push((key, p));
        } else {
            self.cache[self.next] = (key, p);
            self.next = (self.next + 1) % CACHE;
        }
        Ok(p)
    }
}

impl Controller for GpController {
    fn name(&self) -> &str {
        "gp"
    }

    fn reset(&mut self, setup: &ControllerSetup, rng: ChaCha8Rng) {
        self.setup = Some(setup.clone());
        self.history.clear();
        self.rng = rng;
        self.random_speed_mps = self.random.speed_mps * setup.speed_factor();
    }

    fn tick(&mut self, obs: &Observation<'_>) -> Motion {
        self.history.extend_from_slice(obs.samples_v);
        if self.history.len() > GP_INPUTS {
            self.history.drain(..self.history.len() - GP_INPUTS);
        }
        if self.history.len() < GP_INPUTS {
            return Motion::new(
                RandomWalk::draw(&mut self.rng, self.random_speed_mps),
                "random",
            );
        }
        // c0 is the newest sample (t), c3 the oldest (t-3).
        for (k, v) in self.input.iter_mut().enumerate() {
            *v = self.history[GP_INPUTS - 1 - k];
        }
        let prediction = self.predict();
        let setup = self.setup.as_ref().expect("reset before tick");
        let Ok([dx, dy]) = prediction.map(|p| p.draw(&mut self.rng)) else {
            // A non-finite input: report it as a non-finite motion (the trial names the module).
            return Motion::new(BodyVelocity::new(f64::NAN, f64::NAN, 0.0), "gp");
        };
        let k = setup.displacement_scale / setup.execution_s();
        let v = setup.wind_to_body([dx * k, dy * k]);
        Motion::new(BodyVelocity::new(v[0], v[1], 0.0), "gp")
    }
}
