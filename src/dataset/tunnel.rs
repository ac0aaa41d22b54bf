//! The wind tunnel's floor sensor array in simulation (MODELS.md 8.1): every sensor its own
//! MiCS5524 (MODELS.md 5) fed by the plume at its position and sampled at the array's rate
//! [paper: 100 Hz] with its own ADC noise.
use rand_chacha::ChaCha8Rng;

use crate::arena::SensorArrayConfig;
use crate::plume::Plume;
use crate::sensor::{Mics5524, SampleClock};

/// The simulated array: positions, sensor states and the latest sample of each sensor.
#[derive(Debug, Clone)]
pub struct SensorArray {
    positions: Vec<(f64, f64)>,
    sensors: Vec<Mics5524>,
    clock: SampleClock,
    last_sample_s: f64,
    time_s: f64,
    ppm: Vec<f64>,
    volts: Vec<f64>,
    rng: ChaCha8Rng,
}

impl SensorArray {
    /// An array in clean air; `rng` draws the ADC noise of all sensors.
    pub fn new(cfg: &SensorArrayConfig, rng: ChaCha8Rng) -> Self {
        let positions = cfg.positions();
        let n = positions.len();
        let sensor = Mics5524::new(cfg.sensor.clone());
        let clean = cfg.sensor.clean_air_volts();
        SensorArray {
            positions,
            sensors: vec![sensor; n],
            clock: SampleClock::new(cfg.sensor.sample_period_s),
            last_sample_s: 0.0,
            time_s: 0.0,
            ppm: vec![0.0; n],
            volts: vec![clean; n],
            rng,
        }
    }

    /// Sensor positions (x, y), metres.
    pub fn positions(&self) -> &[(f64, f64)] {
        &self.positions
    }

    /// Called once per plume step of `dt_s`, before the plume advances: when a sample is due,
    /// the sensors integrate the plume at their positions over the time since the last sample
    /// and are read.
    pub fn step(&mut self, dt_s: f64, plume: &Plume) {
        if self.clock.due_then_advance(dt_s) {
            let dt_sensor = self.time_s - self.last_sample_s;
            self.last_sample_s = self.time_s;
            plume.concentrations_ppm(&self.positions, &mut self.ppm);
            for ((s, &c), v) in self.sensors.iter_mut().zip(&self.ppm).zip(&mut self.volts) {
                if dt_sensor > 0.0 {
                    s.step(dt_sensor, c);
                }
                *v = s.sample(&mut self.rng);
            }
        }
        self.time_s += dt_s;
    }

    /// The latest sample of every sensor, volts.
    pub fn volts(&self) -> &[f64] {
        &self.volts
    }
}
