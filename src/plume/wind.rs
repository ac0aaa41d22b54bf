//! The wind (docs/MODELS.md section 3): the fan's uniform mean flow U; a meander, the lateral
//! velocity of eddies larger than the plume, drawn in the wind frame at the source and carried
//! downwind with the mean flow; the potential flow around each obstacle with extra mixing in its
//! wake; and side walls that the flow does not cross.
//!
//! Meander: at the source, the lateral velocity V(t) (positive to the left of downwind) is
//! coloured noise, V = H(s) w with H(s) = G w0^2 / (s^2 + 2 z w0 s + w0^2) driven by unit white
//! noise w [lit: Farrell et al. 2002, as in pompy, who drive the same filter at a domain's
//! corners]. Downwind of the source it is the value that left the source a travel time earlier,
//! m(x, t) = V(t - xi / U), xi the distance downwind of the source: the eddies are advected
//! with the mean flow [lit: Taylor's frozen-turbulence hypothesis, 1938]. So the instantaneous
//! plume snakes (Farrell et al. 2002: "a time varying sinuous form"), each puff leaving the
//! source in the direction of the gust it was born in, and the whole plume 1.5 m downwind
//! swings by V T with T = 1.76 s. The value depends only on the distance downwind, so an arena
//! turned about its source sees the same meander turned.
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::arena::{Arena, Boundary, Obstacle};
use crate::motion::Rot2;

/// One obstacle as the flow sees it. Boxes are treated, for the flow only, as the circle of equal
/// area; puffs are still kept out of the exact box (see `project_out`).
#[derive(Debug, Clone)]
pub(crate) struct FlowObstacle {
    pub cx: f64,
    pub cy: f64,
    /// Radius of the (equivalent) circle of the potential flow, m.
    pub a: f64,
    pub a2: f64,
    pub shape: Shape,
    /// Free-stream velocity at the centre (mean + meander), refreshed every step.
    pub vx_inf: f64,
    pub vy_inf: f64,
    /// Wake, refreshed with the free stream: its direction, peak extra diffusivity and length.
    pub wake_ux: f64,
    pub wake_uy: f64,
    pub wake_peak_m2ps: f64,
    pub wake_length_m: f64,
    pub wake_inv_length: f64,
    /// 1 / (1.25 a)^2: the wake's Gaussian width across.
    pub wake_inv_b2: f64,
}

impl FlowObstacle {
    /// An obstacle of flow radius `a` at (cx, cy); the free stream and the wake are set later,
    /// once the mean flow is known.
    fn at(cx: f64, cy: f64, a: f64, shape: Shape) -> FlowObstacle {
        FlowObstacle {
            cx,
            cy,
            a,
            a2: a * a,
            shape,
            vx_inf: 0.0,
            vy_inf: 0.0,
            wake_ux: 1.0,
            wake_uy: 0.0,
            wake_peak_m2ps: 0.0,
            wake_length_m: 0.0,
            wake_inv_length: 0.0,
            wake_inv_b2: 1.0 / (1.5625 * a * a),
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum Shape {
    Circle,
    /// Half sizes and the rotation of the box.
    Box {
        hx: f64,
        hy: f64,
        rot: Rot2,
    },
}

/// What one obstacle adds at (x, y): the potential-flow velocity (du, dv) and the wake's extra
/// diffusivity. Branch-free, so that [`WindField::batch`] runs it over many points cheaply.
#[inline(always)]
fn obstacle_effect(o: &FlowObstacle, x: f64, y: f64) -> (f64, f64, f64) {
    // Potential flow around a circle of radius a in the free stream V:
    // u + i v = -a^2 conj(V) / conj(z)^2, z = (x - cx) + i (y - cy).
    let ex = x - o.cx;
    let ey = y - o.cy;
    let r2 = (ex * ex + ey * ey).max(o.a2);
    let k = o.a2 / (r2 * r2);
    let c = ex * ex - ey * ey;
    let s = 2.0 * ex * ey;
    let du = -k * (o.vx_inf * c + o.vy_inf * s);
    let dv = -k * (o.vx_inf * s - o.vy_inf * c);
    // Wake: behind the obstacle along its free stream, for wake_length_m.
    let along = ex * o.wake_ux + ey * o.wake_uy;
    let across = -ex * o.wake_uy + ey * o.wake_ux;
    let f = along * o.wake_inv_length;
    let q = across * across * o.wake_inv_b2;
    let w = o.wake_peak_m2ps * super::exp_neg(-0.5 * q.min(25.0)) * (1.0 - f);
    let inside = f > 0.0 && f < 1.0 && q < 25.0;
    (du, dv, if inside { w } else { 0.0 })
}

/// The wind field of one arena. Plain data; [`WindField::step`] advances the meander.
#[derive(Debug, Clone)]
pub struct WindField {
    speed_mps: f64,
    /// Downwind unit vector.
    dx: f64,
    dy: f64,
    x0: f64,
    y0: f64,
    /// The source, where the meander is drawn.
    sx: f64,
    sy: f64,
    /// Meander filter: gain, damping, natural frequency.
    gain: f64,
    zeta: f64,
    omega: f64,
    /// The meander's lateral velocity at the source and its rate.
    v: f64,
    vdot: f64,
    /// V at the source, one entry per history step (newest at `head`); its length is a power
    /// of two (`mask` + 1) covering the longest travel time across the field.
    history: Vec<f64>,
    head: usize,
    mask: usize,
    /// Time between history entries, s (the arena's plume step) and the time not yet recorded.
    history_dt_s: f64,
    history_acc_s: f64,
    /// 1 / (U history_dt): history entries per metre downwind; the last usable fractional index.
    entries_per_m: f64,
    last_entry: f64,
    pub(crate) obstacles: Vec<FlowObstacle>,
    wake_mixing: f64,
    wake_length_diameters: f64,
    /// Side walls (walled field only): wall-normal flow ramps to zero within this distance.
    wall_x: Option<f64>,
    wall_y: Option<f64>,
    x1: f64,
    y1: f64,
    /// Side walls of a turned or polygon walled field (empty otherwise): each edge the mean
    /// flow runs along, and the depth of its layer, m.
    side_walls: Vec<(crate::arena::Edge, f64)>,
}

impl WindField {
    /// The wind of a validated arena.
    pub fn new(arena: &Arena) -> WindField {
        let f = &arena.field;
        let (dx, dy) = arena.wind.downwind();
        let cfg = &arena.plume;
        let obstacles = arena
            .obstacles
            .iter()
            .map(|o| match *o {
                Obstacle::Circle { x_m, y_m, radius_m } => {
                    FlowObstacle::at(x_m, y_m, radius_m, Shape::Circle)
                }
                Obstacle::Box {
                    x_m,
                    y_m,
                    size_x_m,
                    size_y_m,
                    angle_rad,
                } => {
                    // The potential flow of the circle of equal area; filaments still keep out
                    // of the exact box.
                    let a = (size_x_m * size_y_m / std::f64::consts::PI).sqrt();
                    let shape = Shape::Box {
                        hx: 0.5 * size_x_m,
                        hy: 0.5 * size_y_m,
                        rot: Rot2::new(angle_rad),
                    };
                    FlowObstacle::at(x_m, y_m, a, shape)
                }
            })
            .collect();
        // A wall is a side wall when the mean flow runs along it; the edges the flow crosses are
        // the tunnel's inlet and outlet screens.
        let (wall_x, wall_y) = match f.boundary {
            Boundary::Open => (None, None),
            // A turned or polygon field's side walls are its edges (below).
            Boundary::Walls if !f.is_rectangle() => (None, None),
            Boundary::Walls => (
                (dx.abs() < 0.7).then_some(cfg.wall_layer_fraction * f.width_m()),
                (dy.abs() < 0.7).then_some(cfg.wall_layer_fraction * f.height_m()),
            ),
        };
        // The same rule for each edge of a turned or polygon walled field: a side wall where the
        // flow runs along it (|normal . downwind| < 0.7), its layer the same fraction of the
        // field's depth behind it.
        let side_walls = if f.boundary == Boundary::Walls && !f.is_rectangle() {
            let vertices = f.vertices();
            f.edges()
                .into_iter()
                .filter(|e| (e.normal[0] * dx + e.normal[1] * dy).abs() < 0.7)
                .map(|e| {
                    let depth = vertices
                        .iter()
                        .map(|v| -e.outside_m(v[0], v[1]))
                        .fold(0.0, f64::max);
                    (e, cfg.wall_layer_fraction * depth)
                })
                .collect()
        } else {
            Vec::new()
        };
        // History: the longest travel time from the source to a corner of the field.
        let (sx, sy) = (arena.source.x_m, arena.source.y_m);
        let reach_m = [
            (f.x_min_m, f.y_min_m),
            (f.x_max_m, f.y_min_m),
            (f.x_min_m, f.y_max_m),
            (f.x_max_m, f.y_max_m),
        ]
        .iter()
        .map(|&(x, y)| (x - sx) * dx + (y - sy) * dy)
        .fold(0.0, f64::max);
        let history_dt_s = arena.steps.plume_s;
        let speed = arena.wind.speed_mps.max(1e-6);
        let entries = (reach_m / (speed * history_dt_s)).ceil() + 3.0;
        let len = (entries.min(MAX_HISTORY as f64) as usize).next_power_of_two();
        let mut w = WindField {
            speed_mps: arena.wind.speed_mps,
            dx,
            dy,
            x0: f.x_min_m,
            y0: f.y_min_m,
            x1: f.x_max_m,
            y1: f.y_max_m,
            sx,
            sy,
            gain: cfg.meander_gain,
            zeta: cfg.meander_damping,
            omega: cfg.meander_omega_radps,
            v: 0.0,
            vdot: 0.0,
            history: vec![0.0; len],
            head: 0,
            mask: len - 1,
            history_dt_s,
            history_acc_s: 0.0,
            entries_per_m: 1.0 / (speed * history_dt_s),
            last_entry: (len - 2) as f64,
            obstacles,
            wake_mixing: cfg.wake_mixing,
            wake_length_diameters: cfg.wake_length_diameters,
            wall_x,
            wall_y,
            side_walls,
        };
        w.refresh_free_stream();
        w
    }

    /// True when the meander is switched off (gain 0): the step then skips it.
    pub fn meander_enabled(&self) -> bool {
        self.gain > 0.0
    }

    /// Starts the meander in its stationary distribution, so that a trial does not begin with a
    /// straight plume: V and its rate from the continuous-time stationary variances of the
    /// filter; the history (the field before the first step) holds that V.
    pub fn randomise_meander<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        if !self.meander_enabled() {
            return;
        }
        // For x'' + 2 z w x' + w^2 x = G w^2 xi: var(x) = G^2 w / (4 z), var(x') = G^2 w^3 / (4 z).
        let sd_v = self.gain * (self.omega / (4.0 * self.zeta)).sqrt();
        let sd_vdot = sd_v * self.omega;
        let a: f64 = StandardNormal.sample(rng);
        let b: f64 = StandardNormal.sample(rng);
        self.v = sd_v * a;
        self.vdot = sd_vdot * b;
        self.history.fill(self.v);
        self.refresh_free_stream();
    }

    /// Advances the meander at the source by `dt_s` with Euler-Maruyama (the white noise scaled
    /// by sqrt(dt), velocity updated with the new rate: semi-implicit, stable for w dt < 2) and
    /// records it once per history step. The increment is a unit-variance uniform (16 bits of
    /// one random word): the filter sums hundreds of them per correlation time, so the forcing is
    /// Gaussian where it matters (Duenweg and Paul 1991), at the cost of one word a step.
    pub fn step<R: Rng + ?Sized>(&mut self, dt_s: f64, rng: &mut R) {
        if self.meander_enabled() {
            const SCALE: f64 = 3.464_101_615_137_754_6 / 65_536.0; // sqrt(12) / 2^16
            let w2 = self.omega * self.omega;
            let kick = self.gain * w2 * dt_s.sqrt();
            let damp = 2.0 * self.zeta * self.omega;
            let bits = rng.next_u64();
            let xi = ((bits >> 48) as f64 - 32_767.5) * SCALE;
            self.vdot += (-damp * self.vdot - w2 * self.v) * dt_s + kick * xi;
            self.v += self.vdot * dt_s;
            // One entry per history step (the arena's plume step, so one a step).
            self.history_acc_s += dt_s;
            while self.history_acc_s > 0.5 * self.history_dt_s {
                self.history_acc_s -= self.history_dt_s;
                self.head = (self.head + 1) & self.mask;
                self.history[self.head] = self.v;
            }
        }
        self.refresh_free_stream();
    }

    /// The meander's lateral velocity at the source now, m/s (positive to the left of downwind).
    pub fn meander_at_source_mps(&self) -> f64 {
        self.v
    }

    /// The meander as the filament step reads it (no borrow of the whole field).
    #[inline]
    pub(crate) fn meander(&self) -> Meander<'_> {
        Meander {
            history: &self.history,
            head: self.head,
            mask: self.mask,
            sx: self.sx,
            sy: self.sy,
            dx: self.dx,
            dy: self.dy,
            entries_per_m: self.entries_per_m,
            last_entry: self.last_entry,
        }
    }

    fn refresh_free_stream(&mut self) {
        for k in 0..self.obstacles.len() {
            let (cx, cy) = (self.obstacles[k].cx, self.obstacles[k].cy);
            let (u, v) = self.base_velocity(cx, cy);
            let speed = u.hypot(v);
            let mixing = self.wake_mixing;
            let length = self.wake_length_diameters;
            let o = &mut self.obstacles[k];
            o.vx_inf = u;
            o.vy_inf = v;
            if speed > 0.0 {
                o.wake_ux = u / speed;
                o.wake_uy = v / speed;
            }
            o.wake_peak_m2ps = mixing * speed * o.a;
            o.wake_length_m = length * 2.0 * o.a;
            o.wake_inv_length = if o.wake_length_m > 0.0 {
                1.0 / o.wake_length_m
            } else {
                0.0
            };
        }
    }

    /// The meander's lateral velocity at (x, y), m/s (positive to the left of downwind): V at
    /// the source one travel time (distance downwind / U) ago; upwind of the source, V now.
    #[inline]
    pub fn meander_mps(&self, x: f64, y: f64) -> f64 {
        self.meander().at(x, y)
    }

    /// True when the velocity is the mean flow plus the meander only (no obstacle, no wall).
    pub(crate) fn is_free(&self) -> bool {
        self.obstacles.is_empty()
            && self.wall_x.is_none()
            && self.wall_y.is_none()
            && self.side_walls.is_empty()
    }

    /// The mean flow (u0, v0) and the downwind unit vector (dx, dy): the free flow at a point
    /// with meander m is (u0 - m dy, v0 + m dx).
    pub(crate) fn mean_flow(&self) -> [f64; 4] {
        [
            self.speed_mps * self.dx,
            self.speed_mps * self.dy,
            self.dx,
            self.dy,
        ]
    }

    /// Mean flow plus meander, without obstacles or walls.
    #[inline]
    fn base_velocity(&self, x: f64, y: f64) -> (f64, f64) {
        let m = self.meander_mps(x, y);
        (
            self.speed_mps * self.dx - m * self.dy,
            self.speed_mps * self.dy + m * self.dx,
        )
    }

    /// The air velocity at (x, y), m/s.
    #[inline]
    pub fn velocity(&self, x: f64, y: f64) -> (f64, f64) {
        let (mut u, mut v) = self.base_velocity(x, y);
        for o in &self.obstacles {
            let (du, dv, _) = obstacle_effect(o, x, y);
            u += du;
            v += dv;
        }
        self.wall_damped(x, y, u, v)
    }

    /// The extra diffusivity of obstacle wakes at (x, y), m^2/s: wake_mixing |V| a on the
    /// wake's centre line just behind the obstacle, Gaussian across (standard deviation 1.25 a),
    /// falling linearly to zero at the wake's end.
    #[inline]
    pub fn wake_diffusivity_m2ps(&self, x: f64, y: f64) -> f64 {
        self.obstacles
            .iter()
            .map(|o| obstacle_effect(o, x, y).2)
            .sum()
    }

    /// Velocity and wake diffusivity at many points inside the field at once (the same values
    /// as [`WindField::velocity`] and [`WindField::wake_diffusivity_m2ps`]). Loops run over the
    /// points for one obstacle at a time: short bodies without branches, which the processor
    /// overlaps (or the compiler vectorises) instead of waiting on each division.
    pub(crate) fn batch(
        &self,
        xs: &[f64],
        ys: &[f64],
        u: &mut [f64],
        v: &mut [f64],
        extra: &mut [f64],
    ) {
        let [u0, v0, dx, dy] = self.mean_flow();
        let meander = self.meander();
        for ((((x, y), u), v), e) in xs
            .iter()
            .zip(ys)
            .zip(u.iter_mut())
            .zip(v.iter_mut())
            .zip(extra.iter_mut())
        {
            let m = meander.at(*x, *y);
            *u = u0 - m * dy;
            *v = v0 + m * dx;
            *e = 0.0;
        }
        for o in &self.obstacles {
            for ((((x, y), u), v), e) in xs
                .iter()
                .zip(ys)
                .zip(u.iter_mut())
                .zip(v.iter_mut())
                .zip(extra.iter_mut())
            {
                let (du, dv, de) = obstacle_effect(o, *x, *y);
                *u += du;
                *v += dv;
                *e += de;
            }
        }
        if self.wall_x.is_some() || self.wall_y.is_some() || !self.side_walls.is_empty() {
            for (((x, y), u), v) in xs.iter().zip(ys).zip(u.iter_mut()).zip(v.iter_mut()) {
                (*u, *v) = self.wall_damped(*x, *y, *u, *v);
            }
        }
    }

    /// Side walls: the wall-normal component falls linearly to zero across the wall layer.
    #[inline]
    fn wall_damped(&self, x: f64, y: f64, mut u: f64, mut v: f64) -> (f64, f64) {
        if let Some(layer) = self.wall_y {
            let d = (y - self.y0).min(self.y1 - y).max(0.0);
            v *= (d / layer).min(1.0);
        }
        if let Some(layer) = self.wall_x {
            let d = (x - self.x0).min(self.x1 - x).max(0.0);
            u *= (d / layer).min(1.0);
        }
        for (e, layer) in &self.side_walls {
            // Within the layer of this edge (and beside it, not beyond its ends): the component
            // along its normal falls to zero at the wall.
            let d = (-e.outside_m(x, y)).max(0.0);
            let t = e.along(x, y);
            if d < *layer && (0.0..=1.0).contains(&t) {
                let vn = u * e.normal[0] + v * e.normal[1];
                let keep = d / layer;
                u -= (1.0 - keep) * vn * e.normal[0];
                v -= (1.0 - keep) * vn * e.normal[1];
            }
        }
        (u, v)
    }

    /// Moves (x, y) out of every obstacle it lies in, onto the nearest surface point. Returns
    /// false when the point is still inside one: overlapping obstacles can push it from one
    /// into another, so the passes repeat (at most [`PROJECTION_PASSES`]); the caller then keeps
    /// the filament where it was (found by the property test `no_filament_centre_is_ever_inside_an_obstacle`).
    #[inline]
    pub(crate) fn project_out(&self, x: &mut f64, y: &mut f64) -> bool {
        for _ in 0..PROJECTION_PASSES {
            // One obstacle: a single push always ends outside it.
            if !self.project_out_once(x, y) || self.obstacles.len() == 1 {
                return true;
            }
        }
        !self.project_out_once(x, y)
    }

    /// One pass of [`Self::project_out`]; true when it moved the point.
    #[inline]
    fn project_out_once(&self, x: &mut f64, y: &mut f64) -> bool {
        const PUSH: f64 = 1.0 + 1e-9;
        let mut moved = false;
        for o in &self.obstacles {
            let (ex, ey) = (*x - o.cx, *y - o.cy);
            match o.shape {
                Shape::Circle => {
                    let r2 = ex * ex + ey * ey;
                    if r2 < o.a2 {
                        let r = r2.sqrt();
                        let (nx, ny) = if r > 0.0 {
                            (ex / r, ey / r)
                        } else {
                            (-self.dy, self.dx)
                        };
                        *x = o.cx + nx * o.a * PUSH;
                        *y = o.cy + ny * o.a * PUSH;
                        moved = true;
                    }
                }
                Shape::Box { hx, hy, rot } => {
                    let (mut lx, mut ly) = rot.to_local(ex, ey);
                    if lx.abs() < hx && ly.abs() < hy {
                        if hx - lx.abs() < hy - ly.abs() {
                            lx = hx.copysign(lx) * PUSH;
                        } else {
                            ly = hy.copysign(ly) * PUSH;
                        }
                        (*x, *y) = rot.to_world_at(o.cx, o.cy, lx, ly);
                        moved = true;
                    }
                }
            }
        }
        moved
    }
}

/// The meander's history as the filament loop reads it: [`Meander::at`] is the lateral
/// velocity at a point.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Meander<'a> {
    history: &'a [f64],
    head: usize,
    mask: usize,
    sx: f64,
    sy: f64,
    dx: f64,
    dy: f64,
    entries_per_m: f64,
    last_entry: f64,
}

impl Meander<'_> {
    /// V at the source a travel time ago (linear between history entries; beyond the history,
    /// its oldest entry; upwind of the source, V now), m/s.
    #[inline(always)]
    pub(crate) fn at(&self, x: f64, y: f64) -> f64 {
        // Round-to-nearest by the 1.5 * 2^52 trick (a saturating float-to-int cast costs more):
        // i = round(f - 1/2) is floor(f), or floor(f) - 1 when f is whole, and w = f - i is in
        // [0, 1] either way, so the interpolation is right in both cases.
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        let along = (x - self.sx) * self.dx + (y - self.sy) * self.dy;
        let f = (along * self.entries_per_m).clamp(0.0, self.last_entry);
        let t = (f - 0.5) + MAGIC;
        let i = t.to_bits() as u32 as usize;
        let w = f - (t - MAGIC);
        let a = self.history[self.head.wrapping_sub(i) & self.mask];
        let b = self.history[self.head.wrapping_sub(i + 1) & self.mask];
        a + w * (b - a)
    }
}

/// At most this many meander history entries (8 MiB); a field so long (or a wind so slow) that
/// it needs more sees the oldest entry's meander beyond the last.
const MAX_HISTORY: usize = 1 << 20;

/// Passes of [`WindField::project_out`] over overlapping obstacles before a filament is kept
/// where it was instead.
const PROJECTION_PASSES: usize = 4;
