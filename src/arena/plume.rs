//! The `[plume]` table of an arena file: the meander, filament and wake parameters of the
//! synthetic plume (docs/MODELS.md sections 3, 4 and 4b; the model is documented in
//! the `plume` module). Every field has a documented default, so the table (and any field in it)
//! may be left out. Defaults suit the robot scale (a 1.8 m field at 0.85 m/s, a fan-driven room
//! flow); the wind-tunnel files override the meander and the dispersion (a flow straightener).
//!
//! How the robot-scale defaults were chosen (issue 15): the source amount and the filament growth
//! are physical values; the meander and the puff break-up were then chosen so that robot-open,
//! sensed like the robot's MiCS5524 (10 Hz, noise, ADC; detection 0.03 V over clean air, P-Moth's
//! hit rule), shows the statistics of real plumes (docs/MODELS.md 4b: Mylne and Mason 1991; Murlis et
//! al. 1992; Gifford 1959): on-axis intermittency 0.3-0.6 at 0.75 and 1.5 m downwind, at most
//! 0.2 at 0.2 m off axis, a puff in 0.4-0.85 of the 1 s periods at 1.5 m with peak CV at least
//! 0.8, and an instantaneous centre scatter at least 1.5 times the instantaneous half-width.
//! Measured with `cargo run --release --example plume_stats`; never chosen from any
//! controller's success rate.
use serde::{Deserialize, Serialize};

/// Plume parameters. Units are SI; each name carries its unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlumeConfig {
    /// Meander gain G of H(s) = G w^2 / (s^2 + 2 z w s + w^2) [lit: Farrell et al. 2002], driven
    /// by unit white noise, in m s^-1/2: the lateral velocity at the source, carried downwind with
    /// the mean flow. Its standard deviation is G sqrt(w / (4 z)).
    /// [ours: 0.2, a standard deviation of 0.06 m/s, 7 % of the 0.85 m/s fan: with it the whole
    /// plume 1.5 m downwind scatters by 0.11 m, 3.9 times its instantaneous half-width, and 0.2 m
    /// off axis is above the detection level 11 % of the time (issue 15's targets); 0.08 m/s made
    /// the plume miss 1.5 m downwind too often (a puff in 0.33 of the periods), 0.045 m/s kept it
    /// on the axis at 0.75 m too long (intermittency 0.69)]
    pub meander_gain: f64,
    /// Damping ratio z of the meander filter. [ours: 0.7, as before; 1.0 at the same standard
    /// deviation changed none of the statistics by more than 0.01]
    pub meander_damping: f64,
    /// Natural angular frequency w of the meander filter, rad/s. [ours: 0.25, a correlation time
    /// 1 / (z w) of about 6 s, "seconds" (issue 15): the plume stays on or off a point for
    /// several puffs, as the bursts of field records do; at 0.5 rad/s (same standard deviation)
    /// the hits at 0.75 m come in shorter runs and the sensor's 1.5 s decay lifts the
    /// intermittency there from 0.56 to 0.62]
    pub meander_omega_radps: f64,
    /// Filaments released per second while the valve is open. [ours: 100]
    pub release_rate_per_s: f64,
    /// Amount Q carried by one filament, ppm m^3 (the integral of its concentration over space).
    /// [lit: ethanol's vapour pressure, 7.4 kPa at 24 C (Antoine constants, NIST), in the paper's
    /// 1.0 L/min of air through the ethanol bottle for 0.2 s: 0.24 ppm m^3 a puff if the air
    /// leaves saturated; ours: half saturated, 0.12 ppm m^3 a puff, 0.006 for each of its 20
    /// filaments. Near the source (0.15 m) the sensor then sees up to about 3000 ppm (95th
    /// percentile), the top of its range; a saturated bottle (0.012) or a quarter (0.003) moves
    /// the 1.5 m puff fraction to 0.48 and 0.38]. Zero is the blank control: the valve opens
    /// but releases nothing, so every sensor reads clean air (`sweep --param
    /// arena.plume.amount_ppm_m3=0,0.006` runs the ablation).
    pub amount_ppm_m3: f64,
    /// Filament radius at release, m. [ours: 5 mm, the glass tube]
    pub initial_radius_m: f64,
    /// Diffusivity D of each filament's white-noise random walk, m^2/s (a mixing by eddies much
    /// smaller than a puff). [ours: 0 at robot scale: the puff-scale eddies of the cluster
    /// velocity carry the relative dispersion; the tunnels use it]
    pub diffusivity_m2ps: f64,
    /// Radius growth rate gamma in R^2 = R0^2 + gamma t, m^2/s. [lit: 2 x ethanol's molecular
    /// diffusivity in air, 1.2e-5 m^2/s near 25 C (CRC Handbook): 2.4e-5. Farrell et al.'s 1e-3
    /// lumps the turbulent growth of metre-sized puffs (with it here the plume is wide at 0.75 m
    /// and the intermittency there 0.79); here the turbulence of the puff's scale is the cluster
    /// velocity's. The tunnels keep Farrell's 1e-3: their straws make eddies of a filament's
    /// size]
    pub growth_m2ps: f64,
    /// Puff break-up: the filaments released during this long of a valve opening form one
    /// cluster, which moves with its own random velocity (eddies of the puff's size), s.
    /// [ours: 0.01 s, one filament each at the default 100/s: every fragment of a puff drifts
    /// on its own; 0.02 s gave nearly the same statistics, 0.05 s left puffs 1.5 m downwind too
    /// patchy (a puff in 0.34 of the periods against 0.43)]
    pub cluster_release_s: f64,
    /// Stationary standard deviation s of a cluster's velocity relative to the flow (an
    /// Ornstein-Uhlenbeck process started at rest at release: the Langevin model of Thomson 1987
    /// and Sawford 1991), along and across the wind each, m/s. [ours: 0.04; with the time scale
    /// below, 2 s^2 / T = C0 eps is the dissipation eps = 1.3e-4 m^2/s^3 of a mild room flow
    /// (C0 = 6, Sawford 1991). 0.03 left the 1.5 m plume too patchy (a puff in 0.36 of the
    /// periods), 0.05 widened it at 0.75 m (intermittency 0.61)]
    pub cluster_velocity_std_mps: f64,
    /// Time scale T of the cluster velocity (its Lagrangian integral time), s. [ours: 4 s, longer
    /// than the 2 s a puff takes to cross the field, so fragments separate as t^(3/2) there
    /// (Richardson's accelerating relative dispersion): the plume is narrow near the source and
    /// fills in downwind (2 s: intermittency 0.63 at 0.75 m)]
    pub cluster_velocity_time_s: f64,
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
            meander_gain: 0.2,
            meander_damping: 0.7,
            meander_omega_radps: 0.25,
            release_rate_per_s: 100.0,
            amount_ppm_m3: 0.006,
            initial_radius_m: 0.005,
            diffusivity_m2ps: 0.0,
            growth_m2ps: 2.4e-5,
            cluster_release_s: 0.01,
            cluster_velocity_std_mps: 0.04,
            cluster_velocity_time_s: 4.0,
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
        // (field, value, zero allowed, largest supported)
        let p = self;
        for (name, v, zero_ok, max) in [
            ("meander_gain", p.meander_gain, true, 10.0),
            ("meander_damping", p.meander_damping, false, 100.0),
            ("meander_omega_radps", p.meander_omega_radps, false, 100.0),
            ("release_rate_per_s", p.release_rate_per_s, false, 10_000.0),
            ("amount_ppm_m3", p.amount_ppm_m3, true, 1.0e6),
            ("initial_radius_m", p.initial_radius_m, false, 10.0),
            ("diffusivity_m2ps", p.diffusivity_m2ps, true, 10.0),
            ("growth_m2ps", p.growth_m2ps, true, 10.0),
            ("cluster_release_s", p.cluster_release_s, false, 1000.0),
            (
                "cluster_velocity_std_mps",
                p.cluster_velocity_std_mps,
                true,
                10.0,
            ),
            (
                "cluster_velocity_time_s",
                p.cluster_velocity_time_s,
                false,
                1000.0,
            ),
            ("removal_floor_ppm", p.removal_floor_ppm, false, 1.0e6),
            ("wake_mixing", p.wake_mixing, true, 10.0),
            (
                "wake_length_diameters",
                p.wake_length_diameters,
                true,
                1000.0,
            ),
            ("wall_layer_fraction", p.wall_layer_fraction, false, 0.5),
        ] {
            check(name, v, zero_ok, max)?;
        }
        let peak0 = self.amount_ppm_m3
            / ((2.0 * std::f64::consts::PI).powf(1.5) * self.initial_radius_m.powi(3));
        if self.amount_ppm_m3 > 0.0 && peak0 <= self.removal_floor_ppm {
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
