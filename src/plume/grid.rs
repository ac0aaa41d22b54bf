//! A grid of cell centres over an arena's field (for mean maps).
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::Plume;
use crate::arena::{Arena, Field};

/// Cell centres over the field, row-major from the bottom row.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldGrid {
    /// Number of columns (cells along x), at least 1.
    pub nx: usize,
    /// Number of rows (cells along y), at least 1.
    pub ny: usize,
    /// The `nx * ny` cell centres (x, y) in the arena's world frame, m: column `i` of row `j`
    /// is `points[j * nx + i]`.
    pub points: Vec<(f64, f64)>,
}

impl FieldGrid {
    /// About `cells_long_side` square cells along the field's longer side.
    pub fn new(field: &Field, cells_long_side: usize) -> FieldGrid {
        let longer = field.width_m().max(field.height_m());
        let cell_m = longer / cells_long_side.max(1) as f64;
        let nx = ((field.width_m() / cell_m).round() as usize).max(1);
        let ny = ((field.height_m() / cell_m).round() as usize).max(1);
        let (cx, cy) = (field.width_m() / nx as f64, field.height_m() / ny as f64);
        let mut points = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                points.push((
                    field.x_min_m + (i as f64 + 0.5) * cx,
                    field.y_min_m + (j as f64 + 0.5) * cy,
                ));
            }
        }
        FieldGrid { nx, ny, points }
    }
}

/// Time-averaged concentration (ppm) on a grid over `duration_s`, sampled every `sample_s`,
/// after letting the plume cross the field once. A pure function of (arena, seed).
pub fn mean_concentration_ppm(
    arena: &Arena,
    seed: u64,
    grid: &FieldGrid,
    duration_s: f64,
    sample_s: f64,
) -> Vec<f64> {
    let mut plume = Plume::new(arena, ChaCha8Rng::seed_from_u64(seed));
    let dt = arena.steps.plume_s;
    let f = &arena.field;
    let settle_s = f.width_m().hypot(f.height_m()) / arena.wind.speed_mps.max(0.05);
    let settle = (settle_s.min(60.0) / dt).round() as u64;
    for _ in 0..settle {
        plume.step(dt);
    }
    let every = (sample_s / dt).round().max(1.0) as u64;
    let steps = (duration_s / dt).round().max(1.0) as u64;
    let mut sum = vec![0.0; grid.points.len()];
    let mut now = vec![0.0; grid.points.len()];
    let mut samples = 0u64;
    for k in 0..steps {
        if k % every == 0 {
            plume.concentrations_ppm(&grid.points, &mut now);
            for (s, c) in sum.iter_mut().zip(&now) {
                *s += c;
            }
            samples += 1;
        }
        plume.step(dt);
    }
    sum.iter().map(|s| s / samples.max(1) as f64).collect()
}
