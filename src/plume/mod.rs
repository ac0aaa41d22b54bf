//! The synthetic plume (docs/MODELS.md sections 3, 4 and 4b): the wind of [`WindField`] carries
//! Gaussian filaments ("puffs") released at the source on the valve schedule. The concentration
//! at a point is the sum of the filaments' normalised 3-D Gaussians, in ppm.
//!
//! A plume as patchy as a real one (issue 15) needs randomness at two scales, as Gifford's
//! meandering plume (1959) splits it:
//! - **the meander**, eddies larger than the plume: a lateral wind drawn in the wind frame at the
//!   source and carried downwind with the mean flow ([`WindField`]), so the instantaneous plume
//!   snakes and the whole plume swings by more than its own width within seconds;
//! - **puff break-up**, eddies of the puff's size: the filaments of a puff fall into clusters
//!   (by default one filament each) whose velocity relative to the flow is an
//!   Ornstein-Uhlenbeck process started at rest at release (the Langevin model of Thomson 1987
//!   and Sawford 1991). Fragments of one puff then separate as t^(3/2) at first, Richardson's
//!   accelerating relative dispersion: the plume is thin near the source, fills in downwind, and
//!   no two puffs arrive alike.
//!
//! Each filament also takes a Wiener-scaled white-noise walk of diffusivity D (eddies much
//! smaller than a puff; the tunnels use it), grows as R^2 = R0^2 + gamma age (molecular
//! diffusion in a room, the straws' small eddies in the tunnels), is kept out of obstacles and
//! inside side walls, and is removed when it leaves
//! the field or fades below the floor. The parameters and their sources are in
//! [`crate::arena::PlumeConfig`]; the statistics they were chosen by in the plume map's `stats`.
//!
//! Frames and streams: every random force is drawn along and across the wind, the meander
//! depends only on the distance downwind, and each filament carries its own random stream
//! (SplitMix64, seeded from the plume's ChaCha8 stream at release), so a filament's path does
//! not depend on which other filaments are alive. An arena turned about its source by any angle
//! ([`Arena::turned_about_source`], or [`Arena::rotated_about_source`] for quarter turns)
//! therefore sees the same plume turned, to float noise. A turned or polygon field keeps its
//! filaments inside its own outline: they leave across an outlet edge and are mirrored back at
//! a wall edge (an edge is the outlet when its outward normal . downwind >= 0.7, the
//! rectangle's rule), and side-wall edges damp the flow normal to them.
//!
//! The plume is a pure function of (arena, seed). Filaments live in a structure of arrays whose
//! capacity is reserved at construction, so a step does not allocate.
//!
//! Use: build with [`Plume::new`] (or [`Plume::from_seed`]) from a validated arena, call
//! [`Plume::step`] once per plume step and [`Plume::concentration_ppm`] at each sensor.
//!
//! Where the time goes (`cargo bench --bench plume`, robot-open, about 39 live filaments,
//! dt = 5 ms, CPU time per step on this 2-core machine): the filament step about 300 ns, in two
//! loops: the meander at every filament (a look-up in its history, about 2 ns each), then the
//! move (about 5 ns: one SplitMix64 draw for the cluster velocity, compiled out when a force is
//! off); one concentration query about 50 ns (the few filaments within 5 radii of a point
//! downwind each cost a polynomial exponential; the others one multiply-compare); the sensor's
//! step about 10 ns (a logarithm while it smells something). With obstacles or walls, the wind
//! is first evaluated for all filaments one obstacle at a time ([`WindField`]'s batch:
//! potential flow, wake mixing), then each filament moves, reflects and is projected out.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::arena::{Arena, Boundary, Emission};

mod wind;
pub use wind::WindField;

/// (2 pi)^(3/2): the normalisation of a 3-D Gaussian.
const TWO_PI_POW_1_5: f64 = 15.749_609_945_722_419;
/// Filaments farther than this many radii from a query point contribute less than
/// exp(-12.5) = 3.7e-6 of their peak and are skipped.
const CUTOFF_RADII: f64 = 5.0;

/// Counters of what the plume has done since it was built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlumeCounts {
    /// Released at the source.
    pub released: u64,
    /// Left the field (downwind, or through an open edge).
    pub left: u64,
    /// Removed because their peak fell below the floor.
    pub faded: u64,
}

/// Read-only view of the live filaments (structure of arrays; same index = same filament).
#[derive(Debug, Clone, Copy)]
pub struct Filaments<'a> {
    /// x of each filament's centre in the arena's world frame, m.
    pub x_m: &'a [f64],
    /// y of each filament's centre in the arena's world frame, m.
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
    /// Edges x_min, x_max, y_min, y_max: true where a filament crossing it is mirrored back
    /// (the side walls and the upwind screen of a walled field); elsewhere it leaves.
    reflect: [bool; 4],
    /// The outline of a turned or polygon field (None for the axis-aligned rectangle, whose
    /// edges are `bounds`): a filament leaves when it crosses an edge, or is mirrored back
    /// across a reflecting one.
    outline: Option<Outline>,
    release_rate_per_s: f64,
    release_acc: f64,
    amount: f64,
    r0_2: f64,
    growth: f64,
    diffusivity: f64,
    /// Puff clusters: release time per cluster, velocity standard deviation, time scale.
    cluster_release_s: f64,
    cluster_std_mps: f64,
    cluster_time_s: f64,
    /// The cluster being released: its key (valve opening, cluster within it) and its state
    /// (velocity and stream), stepped like its filaments so that late siblings copy it.
    cluster_key: (i64, i64),
    cluster_template: (f64, f64, u64),
    /// Squared radius at which a filament's peak falls to the removal floor.
    r2_max: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    r2: Vec<f64>,
    /// Each filament's cluster velocity (world frame), m/s: the same for every filament of a
    /// cluster, which share its stream `cstream`.
    cu: Vec<f64>,
    cv: Vec<f64>,
    cstream: Vec<u64>,
    /// Each filament's own random stream (SplitMix64 state), seeded from the plume's stream at
    /// release: a filament's path does not depend on which others are alive.
    stream: Vec<u64>,
    /// Scratch of the general (obstacles or walls) step: wind and wake diffusivity per filament.
    vel_u: Vec<f64>,
    vel_v: Vec<f64>,
    wake: Vec<f64>,
    counts: PlumeCounts,
}

/// The edges of a turned or polygon field, and which of them mirror filaments back (walls that
/// are not the outlet: outward normal . downwind < 0.7, the rule of the rectangle's edges).
#[derive(Debug, Clone)]
struct Outline {
    vertices: Vec<[f64; 2]>,
    edges: Vec<crate::arena::Edge>,
    reflect: Vec<bool>,
    /// Convex (a turned rectangle): inside is behind every edge, a few multiplies a point.
    convex: bool,
}

impl Outline {
    fn new(f: &crate::arena::Field, walls: bool, (dx, dy): (f64, f64)) -> Outline {
        let edges = f.edges();
        let reflect = edges
            .iter()
            .map(|e| walls && e.normal[0] * dx + e.normal[1] * dy < 0.7)
            .collect();
        let n = edges.len();
        let convex = (0..n).all(|i| {
            let (e, g) = (&edges[i], &edges[(i + 1) % n]);
            let (ux, uy) = (e.b[0] - e.a[0], e.b[1] - e.a[1]);
            let (vx, vy) = (g.b[0] - g.a[0], g.b[1] - g.a[1]);
            ux * vy - uy * vx >= 0.0
        });
        Outline {
            vertices: f.vertices(),
            edges,
            reflect,
            convex,
        }
    }

    #[inline]
    fn contains(&self, x: f64, y: f64) -> bool {
        if self.convex {
            self.edges.iter().all(|e| e.outside_m(x, y) <= 0.0)
        } else {
            crate::arena::polygon_contains(&self.vertices, x, y)
        }
    }

    /// The edge a step from (px, py) to (nx, ny) crossed on its way out: the first one the
    /// step's segment meets, or the nearest for a step that grazed a vertex.
    fn crossed(&self, px: f64, py: f64, nx: f64, ny: f64) -> usize {
        let (sx, sy) = (nx - px, ny - py);
        let mut best = (f64::INFINITY, 0);
        for (k, e) in self.edges.iter().enumerate() {
            let (ex, ey) = (e.b[0] - e.a[0], e.b[1] - e.a[1]);
            let denom = sx * ey - sy * ex;
            if denom.abs() > 1e-300 {
                let t = ((e.a[0] - px) * ey - (e.a[1] - py) * ex) / denom;
                let u = ((e.a[0] - px) * sy - (e.a[1] - py) * sx) / denom;
                if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) && t < best.0 {
                    best = (t, k);
                }
            }
        }
        if best.0.is_finite() {
            return best.1;
        }
        let dist = |e: &crate::arena::Edge| {
            let t = e.along(nx, ny).clamp(0.0, 1.0);
            let (qx, qy) = (
                e.a[0] + t * (e.b[0] - e.a[0]),
                e.a[1] + t * (e.b[1] - e.a[1]),
            );
            (nx - qx).hypot(ny - qy)
        };
        (0..self.edges.len())
            .min_by(|&i, &j| dist(&self.edges[i]).total_cmp(&dist(&self.edges[j])))
            .unwrap_or(0)
    }

    /// Where a filament that stepped from inside (px, py) to outside (nx, ny) ends: mirrored
    /// back across each reflecting edge it crossed (twice at a corner, as the rectangle mirrors
    /// x and then y), or None when it left through the outlet. A point still outside after a
    /// few mirrors (a step longer than a narrow spike of the field) stays where it was.
    fn bounce(&self, px: f64, py: f64, nx: f64, ny: f64) -> Option<(f64, f64)> {
        let (mut mx, mut my) = (nx, ny);
        for _ in 0..4 {
            let k = self.crossed(px, py, mx, my);
            if !self.reflect[k] {
                return None;
            }
            let e = &self.edges[k];
            let d = e.outside_m(mx, my);
            (mx, my) = (mx - 2.0 * d * e.normal[0], my - 2.0 * d * e.normal[1]);
            if self.contains(mx, my) {
                return Some((mx, my));
            }
        }
        Some((px, py))
    }
}

/// The plume's expected number of live filaments: released per second of the emission's duty
/// cycle times the time they spend crossing the field (at least 2 s, at most their maximum age),
/// at most 2^22. It sizes the filament store and the cost estimates.
pub fn expected_live_filaments(arena: &Arena) -> f64 {
    let cfg = &arena.plume;
    let crossing_s = arena
        .crossing_time_s()
        .clamp(2.0, 600.0)
        .min(cfg.max_age_s().max(1.0));
    let per_s = cfg.release_rate_per_s * arena.emission.open_s / arena.emission.period_s;
    (per_s * crossing_s).min((1u64 << 22) as f64)
}

/// The constants of one open-field filament step.
struct StepParams {
    dt_s: f64,
    /// sqrt(2 D dt): the white-noise walk's step.
    sigma: f64,
    /// The cluster velocity's exp(-dt / T) and s sqrt(1 - a^2).
    decay: f64,
    kick: f64,
    grow: f64,
    r2_max: f64,
    bounds: [f64; 4],
    /// Mean flow and downwind unit vector (u0, v0, dx, dy).
    flow: [f64; 4],
}

/// One SplitMix64 output (Steele, Lea and Flood 2014): a Weyl sequence through a 64-bit mixer,
/// which passes BigCrush; two multiplies a draw, so every filament can carry its own stream.
#[inline(always)]
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Two unit-variance uniform increments (along, across) from the high 32 bits of a draw.
/// Uniform increments with unit variance: the sum over many steps is Gaussian (central limit),
/// which is all the Wiener scaling needs, at a fraction of the cost of a normal deviate
/// (Duenweg and Paul 1991); 65536 levels leave the variance exact to 1e-9.
#[inline(always)]
fn increments(z: u64) -> (f64, f64) {
    const SCALE: f64 = 3.464_101_615_137_754_6 / 65_536.0; // sqrt(12) / 2^16
    const HALF: f64 = 32_767.5;
    // Through u16: a 16-bit integer converts to f64 in one instruction, a u64 does not.
    (
        ((z >> 32) as u16 as f64 - HALF) * SCALE,
        ((z >> 48) as u16 as f64 - HALF) * SCALE,
    )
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
        let capacity = ((expected_live_filaments(arena) * 2.0) as usize + 64).min(1 << 22);
        Plume {
            time_s: 0.0,
            wind,
            rng,
            emission: arena.emission.clone(),
            source: (arena.source.x_m, arena.source.y_m),
            bounds: [f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m],
            // The outward normals of the edges are -x, +x, -y, +y: an edge is the outlet when the
            // mean flow leaves through it (normal . downwind >= 0.7).
            // A turned or polygon field reflects at its own edges (`outline`), not its box's.
            reflect: [
                walls && f.is_rectangle() && -dx < 0.7,
                walls && f.is_rectangle() && dx < 0.7,
                walls && f.is_rectangle() && -dy < 0.7,
                walls && f.is_rectangle() && dy < 0.7,
            ],
            outline: (!f.is_rectangle()).then(|| Outline::new(f, walls, (dx, dy))),
            release_rate_per_s: cfg.release_rate_per_s,
            release_acc: 0.0,
            amount: cfg.amount_ppm_m3,
            r0_2: cfg.initial_radius_m * cfg.initial_radius_m,
            growth: cfg.growth_m2ps,
            diffusivity: cfg.diffusivity_m2ps,
            cluster_release_s: cfg.cluster_release_s,
            cluster_std_mps: cfg.cluster_velocity_std_mps,
            cluster_time_s: cfg.cluster_velocity_time_s,
            cluster_key: (i64::MIN, 0),
            cluster_template: (0.0, 0.0, 0),
            r2_max: cfg.removal_radius_m().powi(2),
            x: Vec::with_capacity(capacity),
            y: Vec::with_capacity(capacity),
            r2: Vec::with_capacity(capacity),
            cu: Vec::with_capacity(capacity),
            cv: Vec::with_capacity(capacity),
            cstream: Vec::with_capacity(capacity),
            stream: Vec::with_capacity(capacity),
            vel_u: Vec::with_capacity(capacity),
            vel_v: Vec::with_capacity(capacity),
            wake: Vec::with_capacity(capacity),
            counts: PlumeCounts::default(),
        }
    }

    /// A plume whose randomness is the plume stream of `seed` ([`crate::seeds`]).
    pub fn from_seed(arena: &Arena, seed: u64) -> Plume {
        Plume::new(arena, crate::seeds::stream(seed, crate::seeds::PLUME))
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The wind that carries the filaments (its meander advances with [`Plume::step`]).
    pub fn wind(&self) -> &WindField {
        &self.wind
    }

    /// Filaments released and removed since the plume was built.
    pub fn counts(&self) -> PlumeCounts {
        self.counts
    }

    /// Number of filaments alive now (released and not yet removed).
    pub fn live_filaments(&self) -> usize {
        self.x.len()
    }

    /// A view of the live filaments' centres and squared radii, without copying them.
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

    /// The cluster of a filament released at `t_s`: (valve opening, cluster within it).
    fn cluster_key_at(&self, t_s: f64) -> (i64, i64) {
        const EPS_S: f64 = 1e-9;
        let t = t_s - self.emission.phase_s;
        let opening = ((t + EPS_S) / self.emission.period_s).floor();
        let local = t - opening * self.emission.period_s;
        let within = ((local + EPS_S) / self.cluster_release_s).floor();
        (opening as i64, within as i64)
    }

    /// Releases one filament at the source now, in the current cluster: a new cluster starts at
    /// rest relative to the flow, with a stream of its own drawn from the plume's; later
    /// filaments of the cluster copy its state as it is now.
    fn release(&mut self) {
        let key = self.cluster_key_at(self.time_s);
        if key != self.cluster_key {
            self.cluster_key = key;
            self.cluster_template = (0.0, 0.0, self.rng.next_u64());
        }
        let (cu, cv, cstream) = self.cluster_template;
        self.x.push(self.source.0);
        self.y.push(self.source.1);
        self.r2.push(self.r0_2);
        self.cu.push(cu);
        self.cv.push(cv);
        self.cstream.push(cstream);
        self.stream.push(self.rng.next_u64());
        self.counts.released += 1;
    }

    /// Advances the plume by `dt_s` (> 0; the arena's plume step, which the meander's history
    /// is kept at): release while the valve is open at the start of the step, then move, grow
    /// and remove filaments, then advance the meander.
    ///
    /// A filament moves with the wind at its position (mean flow, meander, obstacles, walls),
    /// its cluster's velocity c and a Wiener-scaled random walk of diffusivity D (plus an
    /// obstacle's wake mixing). The cluster velocity is an Ornstein-Uhlenbeck process started at
    /// rest, c <- a c + s sqrt(1 - a^2) xi with a = exp(-dt / T) (exact for any dt), the
    /// Langevin model of a fluid parcel's velocity (Thomson 1987; Sawford 1991): clusters of one
    /// puff drift apart as t^(3/2) at first, Richardson's accelerating relative dispersion, and
    /// diffusively (K = s^2 T) later. Every increment is drawn along and across the wind.
    pub fn step(&mut self, dt_s: f64) {
        debug_assert!(dt_s > 0.0 && dt_s.is_finite());
        // a blank plume (no source amount) releases nothing: the control experiment
        if self.amount > 0.0 && self.emission.is_open(self.time_s) {
            self.release_acc += self.release_rate_per_s * dt_s;
            while self.release_acc >= 1.0 {
                self.release_acc -= 1.0;
                self.release();
            }
        }

        let sigma = (2.0 * self.diffusivity * dt_s).sqrt();
        let decay = (-dt_s / self.cluster_time_s).exp();
        let kick = self.cluster_std_mps * (1.0 - decay * decay).sqrt();
        let [_, _, dx, dy] = self.wind.mean_flow();
        let k = StepParams {
            dt_s,
            sigma,
            decay,
            kick,
            grow: self.growth * dt_s,
            r2_max: self.r2_max,
            bounds: self.bounds,
            flow: self.wind.mean_flow(),
        };
        let bounces = self
            .outline
            .as_ref()
            .is_some_and(|o| o.reflect.iter().any(|r| *r));
        let (left, faded) = if self.wind.is_free() && !bounces {
            self.step_free(&k)
        } else {
            self.step_general(&k)
        };
        if left + faded > 0 {
            self.remove_gone(left, faded);
        }
        // The cluster being released steps as its filaments did, for its later siblings.
        let (cu, cv, mut cstream) = self.cluster_template;
        let (ca, cb) = increments(splitmix64(&mut cstream));
        self.cluster_template = (
            decay * cu + kick * (ca * dx - cb * dy),
            decay * cv + kick * (ca * dy + cb * dx),
            cstream,
        );
        self.time_s += dt_s;
        self.wind.step(dt_s, &mut self.rng);
    }

    /// The common open-field step (see [`Plume::step`]): every filament moved by
    /// [`Plume::move_free`], then those that left the field or faded marked as gone (NaN x).
    /// Returns how many (left, faded).
    #[inline]
    fn step_free(&mut self, k: &StepParams) -> (u64, u64) {
        let [x0, x1, y0, y1] = k.bounds;
        let r2_max = k.r2_max;
        let (mut left, mut faded) = (0u64, 0u64);
        // The common open-field case: a branch-free loop over flat arrays (removal is flagged
        // and done afterwards), compiled for each combination of the two random forces, so
        // that a force that is off costs nothing (robot arenas have no white-noise walk,
        // the tunnels no cluster velocity).
        let any_out = match (k.sigma > 0.0, k.kick > 0.0) {
            (true, true) => self.move_free::<true, true>(k),
            (true, false) => self.move_free::<true, false>(k),
            (false, true) => self.move_free::<false, true>(k),
            (false, false) => self.move_free::<false, false>(k),
        };
        let outline = self.outline.as_ref();
        if any_out || outline.is_some() {
            for (x, (y, r2)) in self.x.iter_mut().zip(self.y.iter().zip(&self.r2)) {
                if *x < x0
                    || *x > x1
                    || *y < y0
                    || *y > y1
                    || outline.is_some_and(|o| !o.contains(*x, *y))
                {
                    left += 1;
                    *x = f64::NAN;
                } else if *r2 > r2_max {
                    faded += 1;
                    *x = f64::NAN;
                }
            }
        }
        (left, faded)
    }

    /// The step of a field with obstacles, a meander that is not free, or walls a filament
    /// bounces off (see [`Plume::step`]): the wind at every filament, then each moved, reflected
    /// or bounced, kept out of obstacles and grown; those that left or faded are marked as gone
    /// (NaN x). Returns how many (left, faded).
    #[inline]
    fn step_general(&mut self, k: &StepParams) -> (u64, u64) {
        let StepParams {
            dt_s,
            sigma,
            decay,
            kick,
            grow,
            r2_max,
            ..
        } = *k;
        let [x0, x1, y0, y1] = k.bounds;
        let [_, _, dx, dy] = k.flow;
        let n = self.x.len();
        let (mut left, mut faded) = (0u64, 0u64);
        let two_dt = 2.0 * dt_s;
        let [rx0, rx1, ry0, ry1] = self.reflect;
        let diffusivity = self.diffusivity;
        self.vel_u.resize(n, 0.0);
        self.vel_v.resize(n, 0.0);
        self.wake.resize(n, 0.0);
        self.wind.batch(
            &self.x,
            &self.y,
            &mut self.vel_u,
            &mut self.vel_v,
            &mut self.wake,
        );
        let wind = &self.wind;
        for i in 0..n {
            let (px, py) = (self.x[i], self.y[i]);
            let (xi, eta) = increments(splitmix64(&mut self.stream[i]));
            let extra = self.wake[i];
            let s = if extra > 0.0 {
                ((diffusivity + extra) * two_dt).sqrt()
            } else {
                sigma
            };
            let (cu, cv) = (self.cu[i], self.cv[i]);
            let mut nx = px + (self.vel_u[i] + cu) * dt_s + s * (xi * dx - eta * dy);
            let mut ny = py + (self.vel_v[i] + cv) * dt_s + s * (xi * dy + eta * dx);
            if kick > 0.0 {
                let (ca, cb) = increments(splitmix64(&mut self.cstream[i]));
                self.cu[i] = decay * cu + kick * (ca * dx - cb * dy);
                self.cv[i] = decay * cv + kick * (ca * dy + cb * dx);
            }
            if (rx0 && nx < x0) || (rx1 && nx > x1) {
                nx = reflect(nx, x0, x1);
            }
            if (ry0 && ny < y0) || (ry1 && ny > y1) {
                ny = reflect(ny, y0, y1);
            }
            let mut gone = false;
            if let Some(o) = &self.outline
                && !o.contains(nx, ny)
            {
                match o.bounce(px, py, nx, ny) {
                    Some(p) => (nx, ny) = p,
                    None => gone = true,
                }
            }
            if !wind.project_out(&mut nx, &mut ny) {
                // Trapped between overlapping obstacles: stay at the last free position.
                (nx, ny) = (px, py);
            }
            let r2 = self.r2[i] + grow;
            self.r2[i] = r2;
            if gone
                || nx < x0
                || nx > x1
                || ny < y0
                || ny > y1
                || self.outline.as_ref().is_some_and(|o| !o.contains(nx, ny))
            {
                left += 1;
                nx = f64::NAN;
            } else if r2 > r2_max {
                faded += 1;
                nx = f64::NAN;
            }
            self.x[i] = nx;
            self.y[i] = ny;
        }
        (left, faded)
    }

    /// Removes the filaments marked as gone (NaN x), keeping the others in order, and counts
    /// them. Rare (about one step in ten); no allocation.
    fn remove_gone(&mut self, left: u64, faded: u64) {
        let mut w = 0;
        for r in 0..self.x.len() {
            if !self.x[r].is_nan() {
                self.x[w] = self.x[r];
                self.y[w] = self.y[r];
                self.r2[w] = self.r2[r];
                self.cu[w] = self.cu[r];
                self.cv[w] = self.cv[r];
                self.cstream[w] = self.cstream[r];
                self.stream[w] = self.stream[r];
                w += 1;
            }
        }
        self.x.truncate(w);
        self.y.truncate(w);
        self.r2.truncate(w);
        self.cu.truncate(w);
        self.cv.truncate(w);
        self.cstream.truncate(w);
        self.stream.truncate(w);
        self.counts.left += left;
        self.counts.faded += faded;
    }

    /// Moves every filament of an open field by one step (see [`Plume::step`]); `WALK` and
    /// `CLUSTER` say whether the white-noise walk and the cluster velocity are on (a force that
    /// is off is exactly zero, so leaving it out changes nothing). Returns true when some
    /// filament left the field or faded.
    #[inline(always)]
    fn move_free<const WALK: bool, const CLUSTER: bool>(&mut self, k: &StepParams) -> bool {
        let n = self.x.len();
        let [x0, x1, y0, y1] = k.bounds;
        let [u0, v0, dx, dy] = k.flow;
        let mut any_out = false;
        // First the meander at every filament (a short loop of table look-ups), then the rest:
        // two short loops keep their values in registers where one long one spills them.
        self.vel_v.resize(n, 0.0);
        let meander = self.wind.meander();
        for ((m, x), y) in self.vel_v.iter_mut().zip(&self.x).zip(&self.y) {
            *m = meander.at(*x, *y);
        }
        // Slices of one length, so that indexing needs no bounds checks in the loop.
        let (xs, ys, r2s) = (&mut self.x[..n], &mut self.y[..n], &mut self.r2[..n]);
        let (cus, cvs) = (&mut self.cu[..n], &mut self.cv[..n]);
        let (streams, cstreams) = (&mut self.stream[..n], &mut self.cstream[..n]);
        let ms = &self.vel_v[..n];
        for i in 0..n {
            let (px, py) = (xs[i], ys[i]);
            let m = ms[i];
            let mut nx = px + (u0 - m * dy) * k.dt_s;
            let mut ny = py + (v0 + m * dx) * k.dt_s;
            if WALK {
                let (xi, eta) = increments(splitmix64(&mut streams[i]));
                nx += k.sigma * (xi * dx - eta * dy);
                ny += k.sigma * (xi * dy + eta * dx);
            }
            if CLUSTER {
                let (cu, cv) = (cus[i], cvs[i]);
                nx += cu * k.dt_s;
                ny += cv * k.dt_s;
                let (ca, cb) = increments(splitmix64(&mut cstreams[i]));
                cus[i] = k.decay * cu + k.kick * (ca * dx - cb * dy);
                cvs[i] = k.decay * cv + k.kick * (ca * dy + cb * dx);
            }
            xs[i] = nx;
            ys[i] = ny;
            let r2 = r2s[i] + k.grow;
            r2s[i] = r2;
            any_out |= (nx < x0) | (nx > x1) | (ny < y0) | (ny > y1) | (r2 > k.r2_max);
        }
        any_out
    }

    /// Concentration at (x, y), ppm: sum of Q / ((2 pi)^(3/2) R^3) exp(-|x - p|^2 / (2 R^2)).
    #[inline]
    pub fn concentration_ppm(&self, x: f64, y: f64) -> f64 {
        let mut c = 0.0;
        let cut2 = CUTOFF_RADII * CUTOFF_RADII;
        for ((px, py), r2) in self.x.iter().zip(&self.y).zip(&self.r2) {
            let ex = x - px;
            let ey = y - py;
            let d2 = ex * ex + ey * ey;
            if d2 < cut2 * r2 {
                let inv = 1.0 / r2;
                c += exp_neg(-0.5 * d2 * inv) * inv * inv.sqrt();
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

/// The plume as the floor sensor array reads it.
impl crate::sensor::ConcentrationField for Plume {
    fn concentrations_ppm(&self, points: &[(f64, f64)], out: &mut [f64]) {
        Plume::concentrations_ppm(self, points, out);
    }
}

/// e^x for -12.5 <= x <= 0 (the Gaussian within the cut-off), to a relative error below 1e-8
/// (far below the sensor's noise): x = k ln 2 + r with |r| <= ln 2 / 2, e^r by its degree-7
/// Taylor polynomial, times 2^k.
/// About three times cheaper than the library exp, which has to handle every input.
#[inline]
pub(crate) fn exp_neg(x: f64) -> f64 {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Round to nearest by the 1.5 * 2^52 trick (f64::round is a library call on baseline x86-64).
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let k = (x * std::f64::consts::LOG2_E + MAGIC) - MAGIC;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^k for k in -19..=0 by building the exponent bits.
    p * f64::from_bits(((k as i64 + 1023) as u64) << 52)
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
        // The 5-radius cut-off drops exp(-12.5) = 3.7e-6 of the plane integral.
        assert!((sum / expect - 1.0).abs() < 1e-5, "{sum} vs {expect}");
    }

    #[test]
    fn the_meander_is_the_source_value_one_travel_time_ago() {
        let a = arena("robot-open");
        let mut p = Plume::from_seed(&a, 4);
        let dt = a.steps.plume_s;
        let mut at_source = Vec::new();
        for _ in 0..400 {
            at_source.push(p.wind().meander_at_source_mps());
            p.step(dt);
        }
        at_source.push(p.wind().meander_at_source_mps());
        let w = p.wind();
        // 0.85 m downwind, 0.2 m off axis: 1 s = 200 steps ago, whatever the cross-wind offset.
        let now = at_source.len() - 1;
        for (x, y, steps) in [(0.85, 0.2, 200usize), (0.425, -0.3, 100), (1.275, 0.0, 300)] {
            let m = w.meander_mps(x, y);
            assert!((m - at_source[now - steps]).abs() < 1e-12, "{x}, {y}");
        }
        // Half-way between two entries: linear.
        let m = w.meander_mps(0.85 + 0.5 * 0.85 * dt, 0.0);
        assert!((m - 0.5 * (at_source[now - 200] + at_source[now - 201])).abs() < 1e-12);
        // Upwind of the source: now.
        assert_eq!(w.meander_mps(-0.1, 0.0), at_source[now]);
        assert!(w.meander_mps(0.5, 0.0) != 0.0);
    }

    #[test]
    fn fast_exp_matches_the_library() {
        let mut worst: f64 = 0.0;
        for i in 0..=125_000 {
            let x = -(i as f64) * 1e-4;
            worst = worst.max((exp_neg(x) / x.exp() - 1.0).abs());
        }
        assert!(worst < 1e-8, "worst relative error {worst:e}");
    }

    #[test]
    fn batch_wind_matches_the_pointwise_wind() {
        let mut a = arena("tunnel-obstacle");
        a.obstacles.push(crate::arena::Obstacle::Box {
            x_m: 0.4,
            y_m: 0.03,
            size_x_m: 0.03,
            size_y_m: 0.05,
            angle_rad: 0.3,
        });
        let mut p = Plume::from_seed(&a, 8);
        // t = 1.65 s: the second pulse is 0.3-0.45 m downwind, in the cylinder's wake.
        for _ in 0..330 {
            p.step(0.005);
        }
        let n = p.live_filaments();
        assert!(n > 10);
        let (mut u, mut v, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        p.wind().batch(&p.x, &p.y, &mut u, &mut v, &mut e);
        let mut in_wake = 0;
        for i in 0..n {
            let (pu, pv) = p.wind().velocity(p.x[i], p.y[i]);
            let pe = p.wind().wake_diffusivity_m2ps(p.x[i], p.y[i]);
            assert!((pu - u[i]).abs() < 1e-12 && (pv - v[i]).abs() < 1e-12);
            assert!((pe - e[i]).abs() < 1e-15);
            in_wake += (pe > 0.0) as usize;
        }
        assert!(in_wake > 0);
    }

    #[test]
    fn reflect_stays_inside() {
        assert_eq!(reflect(-0.1, 0.0, 1.0), 0.1);
        assert_eq!(reflect(1.2, 0.0, 1.0), 0.8);
        assert_eq!(reflect(0.5, 0.0, 1.0), 0.5);
    }
}
