//! Plume statistics (issue 15; docs/MODELS.md section 4b): what a MiCS5524 at a fixed point sees of
//! the plume, and how wide the plume is, instantaneously and on average, at given distances
//! downwind. These back the `plume` command's `probes.csv` and its width table, and the fit of a
//! plume to a real sensor log ([`crate::experiment::plume_fit`]).
//!
//! Per probe ([`ProbeStats`], from the samples of one sensor, [`series_stats`]):
//! - `intermittency`: the fraction of samples at least [`Detection::rise_v`] above the baseline
//!   (the sensor model's clean-air output for a simulated probe);
//! - `hits_per_s`: P-Moth's hits per second (a rise of [`Detection::rise_v`] over the minimum
//!   of the last [`Detection::hit_window_s`], re-armed below half of it: [`EdgeDetector`]);
//! - `puff_fraction`: the share of emission periods with at least one hit. Periods are counted
//!   at the probe: valve period `k` covers the times `phase + lag + k T .. + T`, the lag being
//!   the probe's distance downwind of the source over the wind speed (the travel time). The
//!   first and the last (incomplete) periods of a series are left out;
//! - `peak_cv`: the coefficient of variation (standard deviation over mean) of the per-period
//!   peaks of the sampled voltage above the baseline, over every counted period, those that
//!   brought no puff included (so a plume that misses half of the periods has a large one, as
//!   the clipped-normal and exponential peak distributions of field data do);
//! - `mean_ppm`, `p95_ppm`: the mean and 95th percentile of the true concentration at the
//!   sample times (simulated probes only).
//!
//! Per distance ([`WidthRow`], [`width_table`]): on a cross-wind transect at `d` downwind of the
//! source (points every [`TRANSECT_SPACING_M`], or 1/100 of the field's width if that is
//! smaller), snapshots every `sample_s` give each instant's amount M (sum of the concentrations),
//! centroid and standard deviation. Weighting every instant by its M (the instants between
//! puffs hold almost nothing), the instantaneous half-width is the root mean square of the
//! instants' standard deviations, the centre scatter the standard deviation of their centroids,
//! and the mean half-width the standard deviation of the time-averaged profile; then
//! mean^2 = instantaneous^2 + scatter^2 (Gifford's meandering plume, 1959). "Half-width" is a
//! standard deviation of the lateral profile throughout.
//!
//! Every function here is a pure function of (arena, seed, points, duration, options): the
//! plume alone through the stepping core ([`crate::trial::run_environment`]) with these
//! observers, the plume from the plume stream of the seed and the sensors' noise from its
//! sensor-noise stream ([`crate::seeds`]), in probe order. The plume first runs for
//! [`StatsOptions::settle_s`] (by default the field's crossing time, at most 60 s) so that it
//! fills the field; then the statistics are taken over `duration_s`.
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::arena::Arena;
use crate::plume::Plume;
use crate::seeds;
use crate::sensor::{EdgeDetector, Mics5524, Mics5524Params};
use crate::trial::Observer;

/// Spacing of the points of a width transect, m (or 1/100 of the field's cross-wind size when
/// that is smaller) [ours: 5 mm, an eighth of a filament's radius 1.5 m downwind].
pub const TRANSECT_SPACING_M: f64 = 0.005;

/// What counts as smelling something.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// A sample at least this far above the baseline counts as "above" (intermittency), and a
    /// rise of this much over the recent minimum is a hit, V.
    pub rise_v: f64,
    /// Window of the recent minimum of the hit rule, s.
    pub hit_window_s: f64,
}

impl Detection {
    /// The rule that counts a rise of `rise_v` over the minimum of the last `hit_window_s` as
    /// a hit, and a sample `rise_v` over the baseline as "above".
    pub fn new(rise_v: f64, hit_window_s: f64) -> Detection {
        Detection {
            rise_v,
            hit_window_s,
        }
    }
}

impl Detection {
    /// Whether a sample counts as above the detection level: at least [`Detection::rise_v`]
    /// over `baseline_v` (the rule of `intermittency`, here and in the plume map's
    /// intermittency map).
    pub fn is_above(&self, volts: f64, baseline_v: f64) -> bool {
        volts >= baseline_v + self.rise_v - 1e-12
    }
}

impl Default for Detection {
    /// 0.03 V over 0.5 s, the shipped P-Moth's hit rule (`hit_rise_v`, `hit_window_s`), so that
    /// the plume's statistics count hits as the shipped robot's P-Moth does.
    fn default() -> Self {
        Detection::new(0.03, 0.5)
    }
}

/// How the simulated probes sense and when the statistics start.
#[derive(Debug, Clone, PartialEq)]
pub struct StatsOptions {
    /// Each probe's sensor: by default the robot's MiCS5524 at 10 Hz (docs/MODELS.md 5).
    pub sensor: Mics5524Params,
    /// The detection rule.
    pub detection: Detection,
    /// Plume time before the statistics start, s; `None`: the field's crossing time, at most
    /// 60 s.
    pub settle_s: Option<f64>,
    /// Snapshot interval of the width table, s.
    pub width_sample_s: f64,
}

impl Default for StatsOptions {
    fn default() -> Self {
        StatsOptions {
            sensor: Mics5524Params::default(),
            detection: Detection::default(),
            settle_s: None,
            width_sample_s: 0.05,
        }
    }
}

impl StatsOptions {
    /// The settling time for `arena`, s.
    pub fn settle_for(&self, arena: &Arena) -> f64 {
        self.settle_s
            .unwrap_or_else(|| arena.crossing_time_s().min(60.0))
            .max(0.0)
    }
}

/// What one sensor at a fixed point saw.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeStats {
    /// Where the sensor was, m (world frame).
    pub x_m: f64,
    /// Where the sensor was, m (world frame).
    pub y_m: f64,
    /// Fraction of samples at least the detection rise above the baseline.
    pub intermittency: f64,
    /// Hits (P-Moth's rule) per second of samples.
    pub hits_per_s: f64,
    /// Share of the counted emission periods with at least one hit.
    pub puff_fraction: f64,
    /// Coefficient of variation of the per-period voltage peaks above the baseline.
    pub peak_cv: f64,
    /// Mean true concentration at the sample times, ppm (simulated probes only).
    pub mean_ppm: Option<f64>,
    /// 95th percentile of the true concentration at the sample times, ppm (simulated only).
    pub p95_ppm: Option<f64>,
    /// Samples the statistics were taken from.
    pub samples: usize,
    /// Emission periods counted by `puff_fraction` and `peak_cv`.
    pub periods: usize,
}

/// The emission's clock at one probe: period `k` covers `start_s + k period_s .. + period_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodClock {
    /// Valve period, s.
    pub period_s: f64,
    /// Start of period 0 at the probe (the valve's phase plus the travel time), s.
    pub start_s: f64,
}

impl PeriodClock {
    /// The clock of `arena`'s valve at (x, y): the travel time is the distance downwind of the
    /// source (0 upwind of it) over the wind speed.
    pub fn at(arena: &Arena, x_m: f64, y_m: f64) -> PeriodClock {
        let (dx, dy) = arena.wind.downwind();
        let along = ((x_m - arena.source.x_m) * dx + (y_m - arena.source.y_m) * dy).max(0.0);
        PeriodClock {
            period_s: arena.emission.period_s,
            start_s: arena.emission.phase_s + along / arena.wind.speed_mps.max(1e-9),
        }
    }

    fn index(&self, t_s: f64) -> i64 {
        ((t_s - self.start_s + 1e-9) / self.period_s).floor() as i64
    }
}

/// One sensor's samples at a fixed point.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Where the sensor was (world frame), m.
    pub at: (f64, f64),
    /// Sample times, s, ascending.
    pub t_s: &'a [f64],
    /// The samples, V.
    pub volts: &'a [f64],
    /// The true concentration at each sample, ppm (a simulated probe only).
    pub ppm: Option<&'a [f64]>,
    /// Sampling period, s.
    pub sample_period_s: f64,
}

/// The statistics of one series against its baseline (clean air, V). A pure function;
/// [`ProbeStats`] documents each field.
pub fn series_stats(
    series: &Series<'_>,
    baseline_v: f64,
    detection: &Detection,
    clock: PeriodClock,
) -> ProbeStats {
    let Series {
        at,
        t_s,
        volts,
        ppm,
        sample_period_s,
    } = *series;
    let n = t_s.len().min(volts.len());
    let window = (detection.hit_window_s / sample_period_s).round().max(1.0) as usize;
    let mut detector = EdgeDetector::new(detection.rise_v, window);
    let mut above = 0usize;
    let mut hits = 0usize;
    // Per-period accumulators.
    let mut current: Option<i64> = None;
    let mut first: Option<i64> = None;
    let (mut hit_now, mut peak_now) = (false, f64::NEG_INFINITY);
    let mut peaks: Vec<(bool, f64)> = Vec::new();
    for i in 0..n {
        let v = volts[i];
        above += detection.is_above(v, baseline_v) as usize;
        let hit = detector.push(v);
        hits += hit as usize;
        let k = clock.index(t_s[i]);
        if current != Some(k) {
            if let Some(c) = current
                && first != Some(c)
            {
                peaks.push((hit_now, peak_now));
            }
            if first.is_none() {
                first = Some(k);
            }
            current = Some(k);
            hit_now = false;
            peak_now = f64::NEG_INFINITY;
        }
        hit_now |= hit;
        peak_now = peak_now.max(v - baseline_v);
    }
    // The last period may be incomplete: it is left out, as is the first.
    let periods = peaks.len();
    let puff_fraction = if periods > 0 {
        peaks.iter().filter(|p| p.0).count() as f64 / periods as f64
    } else {
        f64::NAN
    };
    let peak_cv = if periods > 1 {
        let mean = peaks.iter().map(|p| p.1.max(0.0)).sum::<f64>() / periods as f64;
        let var = peaks
            .iter()
            .map(|p| (p.1.max(0.0) - mean).powi(2))
            .sum::<f64>()
            / periods as f64;
        if mean > 0.0 { var.sqrt() / mean } else { 0.0 }
    } else {
        f64::NAN
    };
    let (mean_ppm, p95_ppm) = match ppm {
        Some(c) if !c.is_empty() => {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            let mut sorted = c.to_vec();
            sorted.sort_by(f64::total_cmp);
            let rank = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
            (Some(mean), Some(sorted[rank - 1]))
        }
        _ => (None, None),
    };
    let seconds = n as f64 * sample_period_s;
    ProbeStats {
        x_m: at.0,
        y_m: at.1,
        intermittency: if n > 0 {
            above as f64 / n as f64
        } else {
            f64::NAN
        },
        hits_per_s: if seconds > 0.0 {
            hits as f64 / seconds
        } else {
            f64::NAN
        },
        puff_fraction,
        peak_cv,
        mean_ppm,
        p95_ppm,
        samples: n,
        periods,
    }
}

/// One row of the width table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WidthRow {
    /// Distance downwind of the source, m.
    pub distance_m: f64,
    /// Root mean square of the instantaneous profiles' standard deviations, m.
    pub instantaneous_half_width_m: f64,
    /// Standard deviation of the time-averaged profile, m.
    pub mean_half_width_m: f64,
    /// Standard deviation of the instantaneous centroids, m.
    pub centre_scatter_m: f64,
    /// Snapshots taken.
    pub snapshots: usize,
}

/// Everything one plume run measures: the probes' statistics and the width table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Survey {
    /// One entry per probe, in the order given.
    pub probes: Vec<ProbeStats>,
    /// One row per distance, in the order given.
    pub widths: Vec<WidthRow>,
}

/// Probe statistics and the width table from one run of the plume of `arena` (seed `seed`) for
/// `duration_s` after settling. Probes are world-frame points; distances are downwind of the
/// source (a transect is left empty where it lies outside the field).
pub fn survey(
    arena: &Arena,
    seed: u64,
    probes: &[(f64, f64)],
    distances_m: &[f64],
    duration_s: f64,
    options: &StatsOptions,
) -> Survey {
    let dt = arena.steps.plume_s;
    let settle = (options.settle_for(arena) / dt).round() as u64;
    let steps = (duration_s / dt).round().max(1.0) as u64;
    let noise = seeds::environment_streams(seed).1;
    let mut recorder = ProbeRecorder::new(probes, &options.sensor, noise, dt, settle, steps);
    let mut widths = WidthRecorder::new(arena, distances_m, options.width_sample_s, dt, settle);
    let plume = Plume::from_seed(arena, seed);
    crate::trial::run_environment(
        arena,
        plume,
        settle + steps,
        &mut [&mut recorder, &mut widths],
    );
    let baseline = options.sensor.clean_air_volts();
    let probes = probes
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let series = Series {
                at: p,
                t_s: &recorder.t[i],
                volts: &recorder.v[i],
                ppm: Some(&recorder.ppm[i]),
                sample_period_s: recorder.sample_period_s,
            };
            series_stats(
                &series,
                baseline,
                &options.detection,
                PeriodClock::at(arena, p.0, p.1),
            )
        })
        .collect();
    Survey {
        probes,
        widths: widths.rows(),
    }
}

/// The probes' statistics alone (see [`survey`]).
pub fn probe_stats(
    arena: &Arena,
    seed: u64,
    probes: &[(f64, f64)],
    duration_s: f64,
    options: &StatsOptions,
) -> Vec<ProbeStats> {
    survey(arena, seed, probes, &[], duration_s, options).probes
}

/// The width table alone (see [`survey`]).
pub fn width_table(
    arena: &Arena,
    seed: u64,
    distances_m: &[f64],
    duration_s: f64,
    options: &StatsOptions,
) -> Vec<WidthRow> {
    survey(arena, seed, &[], distances_m, duration_s, options).widths
}

/// The point `along_m` downwind of the source and `left_m` to the left of the wind (world
/// frame): probes placed in the wind frame turn with the arena.
pub fn wind_frame_point(arena: &Arena, along_m: f64, left_m: f64) -> (f64, f64) {
    let (dx, dy) = arena.wind.downwind();
    (
        arena.source.x_m + along_m * dx - left_m * dy,
        arena.source.y_m + along_m * dy + left_m * dx,
    )
}

/// Runs one MiCS5524 per probe and keeps every sample after settling.
pub(crate) struct ProbeRecorder<'a> {
    probes: &'a [(f64, f64)],
    sensors: Vec<Mics5524>,
    noise: ChaCha8Rng,
    every: u64,
    settle: u64,
    tick: u64,
    conc: Vec<f64>,
    pub(crate) sample_period_s: f64,
    pub(crate) t: Vec<Vec<f64>>,
    pub(crate) v: Vec<Vec<f64>>,
    pub(crate) ppm: Vec<Vec<f64>>,
}

impl<'a> ProbeRecorder<'a> {
    /// Sensors sampled every `params.sample_period_s` (rounded to whole plume steps `dt_s`) as
    /// the stepping core samples a body's sensor: the sensor steps on the concentration at the
    /// start of every plume step, and a sample is read after steps 1, 1 + k, ... (k steps a
    /// sample); samples are kept from step `settle` on, for `steps` steps.
    pub(crate) fn new(
        probes: &'a [(f64, f64)],
        params: &Mics5524Params,
        noise: ChaCha8Rng,
        dt_s: f64,
        settle: u64,
        steps: u64,
    ) -> ProbeRecorder<'a> {
        let every = (params.sample_period_s / dt_s).round().max(1.0) as u64;
        let expected = (steps / every + 2) as usize;
        ProbeRecorder {
            probes,
            sensors: probes
                .iter()
                .map(|_| Mics5524::new(params.clone()))
                .collect(),
            noise,
            every,
            settle,
            tick: 0,
            conc: vec![0.0; probes.len()],
            sample_period_s: every as f64 * dt_s,
            t: probes
                .iter()
                .map(|_| Vec::with_capacity(expected))
                .collect(),
            v: probes
                .iter()
                .map(|_| Vec::with_capacity(expected))
                .collect(),
            ppm: probes
                .iter()
                .map(|_| Vec::with_capacity(expected))
                .collect(),
        }
    }
}

impl Observer for ProbeRecorder<'_> {
    fn on_plume(&mut self, t_s: f64, dt_s: f64, plume: &Plume) {
        if self.probes.is_empty() {
            return;
        }
        let k = self.tick;
        self.tick += 1;
        plume.concentrations_ppm(self.probes, &mut self.conc);
        for (s, &c) in self.sensors.iter_mut().zip(&self.conc) {
            s.step(dt_s, c);
        }
        if k == 0 || !k.is_multiple_of(self.every) || k < self.settle {
            return;
        }
        for (i, s) in self.sensors.iter().enumerate() {
            let v = s.sample(&mut self.noise);
            self.t[i].push(t_s);
            self.v[i].push(v);
            self.ppm[i].push(self.conc[i]);
        }
    }
}

/// Snapshots of cross-wind transects.
struct WidthRecorder {
    distances: Vec<f64>,
    /// Per distance: the transect's points and their cross-wind offsets.
    points: Vec<Vec<(f64, f64)>>,
    offsets: Vec<Vec<f64>>,
    /// Per distance: the time-summed profile and the M-weighted sums.
    profile: Vec<Vec<f64>>,
    sum_m: Vec<f64>,
    sum_my: Vec<f64>,
    sum_myy: Vec<f64>,
    sum_mvar: Vec<f64>,
    snapshots: usize,
    every: u64,
    settle: u64,
    tick: u64,
    scratch: Vec<f64>,
}

impl WidthRecorder {
    fn new(
        arena: &Arena,
        distances: &[f64],
        sample_s: f64,
        dt_s: f64,
        settle: u64,
    ) -> WidthRecorder {
        let f = &arena.field;
        let reach = f.width_m().hypot(f.height_m());
        let spacing = TRANSECT_SPACING_M.min(f.width_m().min(f.height_m()) / 100.0);
        let half = (reach / spacing).ceil() as i64;
        let mut points = Vec::new();
        let mut offsets = Vec::new();
        for &d in distances {
            let (mut p, mut o) = (Vec::new(), Vec::new());
            for j in -half..=half {
                let s = j as f64 * spacing;
                let q = wind_frame_point(arena, d, s);
                if f.contains(q.0, q.1) && arena.obstacles.iter().all(|ob| !ob.contains(q.0, q.1)) {
                    p.push(q);
                    o.push(s);
                }
            }
            points.push(p);
            offsets.push(o);
        }
        let longest = points.iter().map(Vec::len).max().unwrap_or(0);
        let n = distances.len();
        WidthRecorder {
            distances: distances.to_vec(),
            profile: points.iter().map(|p| vec![0.0; p.len()]).collect(),
            points,
            offsets,
            sum_m: vec![0.0; n],
            sum_my: vec![0.0; n],
            sum_myy: vec![0.0; n],
            sum_mvar: vec![0.0; n],
            snapshots: 0,
            every: (sample_s / dt_s).round().max(1.0) as u64,
            settle,
            tick: 0,
            scratch: vec![0.0; longest],
        }
    }

    fn rows(&self) -> Vec<WidthRow> {
        (0..self.distances.len())
            .map(|i| {
                let m = self.sum_m[i];
                let (inst, scatter) = if m > 0.0 {
                    let mean_y = self.sum_my[i] / m;
                    (
                        (self.sum_mvar[i] / m).max(0.0).sqrt(),
                        (self.sum_myy[i] / m - mean_y * mean_y).max(0.0).sqrt(),
                    )
                } else {
                    (f64::NAN, f64::NAN)
                };
                WidthRow {
                    distance_m: self.distances[i],
                    instantaneous_half_width_m: inst,
                    mean_half_width_m: moments(&self.profile[i], &self.offsets[i]).1,
                    centre_scatter_m: scatter,
                    snapshots: self.snapshots,
                }
            })
            .collect()
    }
}

/// (total, standard deviation) of a profile `c` over offsets `y`; NaN sd when empty.
fn moments(c: &[f64], y: &[f64]) -> (f64, f64) {
    let (mut m, mut my, mut myy) = (0.0, 0.0, 0.0);
    for (&c, &y) in c.iter().zip(y) {
        m += c;
        my += c * y;
        myy += c * y * y;
    }
    if m > 0.0 {
        let mean = my / m;
        (m, (myy / m - mean * mean).max(0.0).sqrt())
    } else {
        (0.0, f64::NAN)
    }
}

impl Observer for WidthRecorder {
    fn on_plume(&mut self, _t_s: f64, _dt_s: f64, plume: &Plume) {
        if self.distances.is_empty() {
            return;
        }
        let k = self.tick;
        self.tick += 1;
        if k < self.settle || !(k - self.settle).is_multiple_of(self.every) {
            return;
        }
        self.snapshots += 1;
        for i in 0..self.distances.len() {
            let n = self.points[i].len();
            let c = &mut self.scratch[..n];
            plume.concentrations_ppm(&self.points[i], c);
            let (mut m, mut my, mut myy) = (0.0, 0.0, 0.0);
            for ((&c, &y), sum) in c.iter().zip(&self.offsets[i]).zip(&mut self.profile[i]) {
                m += c;
                my += c * y;
                myy += c * y * y;
                *sum += c;
            }
            if m > 0.0 {
                let centre = my / m;
                let var = (myy / m - centre * centre).max(0.0);
                self.sum_m[i] += m;
                self.sum_my[i] += m * centre;
                self.sum_myy[i] += m * centre * centre;
                self.sum_mvar[i] += m * var;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_detection_counts_hits_as_the_shipped_pmoth_does() {
        let p = crate::controller::PMothParams::default();
        assert_eq!(
            Detection::default(),
            Detection::new(p.hit_rise_v, p.hit_window_s)
        );
    }

    fn arena(name: &str) -> Arena {
        Arena::load(format!("{}/arenas/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn a_puff_every_other_period_has_known_statistics() {
        // 10 Hz for 20 s over clean air at 0.12 V; in every even period a puff lifts the
        // reading to 0.30 V for two samples (0.3 and 0.4 s into the period).
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.1).collect();
        let v: Vec<f64> = (0..200)
            .map(|i| {
                let (k, local) = (i / 10, i % 10);
                if k % 2 == 0 && (3..5).contains(&local) {
                    0.30
                } else {
                    0.12
                }
            })
            .collect();
        let series = Series {
            at: (1.0, 0.0),
            t_s: &t,
            volts: &v,
            ppm: None,
            sample_period_s: 0.1,
        };
        let clock = PeriodClock {
            period_s: 1.0,
            start_s: 0.0,
        };
        let s = series_stats(&series, 0.12, &Detection::default(), clock);
        assert_eq!(s.samples, 200);
        assert!((s.intermittency - 0.1).abs() < 1e-12, "{s:?}");
        assert!((s.hits_per_s - 0.5).abs() < 1e-12, "{s:?}");
        // Periods 1..=18 count (the first and the last are left out): half bring a puff.
        assert_eq!(s.periods, 18);
        assert!((s.puff_fraction - 0.5).abs() < 1e-12, "{s:?}");
        // Peaks 0.18 and 0: mean 0.09, standard deviation 0.09.
        assert!((s.peak_cv - 1.0).abs() < 1e-9, "{s:?}");
        assert_eq!((s.mean_ppm, s.p95_ppm), (None, None));
    }

    #[test]
    fn the_period_clock_waits_for_the_travel_time() {
        let a = arena("robot-open");
        let c = PeriodClock::at(&a, 1.7, 0.3);
        assert!((c.start_s - 1.7 / 0.85).abs() < 1e-12);
        assert_eq!(PeriodClock::at(&a, -0.1, 0.0).start_s, 0.0);
        let r = a.rotated_about_source(1.0);
        let (x, y) = wind_frame_point(&r, 1.7, 0.3);
        assert!((PeriodClock::at(&r, x, y).start_s - c.start_s).abs() < 1e-12);
    }

    #[test]
    fn the_mean_width_is_the_instantaneous_width_and_the_scatter_together() {
        // Gifford: mean^2 = instantaneous^2 + scatter^2, exactly, with every instant weighted
        // by its amount.
        let a = arena("robot-open");
        let rows = width_table(&a, 2, &[0.5, 1.5], 30.0, &StatsOptions::default());
        for r in rows {
            let sum = r.instantaneous_half_width_m.powi(2) + r.centre_scatter_m.powi(2);
            assert!(
                (r.mean_half_width_m.powi(2) / sum - 1.0).abs() < 1e-9,
                "{r:?}"
            );
            assert_eq!(r.snapshots, 600);
        }
    }

    #[test]
    fn probes_see_the_plume_downwind_and_clean_air_upwind() {
        let a = arena("robot-open");
        let s = probe_stats(
            &a,
            1,
            &[(0.5, 0.0), (-0.1, 0.5)],
            60.0,
            &StatsOptions::default(),
        );
        assert!(
            s[0].intermittency > 0.2 && s[0].mean_ppm.unwrap() > 1.0,
            "{:?}",
            s[0]
        );
        assert_eq!(s[1].intermittency, 0.0);
        assert_eq!(s[1].hits_per_s, 0.0);
        assert_eq!(s[1].samples, 600);
    }
}
