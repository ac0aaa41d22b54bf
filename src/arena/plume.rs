//! The `[plume]` table of an arena file: the meander, filament and wake parameters of the
//! synthetic plume (MODELS.md sections 3 and 4). Every field has a documented default, so the
//! table (and any field in it) may be left out. Defaults suit the robot scale (a 1.8 m field at
//! 0.85 m/s); the wind-tunnel files override the meander and the dispersion.
use serde::{Deserialize, Serialize};

/// Plume parameters. Units are SI; each name carries its unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlumeConfig {
    /// Meander gain G of H(s) = G w^2 / (s^2 + 2 z w s + w^2), driven by unit white noise, in
    /// m s^-1/2. The lateral velocity's standard deviation is G sqrt(w / (4 z)).
    /// [ours: 0.04, about 3 cm/s, so the plume wanders a few centimetres over 1.5 m]
    pub meander_gain: f64,
    /// Damping ratio z of the meander filter. [ours: 0.7]
    pub meander_damping: f64,
    /// Natural angular frequency w of the meander filter, rad/s. [ours: 1.0]
    pub meander_omega_radps: f64,
    /// Filaments released per second while the valve is open. [ours: 100]
    pub release_rate_per_s: f64,
    /// Amount Q carried by one filament, ppm m^3 (the integral of its concentration over space).
    /// [ours: 0.02, so that the sensor sees a few hundred ppm near the source]
    pub amount_ppm_m3: f64,
    /// Filament radius at release, m. [ours: 5 mm, the glass tube]
    pub initial_radius_m: f64,
    /// Centre-line-relative diffusivity D of each filament's random walk, m^2/s.
    /// [ours: 0.002, a plume half-width of about 0.1 m at 1.5 m downwind]
    pub diffusivity_m2ps: f64,
    /// Radius growth rate gamma in R^2 = R0^2 + gamma t, m^2/s. [lit: 1e-3]
    pub growth_m2ps: f64,
    /// A filament is removed once its peak concentration falls below this, ppm. [ours: 0.05]
    pub removal_floor_ppm: f64,
    /// Extra mixing in an obstacle's wake: the added diffusivity on the wake's centre line just
    /// behind the obstacle, as a fraction of (free-stream speed x obstacle radius a); Gaussian
    /// across the wake (standard deviation 1.25 a), falling linearly to zero at its end.
    /// [ours: 0.2]
    pub wake_mixing: f64,
    /// Length of an obstacle's wake, in obstacle diameters. [ours: 6]
    pub wake_length_diameters: f64,
    /// In a walled field, the flow's wall-normal component falls linearly to zero within this
    /// fraction of the field's cross-stream width from a side wall. [ours: 0.1]
    pub wall_layer_fraction: f64,
}

impl Default for PlumeConfig {
    fn default() -> Self {
        PlumeConfig {
            meander_gain: 0.04,
            meander_damping: 0.7,
            meander_omega_radps: 1.0,
            release_rate_per_s: 100.0,
            amount_ppm_m3: 0.02,
            initial_radius_m: 0.005,
            diffusivity_m2ps: 0.002,
            growth_m2ps: 1.0e-3,
            removal_floor_ppm: 0.05,
            wake_mixing: 0.2,
            wake_length_diameters: 6.0,
            wall_layer_fraction: 0.1,
        }
    }
}

impl PlumeConfig {
    /// Checks every value; on error returns (field path such as `plume.diffusivity_m2ps`, problem).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let check = |name: &str, v: f64, zero_ok: bool, max: f64| -> Result<(), (String, String)> {
            let field = format!("plume.{name}");
            if !v.is_finite() {
                return Err((field, format!("must be a finite number, got {v}")));
            }
            if v < 0.0 || (!zero_ok && v == 0.0) {
                let what = if zero_ok {
                    "must not be negative"
                } else {
                    "must be positive"
                };
                return Err((field, format!("{what}, got {v}")));
            }
            if v > max {
                return Err((field, format!("{v} is larger than the supported {max}")));
            }
            Ok(())
        };
        check("meander_gain", self.meander_gain, true, 10.0)?;
        check("meander_damping", self.meander_damping, false, 100.0)?;
        check(
            "meander_omega_radps",
            self.meander_omega_radps,
            false,
            100.0,
        )?;
        check(
            "release_rate_per_s",
            self.release_rate_per_s,
            false,
            10_000.0,
        )?;
        check("amount_ppm_m3", self.amount_ppm_m3, false, 1.0e6)?;
        check("initial_radius_m", self.initial_radius_m, false, 10.0)?;
        check("diffusivity_m2ps", self.diffusivity_m2ps, true, 10.0)?;
        check("growth_m2ps", self.growth_m2ps, true, 10.0)?;
        check("removal_floor_ppm", self.removal_floor_ppm, false, 1.0e6)?;
        check("wake_mixing", self.wake_mixing, true, 10.0)?;
        check(
            "wake_length_diameters",
            self.wake_length_diameters,
            true,
            1000.0,
        )?;
        check("wall_layer_fraction", self.wall_layer_fraction, false, 0.5)?;
        let peak0 = self.amount_ppm_m3
            / ((2.0 * std::f64::consts::PI).powf(1.5) * self.initial_radius_m.powi(3));
        if peak0 <= self.removal_floor_ppm {
            return Err((
                "plume.removal_floor_ppm".into(),
                format!(
                    "{} ppm is above a new filament's peak ({peak0:.3} ppm): every filament would be removed at birth",
                    self.removal_floor_ppm
                ),
            ));
        }
        Ok(())
    }

    /// The meander's stationary lateral-velocity standard deviation, m/s.
    pub fn meander_std_mps(&self) -> f64 {
        self.meander_gain * (self.meander_omega_radps / (4.0 * self.meander_damping)).sqrt()
    }

    /// Radius (m) at which a filament's peak concentration falls to the removal floor.
    pub fn removal_radius_m(&self) -> f64 {
        (self.amount_ppm_m3 / ((2.0 * std::f64::consts::PI).powf(1.5) * self.removal_floor_ppm))
            .cbrt()
    }

    /// Age (s) at which a filament's peak concentration falls to the removal floor
    /// (infinite when filaments do not grow).
    pub fn max_age_s(&self) -> f64 {
        let r3 =
            self.amount_ppm_m3 / ((2.0 * std::f64::consts::PI).powf(1.5) * self.removal_floor_ppm);
        let r2 = r3.powf(2.0 / 3.0);
        if self.growth_m2ps > 0.0 {
            ((r2 - self.initial_radius_m.powi(2)) / self.growth_m2ps).max(0.0)
        } else {
            f64::INFINITY
        }
    }
}
