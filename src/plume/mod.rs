//! The synthetic plume (MODELS.md sections 3 and 4): the wind of [`WindField`] carries Gaussian
//! filaments ("puffs") released at the source on the valve schedule. Each filament moves with
//! the local wind plus a Wiener-scaled random walk (p += u dt + sqrt(2 D dt) xi), grows as
//! R^2 = R0^2 + gamma age, is kept out of obstacles and inside side walls, and is removed when it
//! leaves the field or fades below the floor. The concentration at a point is the sum of the
//! filaments' normalised 3-D Gaussians, in ppm.
//!
//! The plume is a pure function of (arena, seed). Filaments live in a structure of arrays whose
//! capacity is reserved at construction, so a step does not allocate.
//!
//! Where the time goes (robot-open, about 40 live filaments, see `benches/plume.rs`): the
//! filament loop (one wind evaluation and one 64-bit random number per filament) dominates;
//! the sensor query is cheap because filaments farther than 6 radii from the point are skipped
//! on one multiply-compare.
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::arena::{Arena, Boundary, Emission};

mod wind;
pub use wind::WindField;

/// (2 pi)^(3/2): the normalisation of a 3-D Gaussian.
const TWO_PI_POW_1_5: f64 = 15.749_609_945_722_419;
/// Filaments farther than this many radii from a query point contribute less than
/// exp(-18) = 1.5e-8 of their peak and are skipped.
const CUTOFF_RADII: f64 = 6.0;

/// Counters of what the plume has done since it was built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlumeCounts {
    pub released: u64,
    /// Left the field (downwind, or through an open edge).
    pub left: u64,
    /// Removed because their peak fell below the floor.
    pub faded: u64,
}

/// Read-only view of the live filaments (structure of arrays; same index = same filament).
#[derive(Debug, Clone, Copy)]
pub struct Filaments<'a> {
    pub x_m: &'a [f64],
    pub y_m: &'a [f64],
    /// Squared radius, m^2.
    pub r2_m2: &'a [f64],
}

/// The plume of one arena.
#[derive(Debug, Clone)]
pub struct Plume {
    time_s: f64,
    wind: WindField,
    rng: ChaCha8Rng,
    emission: Emission,
    source: (f64, f64),
    bounds: [f64; 4],
    /// Which edges reflect (side walls of a walled field): x edges, y edges.
    reflect_x: bool,
    reflect_y: bool,
    release_rate_per_s: f64,
    release_acc: f64,
    amount: f64,
    r0_2: f64,
    growth: f64,
    diffusivity: f64,
    max_age_s: f64,
    has_wake: bool,
    x: Vec<f64>,
    y: Vec<f64>,
    r2: Vec<f64>,
    birth: Vec<f64>,
    counts: PlumeCounts,
}

impl Plume {
    /// A plume for a validated arena, drawing all its randomness from `rng`.
    pub fn new(arena: &Arena, mut rng: ChaCha8Rng) -> Plume {
        let cfg = &arena.plume;
        let f = &arena.field;
        let mut wind = WindField::new(arena);
        wind.randomise_meander(&mut rng);
        let (dx, dy) = arena.wind.downwind();
        let walls = f.boundary == Boundary::Walls;
        // Live filaments: released per period x periods spent crossing the field (at least 2 s).
        let crossing_s = (f.width_m().hypot(f.height_m()) / arena.wind.speed_mps.max(0.05))
            .clamp(2.0, 600.0)
            .min(cfg.max_age_s().max(1.0));
        let per_s = cfg.release_rate_per_s * arena.emission.open_s / arena.emission.period_s;
        let capacity = ((per_s * crossing_s * 2.0) as usize + 64).min(1 << 22);
        Plume {
            time_s: 0.0,
            wind,
            rng,
            emission: arena.emission.clone(),
            source: (arena.source.x_m, arena.source.y_m),
            bounds: [f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m],
            reflect_x: walls && dx.abs() < 0.7,
            reflect_y: walls && dy.abs() < 0.7,
            release_rate_per_s: cfg.release_rate_per_s,
            release_acc: 0.0,
            amount: cfg.amount_ppm_m3,
            r0_2: cfg.initial_radius_m * cfg.initial_radius_m,
            growth: cfg.growth_m2ps,
            diffusivity: cfg.diffusivity_m2ps,
            max_age_s: cfg.max_age_s(),
            has_wake: !arena.obstacles.is_empty() && cfg.wake_mixing > 0.0,
            x: Vec::with_capacity(capacity),
            y: Vec::with_capacity(capacity),
            r2: Vec::with_capacity(capacity),
            birth: Vec::with_capacity(capacity),
            counts: PlumeCounts::default(),
        }
    }

    /// A plume whose randomness is `ChaCha8Rng::seed_from_u64(seed)`.
    pub fn from_seed(arena: &Arena, seed: u64) -> Plume {
        Plume::new(arena, ChaCha8Rng::seed_from_u64(seed))
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn wind(&self) -> &WindField {
        &self.wind
    }

    pub fn counts(&self) -> PlumeCounts {
        self.counts
    }

    pub fn live_filaments(&self) -> usize {
        self.x.len()
    }

    pub fn filaments(&self) -> Filaments<'_> {
        Filaments {
            x_m: &self.x,
            y_m: &self.y,
            r2_m2: &self.r2,
        }
    }

    /// Amount carried by one filament, ppm m^3.
    pub fn amount_per_filament(&self) -> f64 {
        self.amount
    }

    /// Advances the plume by `dt_s` (> 0): release while the valve is open at the start of the
    /// step, then move, grow and remove filaments, then advance the meander.
    pub fn step(&mut self, dt_s: f64) {
        debug_assert!(dt_s > 0.0 && dt_s.is_finite());
        if self.emission.is_open(self.time_s) {
            self.release_acc += self.release_rate_per_s * dt_s;
            while self.release_acc >= 1.0 {
                self.release_acc -= 1.0;
                self.x.push(self.source.0);
                self.y.push(self.source.1);
                self.r2.push(self.r0_2);
                self.birth.push(self.time_s);
                self.counts.released += 1;
            }
        }

        // Uniform increments with unit variance: the sum over many steps is Gaussian (central
        // limit), which is all the Wiener scaling needs, at a fraction of the cost of a normal
        // deviate (Duenweg and Paul 1991). Two 32-bit halves of one u64 per filament.
        const SCALE: f64 = 3.464_101_615_137_754_6 / 4_294_967_296.0; // sqrt(12) / 2^32
        let sigma = (2.0 * self.diffusivity * dt_s).sqrt();
        let grow = self.growth * dt_s;
        let [x0, x1, y0, y1] = self.bounds;
        let t_end = self.time_s + dt_s;
        let mut i = 0;
        while i < self.x.len() {
            let (px, py) = (self.x[i], self.y[i]);
            let (u, v) = self.wind.velocity(px, py);
            let bits = self.rng.next_u64();
            let xi = ((bits & 0xffff_ffff) as f64 - 2_147_483_648.0) * SCALE;
            let eta = ((bits >> 32) as f64 - 2_147_483_648.0) * SCALE;
            let s = if self.has_wake {
                (2.0 * (self.diffusivity + self.wind.wake_diffusivity_m2ps(px, py)) * dt_s).sqrt()
            } else {
                sigma
            };
            let mut nx = px + u * dt_s + s * xi;
            let mut ny = py + v * dt_s + s * eta;
            if self.reflect_y {
                ny = reflect(ny, y0, y1);
            }
            if self.reflect_x {
                nx = reflect(nx, x0, x1);
            }
            self.wind.project_out(&mut nx, &mut ny);
            let outside = nx < x0 || nx > x1 || ny < y0 || ny > y1;
            let faded = t_end - self.birth[i] > self.max_age_s;
            if outside || faded {
                if outside {
                    self.counts.left += 1;
                } else {
                    self.counts.faded += 1;
                }
                self.x.swap_remove(i);
                self.y.swap_remove(i);
                self.r2.swap_remove(i);
                self.birth.swap_remove(i);
                continue;
            }
            self.x[i] = nx;
            self.y[i] = ny;
            self.r2[i] += grow;
            i += 1;
        }
        self.time_s = t_end;
        self.wind.step(dt_s, &mut self.rng);
    }

    /// Concentration at (x, y), ppm: sum of Q / ((2 pi)^(3/2) R^3) exp(-|x - p|^2 / (2 R^2)).
    #[inline]
    pub fn concentration_ppm(&self, x: f64, y: f64) -> f64 {
        let mut c = 0.0;
        let cut2 = CUTOFF_RADII * CUTOFF_RADII;
        for i in 0..self.x.len() {
            let ex = x - self.x[i];
            let ey = y - self.y[i];
            let d2 = ex * ex + ey * ey;
            let r2 = self.r2[i];
            if d2 < cut2 * r2 {
                c += (-0.5 * d2 / r2).exp() / (r2 * r2.sqrt());
            }
        }
        c * (self.amount / TWO_PI_POW_1_5)
    }

    /// Concentration at many points at once (same result as calling
    /// [`Plume::concentration_ppm`] for each), written into `out`.
    pub fn concentrations_ppm(&self, points: &[(f64, f64)], out: &mut [f64]) {
        for (p, o) in points.iter().zip(out.iter_mut()) {
            *o = self.concentration_ppm(p.0, p.1);
        }
    }
}

/// Mirrors `v` back into [lo, hi] (one reflection suffices for steps much smaller than the field).
#[inline]
fn reflect(v: f64, lo: f64, hi: f64) -> f64 {
    if v < lo {
        (2.0 * lo - v).min(hi)
    } else if v > hi {
        (2.0 * hi - v).max(lo)
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arena(name: &str) -> Arena {
        Arena::load(format!("{}/arenas/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    #[test]
    fn concentration_of_one_filament_is_normalised() {
        let mut a = arena("robot-open");
        a.plume.meander_gain = 0.0;
        let mut p = Plume::from_seed(&a, 1);
        p.step(0.005);
        assert_eq!(p.live_filaments(), 0, "release is 0.5 per step at 100/s");
        p.step(0.005);
        assert_eq!(p.live_filaments(), 1);
        // The plane integral of a 3-D Gaussian at its own height is Q / (sqrt(2 pi) R).
        let (px, py, r2) = (p.x[0], p.y[0], p.r2[0]);
        let h = r2.sqrt() / 20.0;
        let mut sum = 0.0;
        for i in -200..=200 {
            for j in -200..=200 {
                sum += p.concentration_ppm(px + i as f64 * h, py + j as f64 * h) * h * h;
            }
        }
        let expect = p.amount / ((2.0 * std::f64::consts::PI).sqrt() * r2.sqrt());
        assert!((sum / expect - 1.0).abs() < 1e-6, "{sum} vs {expect}");
    }

    #[test]
    fn reflect_stays_inside() {
        assert_eq!(reflect(-0.1, 0.0, 1.0), 0.1);
        assert_eq!(reflect(1.2, 0.0, 1.0), 0.8);
        assert_eq!(reflect(0.5, 0.0, 1.0), 0.5);
    }
}
