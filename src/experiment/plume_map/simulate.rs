//! The plume map's sensors: observers of the plume run alone through the stepping core.
use rand_chacha::ChaCha8Rng;

use crate::arena::Arena;
use crate::arena::FieldGrid;
use crate::experiment::plume_map::stats::Detection;
use crate::plume::Plume;
use crate::seeds::environment_streams;
use crate::sensor::{EdgeDetector, Mics5524, Mics5524Params, SampleClock};
use crate::trial::{Observer, run_environment};

use super::{MapProgress, PlumeMapSpec, ProbeSample};

/// What the loop accumulated.
pub(super) struct Raw {
    /// Sum of the sampled volts per grid cell.
    pub sum_v: Vec<f64>,
    /// Sum of the concentration at the sample times per grid cell, ppm.
    pub sum_ppm: Vec<f64>,
    /// Rising edges detected per grid cell.
    pub edges: Vec<u64>,
    /// Samples above the detection level per grid cell ([`Detection::is_above`]).
    pub above: Vec<u64>,
    /// Sensor samples taken (the same at every sensor).
    pub samples: u64,
    /// Every sample at each probe.
    pub probe_samples: Vec<ProbeSample>,
    /// The simulated duration, s (a whole number of plume steps).
    pub duration_s: f64,
    /// The plume at the end.
    pub plume: Plume,
}

/// Runs the plume of `arena` (environment streams of `spec.seed`: the plume on stream 0, the
/// sensors' noise on stream 1) for `spec.duration_s` at the arena's plume step, through the
/// stepping core ([`crate::trial::run_environment`]), with a sensor at every cell of `grid` and
/// at each probe: at each step the sensors read the concentration now (before the step), sample
/// when their clock is due, then everything advances by dt. A grid sample counts towards the
/// intermittency map when `detection` says it is above the sensor's clean-air output, as a
/// probe's `intermittency` does ([`stats`]).
pub(super) fn simulate(
    arena: &Arena,
    params: &Mics5524Params,
    detection: &Detection,
    grid: &FieldGrid,
    probes: &[(f64, f64)],
    spec: &PlumeMapSpec,
    progress: &mut dyn MapProgress,
) -> Raw {
    let dt = arena.steps.plume_s;
    let steps = (spec.duration_s / dt).round().max(1.0) as u64;
    let (plume_rng, noise) = environment_streams(spec.seed);
    let all: Vec<(f64, f64)> = grid.points.iter().chain(probes.iter()).copied().collect();
    let n_grid = grid.points.len();
    let window = ((spec.window_s / params.sample_period_s).round() as usize).max(1);
    let mut map = MapSensors {
        sensors: vec![Mics5524::new(params.clone()); all.len()],
        detectors: vec![EdgeDetector::new(spec.threshold_v, window); n_grid],
        sum_v: vec![0.0; n_grid],
        sum_ppm: vec![0.0; n_grid],
        above: vec![0; n_grid],
        detection,
        baseline_v: params.clean_air_volts(),
        ppm: vec![0.0; all.len()],
        clock: SampleClock::new(params.sample_period_s),
        probe_samples: Vec::new(),
        all,
        n_grid,
        noise,
        step: 0,
        tick: (steps / 200).max(1),
        progress,
    };
    map.progress.start(steps);
    let plume = run_environment(arena, Plume::new(arena, plume_rng), steps, &mut [&mut map]);
    map.progress.finish();
    Raw {
        sum_v: map.sum_v,
        sum_ppm: map.sum_ppm,
        edges: map.detectors.iter().map(EdgeDetector::edges).collect(),
        above: map.above,
        samples: map.clock.samples(),
        probe_samples: map.probe_samples,
        duration_s: steps as f64 * dt,
        plume,
    }
}

/// The map's sensors: one MiCS5524 per grid cell and probe, observing the plume.
struct MapSensors<'a> {
    all: Vec<(f64, f64)>,
    n_grid: usize,
    sensors: Vec<Mics5524>,
    detectors: Vec<EdgeDetector>,
    sum_v: Vec<f64>,
    sum_ppm: Vec<f64>,
    above: Vec<u64>,
    detection: &'a Detection,
    baseline_v: f64,
    ppm: Vec<f64>,
    clock: SampleClock,
    probe_samples: Vec<ProbeSample>,
    noise: ChaCha8Rng,
    step: u64,
    tick: u64,
    progress: &'a mut dyn MapProgress,
}

impl Observer for MapSensors<'_> {
    fn on_plume(&mut self, t: f64, dt: f64, plume: &Plume) {
        // Sample what the sensors read now (before this step), then advance them by dt.
        plume.concentrations_ppm(&self.all, &mut self.ppm);
        if self.clock.due_then_advance(dt) {
            for (g, s) in self.sensors.iter().enumerate() {
                let v = s.sample(&mut self.noise);
                if g < self.n_grid {
                    self.sum_v[g] += v;
                    self.sum_ppm[g] += self.ppm[g];
                    self.above[g] += self.detection.is_above(v, self.baseline_v) as u64;
                    self.detectors[g].push(v);
                } else {
                    let (x_m, y_m) = self.all[g];
                    self.probe_samples.push(ProbeSample {
                        t_s: t,
                        probe: g - self.n_grid,
                        x_m,
                        y_m,
                        ppm: self.ppm[g],
                        volts: v,
                    });
                }
            }
        }
        for (s, c) in self.sensors.iter_mut().zip(&self.ppm) {
            s.step(dt, *c);
        }
        if self.step.is_multiple_of(self.tick) {
            self.progress.advanced(self.step, plume.live_filaments());
        }
        self.step += 1;
    }
}
