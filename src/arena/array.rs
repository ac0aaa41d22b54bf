//! The wind tunnel's floor sensor array (`[sensor_array]`, MODELS.md sections 5 and 8): a grid of
//! MiCS5524 sensors, each its own instance of the `[sensor_array.sensor]` parameters, sampled at
//! the array's own rate [paper: 27 sensors, 9 x 3 at 50 mm, 100 Hz].
use serde::{Deserialize, Serialize};

use crate::sensor::Mics5524Params;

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
