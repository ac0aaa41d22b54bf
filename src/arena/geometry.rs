//! Plain geometry of the arena: obstacle shapes (poses are [`crate::motion::Pose2`]).
use serde::{Deserialize, Serialize};

use crate::motion::Rot2;

/// An obstacle: a circle (a cylinder seen from above) or a box, both rigid and impermeable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    /// A circle (`shape = "circle"`).
    Circle {
        /// x of the centre, m.
        x_m: f64,
        /// y of the centre, m.
        y_m: f64,
        /// Radius, m.
        radius_m: f64,
    },
    /// A rectangle, possibly rotated (`shape = "box"`).
    Box {
        /// x of the centre, m.
        x_m: f64,
        /// y of the centre, m.
        y_m: f64,
        /// Full length along the box's own x axis.
        size_x_m: f64,
        /// Full length along the box's own y axis.
        size_y_m: f64,
        /// Rotation of the box's own x axis from the world +x, rad, counter-clockwise; 0 when
        /// omitted.
        #[serde(default)]
        angle_rad: f64,
    },
}

impl Obstacle {
    /// Centre (x, y) of the circle or box, m.
    pub fn centre(&self) -> (f64, f64) {
        match *self {
            Obstacle::Circle { x_m, y_m, .. } | Obstacle::Box { x_m, y_m, .. } => (x_m, y_m),
        }
    }

    /// Radius of the smallest circle about the centre that holds the obstacle.
    pub fn bounding_radius_m(&self) -> f64 {
        match *self {
            Obstacle::Circle { radius_m, .. } => radius_m,
            Obstacle::Box {
                size_x_m, size_y_m, ..
            } => 0.5 * size_x_m.hypot(size_y_m),
        }
    }

    /// Signed distance from (x, y) to the obstacle's surface: negative inside.
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        match *self {
            Obstacle::Circle { x_m, y_m, radius_m } => (x - x_m).hypot(y - y_m) - radius_m,
            Obstacle::Box {
                x_m,
                y_m,
                size_x_m,
                size_y_m,
                angle_rad,
            } => {
                let (lx, ly) = Rot2::new(angle_rad).to_local(x - x_m, y - y_m);
                let qx = lx.abs() - 0.5 * size_x_m;
                let qy = ly.abs() - 0.5 * size_y_m;
                let outside = qx.max(0.0).hypot(qy.max(0.0));
                let inside = qx.max(qy).min(0.0);
                outside + inside
            }
        }
    }

    /// The four corners of a box, counter-clockwise from its own (-x, -y) corner, in the world
    /// frame, m; None for a circle.
    pub fn box_corners(&self) -> Option<[(f64, f64); 4]> {
        let Obstacle::Box {
            x_m,
            y_m,
            size_x_m,
            size_y_m,
            angle_rad,
        } = *self
        else {
            return None;
        };
        let r = Rot2::new(angle_rad);
        Some(
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(lx, ly)| r.to_world_at(x_m, y_m, 0.5 * lx * size_x_m, 0.5 * ly * size_y_m)),
        )
    }

    /// True when (x, y) lies strictly inside the obstacle.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.signed_distance(x, y) < 0.0
    }

    /// The same obstacle rotated by `angle_rad` about (ox, oy), its centre rounded to 1e-12 m
    /// (so that quarter turns give clean files).
    pub fn rotated_about(&self, ox: f64, oy: f64, angle_rad: f64) -> Obstacle {
        let clean = |v: f64| (v * 1e12).round() / 1e12;
        self.moved(ox, oy, angle_rad, clean)
    }

    /// The same obstacle turned by `angle_rad` about (ox, oy), unrounded.
    pub fn turned_about(&self, ox: f64, oy: f64, angle_rad: f64) -> Obstacle {
        self.moved(ox, oy, angle_rad, |v| v)
    }

    fn moved(&self, ox: f64, oy: f64, angle_rad: f64, clean: impl Fn(f64) -> f64) -> Obstacle {
        let r = Rot2::new(angle_rad);
        let rot = |x: f64, y: f64| {
            let (x, y) = r.to_world_at(ox, oy, x - ox, y - oy);
            (clean(x), clean(y))
        };
        match *self {
            Obstacle::Circle { x_m, y_m, radius_m } => {
                let (x, y) = rot(x_m, y_m);
                Obstacle::Circle {
                    x_m: x,
                    y_m: y,
                    radius_m,
                }
            }
            Obstacle::Box {
                x_m,
                y_m,
                size_x_m,
                size_y_m,
                angle_rad: a,
            } => {
                let (x, y) = rot(x_m, y_m);
                Obstacle::Box {
                    x_m: x,
                    y_m: y,
                    size_x_m,
                    size_y_m,
                    angle_rad: a + angle_rad,
                }
            }
        }
    }

    /// Checks the obstacle's own numbers; returns (field, problem) on error.
    pub(crate) fn validate(&self, at: &str) -> Result<(), (String, String)> {
        let check = |name: &str, v: f64, must_be_positive: bool| {
            if !v.is_finite() {
                return Err((
                    format!("{at}.{name}"),
                    format!("must be a finite number, got {v}"),
                ));
            }
            if must_be_positive && v <= 0.0 {
                return Err((format!("{at}.{name}"), format!("must be positive, got {v}")));
            }
            Ok(())
        };
        match *self {
            Obstacle::Circle { x_m, y_m, radius_m } => {
                check("x_m", x_m, false)?;
                check("y_m", y_m, false)?;
                check("radius_m", radius_m, true)
            }
            Obstacle::Box {
                x_m,
                y_m,
                size_x_m,
                size_y_m,
                angle_rad,
            } => {
                check("x_m", x_m, false)?;
                check("y_m", y_m, false)?;
                check("size_x_m", size_x_m, true)?;
                check("size_y_m", size_y_m, true)?;
                check("angle_rad", angle_rad, false)
            }
        }
    }
}
