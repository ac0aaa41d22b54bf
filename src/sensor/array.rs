//! The wind tunnel's floor sensor array (docs/MODELS.md sections 5 and 8): its configuration
//! (`[sensor_array]` of an arena file), a grid of MiCS5524 sensors, each its own instance of the
//! `[sensor_array.sensor]` parameters sampled at the array's own rate [paper: 27 sensors, 9 x 3
//! at 50 mm, 100 Hz], and the simulated array ([`SensorArray`]): every sensor fed by the plume at
//! its position, with its own ADC noise.
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Mics5524, Mics5524Params, SampleClock};

/// What the array's sensors sit in: a concentration at any point (the plume implements it).
pub trait ConcentrationField {
    /// The concentration at every point of `points` (x, y in metres), ppm, written into `out`.
    fn concentrations_ppm(&self, points: &[(f64, f64)], out: &mut [f64]);
}

/// The sensor array's grid and sensor model. Sensors are numbered x-major, y inner, as the
/// paper lists them: `s00 = (x_m[0], y_m[0])`, `s01 = (x_m[0], y_m[1])`, ...
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorArrayConfig {
    /// Grid x positions, metres (world frame).
    pub x_m: Vec<f64>,
    /// Grid y positions, metres (world frame).
    pub y_m: Vec<f64>,
    /// The MiCS5524 model of every sensor; `sample_period_s` is the array's sampling period
    /// [paper: 0.01 s = 100 Hz].
    #[serde(default = "default_array_sensor")]
    pub sensor: Mics5524Params,
}

fn default_array_sensor() -> Mics5524Params {
    Mics5524Params {
        sample_period_s: 0.01,
        ..Mics5524Params::default()
    }
}

impl SensorArrayConfig {
    /// Number of sensors (grid x count times grid y count).
    pub fn len(&self) -> usize {
        self.x_m.len() * self.y_m.len()
    }

    /// True when the grid has no sensor (never after validation).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sensor positions (x, y) in metres, in the order of the recording's columns `s00..`.
    pub fn positions(&self) -> Vec<(f64, f64)> {
        self.x_m
            .iter()
            .flat_map(|&x| self.y_m.iter().map(move |&y| (x, y)))
            .collect()
    }

    /// The same grid with a row of sensors under each of the side walls at `walls_y_m` (the
    /// field's `y_min_m` and `y_max_m`, where the grid has none yet): the paper's 9 x 5 array of
    /// the simulation experiment, "additional sensors installed under the walls for the CPT
    /// agent's initial positions" [paper 5.1].
    pub fn with_wall_rows(&self, walls_y_m: [f64; 2]) -> SensorArrayConfig {
        let mut y_m = self.y_m.clone();
        for wall in walls_y_m {
            if !y_m.iter().any(|y| (y - wall).abs() < 1e-9) {
                y_m.push(wall);
            }
        }
        y_m.sort_by(f64::total_cmp);
        SensorArrayConfig {
            y_m,
            ..self.clone()
        }
    }

    /// Column names `s00, s01, ...` (two digits; three from 100 sensors on).
    pub fn column_names(&self) -> Vec<String> {
        let width = if self.len() > 100 { 3 } else { 2 };
        (0..self.len()).map(|i| format!("s{i:0width$}")).collect()
    }

    /// Checks the grid and the sensor model; `(field, problem)` on failure.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.x_m.is_empty() || self.y_m.is_empty() {
            return Err((
                "sensor_array".into(),
                "needs at least one x_m and one y_m position".into(),
            ));
        }
        if self.len() > 1000 {
            return Err((
                "sensor_array".into(),
                format!("{} sensors: more than the 1000 supported", self.len()),
            ));
        }
        for (name, v) in [("x_m", &self.x_m), ("y_m", &self.y_m)] {
            for (i, p) in v.iter().enumerate() {
                if !p.is_finite() {
                    return Err((
                        format!("sensor_array.{name}[{i}]"),
                        format!("must be a finite number, got {p}"),
                    ));
                }
                if i > 0 && *p <= v[i - 1] {
                    return Err((
                        format!("sensor_array.{name}[{i}]"),
                        format!("positions must increase, got {} after {}", p, v[i - 1]),
                    ));
                }
            }
        }
        self.sensor
            .validate()
            .map_err(|(f, p)| (format!("sensor_array.sensor.{f}"), p))
    }
}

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
    pub fn step(&mut self, dt_s: f64, plume: &impl ConcentrationField) {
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
