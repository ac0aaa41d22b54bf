//! Plain geometry of the arena: poses and obstacle shapes.
use serde::{Deserialize, Serialize};

/// A planar pose: position in metres, heading in radians (counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x position, m.
    pub x_m: f64,
    /// y position, m.
    pub y_m: f64,
    /// Heading, rad, counter-clockwise from +x; 0 when omitted.
    #[serde(default)]
    pub heading_rad: f64,
}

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
                let (s, c) = angle_rad.sin_cos();
                let (dx, dy) = (x - x_m, y - y_m);
                let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
                let qx = lx.abs() - 0.5 * size_x_m;
                let qy = ly.abs() - 0.5 * size_y_m;
                let outside = qx.max(0.0).hypot(qy.max(0.0));
                let inside = qx.max(qy).min(0.0);
                outside + inside
            }
        }
    }

    /// True when (x, y) lies strictly inside the obstacle.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        self.signed_distance(x, y) < 0.0
    }

    /// The same obstacle rotated by `angle_rad` about (ox, oy).
    pub fn rotated_about(&self, ox: f64, oy: f64, angle_rad: f64) -> Obstacle {
        let (s, c) = angle_rad.sin_cos();
        let rot = |x: f64, y: f64| {
            let (dx, dy) = (x - ox, y - oy);
            let clean = |v: f64| (v * 1e12).round() / 1e12;
            (clean(ox + c * dx - s * dy), clean(oy + s * dx + c * dy))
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
