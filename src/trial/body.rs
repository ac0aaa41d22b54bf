//! The bodies the core can move: the Mecanum robot in its rapier world, and a kinematic point
//! (the moth-scale agent, and the synthetic moth's body).
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::arena::Arena;
use crate::controller::Pace;
use crate::motion::{BodyVelocity, Pose2, Rot2};
use crate::world::World;

/// What a run moves.
pub enum Body {
    /// The Mecanum robot: its rapier world, wheels that slip, motors and feedforward loop.
    Robot(Box<World>),
    /// A kinematic point body (moth scale).
    Point(PointBody),
}

impl Body {
    /// The body's pose in the arena's world frame.
    pub fn pose(&self) -> Pose2 {
        match self {
            Body::Robot(w) => w.pose(),
            Body::Point(p) => p.pose(),
        }
    }

    /// The pose the body was placed at, exactly as given.
    pub fn start_pose(&self) -> Pose2 {
        match self {
            Body::Robot(w) => w.start_pose(),
            Body::Point(p) => p.start,
        }
    }

    /// World position of the body's gas sensor inlet, m.
    pub fn sensor_position(&self) -> (f64, f64) {
        match self {
            Body::Robot(w) => w.sensor_position(),
            Body::Point(p) => p.sensor_position(),
        }
    }

    /// Sets the body-frame velocity to hold from now on (the robot turns it into PWM through its
    /// feedforward loop; the point clamps it to its limits).
    pub fn command(&mut self, v: BodyVelocity) {
        match self {
            Body::Robot(w) => w.command(v),
            Body::Point(p) => p.command(v),
        }
    }

    /// Advances the body by one physics step of `dt_s` (the robot's world steps by its own
    /// physics step, which is the arena's).
    pub fn step(&mut self, arena: &Arena, dt_s: f64) {
        match self {
            Body::Robot(w) => w.step(),
            Body::Point(p) => p.step(arena, dt_s),
        }
    }

    /// True when every number of the body's state is finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Body::Robot(w) => w.is_finite(),
            Body::Point(p) => {
                let q = p.pose();
                q.x_m.is_finite() && q.y_m.is_finite() && q.heading_rad.is_finite()
            }
        }
    }
}

/// The moth-scale point agent's geometry and limits (SI units). Defaults follow the paper's
/// silkworm moth (section 2: a body about 30 x 10 mm with antennae about 6 mm long).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointAgent {
    /// Half the body's width, kept clear of walls and obstacles, m [paper: 10 mm wide: 0.005].
    pub body_radius_m: f64,
    /// The sensor (the antennae's tips) ahead of the body centre, m [paper: half the 30 mm body
    /// plus 6 mm antennae: 0.021].
    pub sensor_ahead_m: f64,
    /// Fastest speed the agent executes, m/s; faster commands are scaled down [ours: 0.05, about
    /// twice the moth's 26 mm/s surge, docs/MODELS.md 9].
    pub max_speed_mps: f64,
    /// Fastest turn the agent executes, rad/s; faster commands are clamped [ours: 4, four times
    /// the moth's pivot turns of about 1 rad/s, docs/MODELS.md 9].
    pub max_turn_radps: f64,
    /// Over what time it executes a displacement its controller asks for. Default
    /// [`Pace::MothSpeed`]: the GP's output spans three 15 Hz frames (0.2 s); executed within
    /// one 0.07 s control period it would move the agent at about three times the moth's speed
    /// (the paper: silkworm moths walk at about 11 mm/s, section 3.3), so the agent moves a
    /// third of it per frame, at the moth's speed.
    pub pace: Pace,
}

impl Default for PointAgent {
    fn default() -> Self {
        PointAgent {
            body_radius_m: 0.005,
            sensor_ahead_m: 0.021,
            max_speed_mps: 0.05,
            max_turn_radps: 4.0,
            pace: Pace::MothSpeed,
        }
    }
}

// Every field is a validated finite number (or an enum), so equality is an equivalence.
impl Eq for PointAgent {}

impl PointAgent {
    /// Checks every value; `(field, problem)` on failure.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (name, v) in [
            ("max_speed_mps", self.max_speed_mps),
            ("max_turn_radps", self.max_turn_radps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((name.into(), format!("must be positive, got {v}")));
            }
        }
        for (name, v) in [
            ("body_radius_m", self.body_radius_m),
            ("sensor_ahead_m", self.sensor_ahead_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name.into(), format!("must be finite and >= 0, got {v}")));
            }
        }
        Ok(())
    }

    /// The agent's body at `start`.
    pub fn body_at(&self, start: Pose2) -> PointBody {
        PointBody {
            sensor_ahead_m: self.sensor_ahead_m,
            max_speed_mps: self.max_speed_mps,
            max_turn_radps: self.max_turn_radps,
            ..PointBody::new(start, self.body_radius_m)
        }
    }
}

/// A kinematic point body: it moves exactly as commanded (within its speed and turn limits),
/// integrated at the midpoint heading; walls and obstacles stop it (the part of a step into a
/// wall or an obstacle is removed, so it slides along). It may start on a wall line: the first
/// step puts it `radius` inside.
#[derive(Debug, Clone)]
pub struct PointBody {
    x_m: f64,
    y_m: f64,
    heading_rad: f64,
    radius_m: f64,
    sensor_ahead_m: f64,
    max_speed_mps: f64,
    max_turn_radps: f64,
    command: BodyVelocity,
    heading_noise: Option<(f64, Box<ChaCha8Rng>)>,
    start: Pose2,
}

impl PointBody {
    /// A point at `pose`, kept `radius_m` clear of walls and obstacles, without limits, with its
    /// sensor at its centre.
    pub fn new(pose: Pose2, radius_m: f64) -> PointBody {
        PointBody {
            x_m: pose.x_m,
            y_m: pose.y_m,
            heading_rad: pose.heading_rad,
            radius_m,
            sensor_ahead_m: 0.0,
            max_speed_mps: f64::INFINITY,
            max_turn_radps: f64::INFINITY,
            command: BodyVelocity::default(),
            heading_noise: None,
            start: pose,
        }
    }

    /// Adds a random heading drift while the body moves: each step of `dt` turns it by
    /// `sigma sqrt(dt) N(0, 1)` drawn from `rng` (no animal walks a perfectly straight line).
    pub fn with_heading_noise(mut self, sigma_rad_per_sqrt_s: f64, rng: ChaCha8Rng) -> Self {
        self.heading_noise =
            (sigma_rad_per_sqrt_s > 0.0).then(|| (sigma_rad_per_sqrt_s, Box::new(rng)));
        self
    }

    /// The pose now (the heading is not wrapped).
    pub fn pose(&self) -> Pose2 {
        Pose2 {
            x_m: self.x_m,
            y_m: self.y_m,
            heading_rad: self.heading_rad,
        }
    }

    /// World position of the sensor, `sensor_ahead_m` ahead of the centre.
    pub fn sensor_position(&self) -> (f64, f64) {
        Rot2::new(self.heading_rad).to_world_at(self.x_m, self.y_m, self.sensor_ahead_m, 0.0)
    }

    /// Holds `v` from now on: the speed scaled down to the limit, the turn clamped to it.
    pub fn command(&mut self, v: BodyVelocity) {
        let speed = v.vx_mps.hypot(v.vy_mps);
        let k = if speed > self.max_speed_mps {
            self.max_speed_mps / speed
        } else {
            1.0
        };
        self.command = BodyVelocity::new(
            v.vx_mps * k,
            v.vy_mps * k,
            v.wz_radps.clamp(-self.max_turn_radps, self.max_turn_radps),
        );
    }

    /// Moves by the held command over `dt_s`, then keeps clear of walls and obstacles.
    pub fn step(&mut self, arena: &Arena, dt_s: f64) {
        let BodyVelocity {
            vx_mps: vx,
            vy_mps: vy,
            wz_radps: w,
        } = self.command;
        let (x, y, th) = (self.x_m, self.y_m, self.heading_rad);
        // midpoint integration of the heading, then walls and obstacles
        let mid = th + 0.5 * w * dt_s;
        let (s, c) = (mid.sin(), mid.cos());
        let nx = x + vx * dt_s * c - vy * dt_s * s;
        let ny = y + vx * dt_s * s + vy * dt_s * c;
        self.heading_rad += w * dt_s;
        if let Some((sigma, rng)) = &mut self.heading_noise
            && (vx > 0.0 || vy != 0.0)
        {
            let z: f64 = StandardNormal.sample(rng.as_mut());
            self.heading_rad += *sigma * dt_s.sqrt() * z;
        }
        (self.x_m, self.y_m) = keep_clear(arena, self.radius_m, (x, y), (nx, ny));
    }
}

/// The position after a step from `old` to `new`, kept `radius` clear of the field's walls and
/// of every obstacle: the component into a wall or obstacle is removed (the body slides along).
fn keep_clear(arena: &Arena, radius: f64, old: (f64, f64), new: (f64, f64)) -> (f64, f64) {
    let f = &arena.field;
    let clamp = |p: (f64, f64)| {
        let mut p = (
            p.0.clamp(f.x_min_m + radius, f.x_max_m - radius),
            p.1.clamp(f.y_min_m + radius, f.y_max_m - radius),
        );
        // A turned or polygon field: pushed back inside each edge it came within `radius` of.
        for e in f.polygon_edges() {
            let out = e.outside_m(p.0, p.1) + radius;
            if out > 0.0 && (0.0..=1.0).contains(&e.along(p.0, p.1)) {
                p = (p.0 - out * e.normal[0], p.1 - out * e.normal[1]);
            }
        }
        p
    };
    let mut p = clamp(new);
    for o in &arena.obstacles {
        let sd = o.signed_distance(p.0, p.1);
        if sd < radius {
            // push out along the surface normal (numerical gradient of the signed distance)
            const H: f64 = 1e-6;
            let gx =
                (o.signed_distance(p.0 + H, p.1) - o.signed_distance(p.0 - H, p.1)) / (2.0 * H);
            let gy =
                (o.signed_distance(p.0, p.1 + H) - o.signed_distance(p.0, p.1 - H)) / (2.0 * H);
            let g = gx.hypot(gy);
            if g > 1e-9 {
                let push = radius - sd;
                p = clamp((p.0 + push * gx / g, p.1 + push * gy / g));
            }
            if o.signed_distance(p.0, p.1) < radius - 1e-9 {
                p = old;
            }
        }
    }
    p
}
