//! The mean plume of an arena on a grid over its field, the map drawn under trajectories: the
//! plume alone through the stepping core, its concentration summed on the grid.
use crate::arena::{Arena, FieldGrid};
use crate::plume::Plume;
use crate::seeds;
use crate::trial::Observer;

/// Cells along the field's longer side of the mean plume drawn under a trial's path.
pub const UNDER_PATHS_CELLS: usize = 36;
/// Simulated time the mean plume under a trial's path is averaged over, s.
pub const UNDER_PATHS_S: f64 = 40.0;
/// Time between the samples of the mean plume under a trial's path, s.
pub const UNDER_PATHS_SAMPLE_S: f64 = 0.1;

/// The mean plume drawn under a trial's path: environment seed `environment_seed`'s plume on its
/// own over [`UNDER_PATHS_S`], at [`UNDER_PATHS_CELLS`] cells along the field's longer side.
/// Returns the grid and its mean concentration per cell, ppm.
pub fn mean_plume_under_paths(arena: &Arena, environment_seed: u64) -> (FieldGrid, Vec<f64>) {
    let grid = FieldGrid::new(&arena.field, UNDER_PATHS_CELLS);
    let mean = mean_concentration_ppm(
        arena,
        environment_seed,
        &grid,
        UNDER_PATHS_S,
        UNDER_PATHS_SAMPLE_S,
    );
    (grid, mean)
}

/// Time-averaged concentration (ppm) on a grid over `duration_s`, sampled every `sample_s`,
/// after letting the plume cross the field once ([`crate::arena::Arena::crossing_time_s`], at
/// most 60 s). A pure function of (arena, seed): the plume alone through the stepping core.
pub fn mean_concentration_ppm(
    arena: &Arena,
    seed: u64,
    grid: &FieldGrid,
    duration_s: f64,
    sample_s: f64,
) -> Vec<f64> {
    let dt = arena.steps.plume_s;
    let settle = (arena.crossing_time_s().min(60.0) / dt).round() as u64;
    let every = (sample_s / dt).round().max(1.0) as u64;
    let steps = (duration_s / dt).round().max(1.0) as u64;
    let mut mean = MeanMap {
        points: &grid.points,
        settle,
        every,
        tick: 0,
        samples: 0,
        sum: vec![0.0; grid.points.len()],
        now: vec![0.0; grid.points.len()],
    };
    let plume = Plume::new(arena, seeds::environment_streams(seed).0);
    crate::trial::run_environment(arena, plume, settle + steps, &mut [&mut mean]);
    let n = mean.samples.max(1) as f64;
    mean.sum.iter().map(|s| s / n).collect()
}

/// Sums the concentration on the grid every `every` plume steps after `settle`.
struct MeanMap<'a> {
    points: &'a [(f64, f64)],
    settle: u64,
    every: u64,
    tick: u64,
    samples: u64,
    sum: Vec<f64>,
    now: Vec<f64>,
}

impl Observer for MeanMap<'_> {
    fn on_plume(&mut self, _t_s: f64, _dt_s: f64, plume: &Plume) {
        let k = self.tick;
        self.tick += 1;
        if k < self.settle || !(k - self.settle).is_multiple_of(self.every) {
            return;
        }
        plume.concentrations_ppm(self.points, &mut self.now);
        for (s, c) in self.sum.iter_mut().zip(&self.now) {
            *s += c;
        }
        self.samples += 1;
    }
}
