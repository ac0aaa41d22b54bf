//! The arena: the field the robot (or moth) searches, its boundary, the odour source, the start
//! poses, the fan, the valve schedule, the obstacles, the success rule and the clocks.
//!
//! Arenas are TOML files (`arenas/*.toml`, SI units throughout, see MODELS.md section 2) or are
//! built in code. Either way they pass through [`Arena::validate`] once; the simulation core then
//! trusts them. Every problem is reported with the file and the field it concerns.
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod error;
mod field;
mod geometry;
mod grid;
mod plume;

pub use crate::motion::Pose2;
use crate::sensor::SensorArrayConfig;
pub use error::ArenaError;
pub(crate) use field::polygon_contains;
pub use field::{Boundary, DEFAULT_WALL_THICKNESS_M, Edge, Field, MAX_POLYGON_VERTICES};
pub use geometry::Obstacle;
pub use grid::FieldGrid;
pub use plume::PlumeConfig;

/// The odour source (the tip of the glass tube), in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// x of the source, m; inside the field.
    pub x_m: f64,
    /// y of the source, m; inside the field.
    pub y_m: f64,
}

/// The fan flow: uniform speed along a direction (MODELS.md section 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wind {
    /// Flow speed, m/s; zero (still air) up to 50.
    pub speed_mps: f64,
    /// Direction the air flows toward, counter-clockwise from +x. Any direction is allowed.
    pub direction_rad: f64,
}

impl Wind {
    /// Unit vector of the flow direction (downwind).
    pub fn downwind(&self) -> (f64, f64) {
        (self.direction_rad.cos(), self.direction_rad.sin())
    }
}

/// The valve schedule: open for `open_s` at the start of every `period_s` [paper: 0.2 s of 1 s].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Emission {
    /// Length of one valve cycle, s.
    pub period_s: f64,
    /// How long the valve stays open at the start of each cycle, s; at most `period_s`.
    pub open_s: f64,
    /// Delay of the first opening after t = 0.
    #[serde(default)]
    pub phase_s: f64,
}

impl Emission {
    /// True while the valve is open at time `t_s`: the interval [k T, k T + open) for each whole k.
    /// Times that are multiples of a step (1.2 = 6 x 0.2 s) land on the right side of each edge
    /// despite rounding, thanks to a 1 ns tolerance.
    pub fn is_open(&self, t_s: f64) -> bool {
        const EPS_S: f64 = 1e-9;
        let t = t_s - self.phase_s;
        if t < -EPS_S {
            return false;
        }
        let k = ((t + EPS_S) / self.period_s).floor();
        let local = t - k * self.period_s;
        local < self.open_s - EPS_S
    }
}

/// The clocks of a trial (MODELS.md section 1). Every clock is a whole multiple of the physics step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Steps {
    /// Physics (rapier) step.
    #[serde(default = "default_physics_step")]
    pub physics_s: f64,
    /// Plume step; a multiple of the physics step.
    #[serde(default = "default_physics_step")]
    pub plume_s: f64,
    /// Sensor sampling period of the robot [paper: 0.1 s].
    #[serde(default = "default_sensor_step")]
    pub sensor_s: f64,
    /// Control period of the robot [paper: 0.4 s].
    #[serde(default = "default_control_step")]
    pub control_s: f64,
}

fn default_physics_step() -> f64 {
    0.005
}
fn default_sensor_step() -> f64 {
    0.1
}
fn default_control_step() -> f64 {
    0.4
}

impl Default for Steps {
    fn default() -> Self {
        Steps {
            physics_s: default_physics_step(),
            plume_s: default_physics_step(),
            sensor_s: default_sensor_step(),
            control_s: default_control_step(),
        }
    }
}

impl Steps {
    /// Number of physics steps in `period_s` (validated to be a whole number at load).
    pub fn physics_steps_in(&self, period_s: f64) -> u64 {
        (period_s / self.physics_s).round() as u64
    }
}

/// A validated arena. Build it from a file with [`Arena::load`] or in code, then call
/// [`Arena::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    /// Short name used in reports.
    pub name: String,
    /// Free text describing the arena (optional in the file).
    #[serde(default)]
    pub description: String,
    /// The field (a rectangle, turned or not, or a polygon) and its boundary (`[field]`).
    pub field: Field,
    /// The odour source (`[source]`).
    pub source: Source,
    /// One or more start poses (`[[start]]` tables); trials cycle through them.
    #[serde(rename = "start")]
    pub starts: Vec<Pose2>,
    /// The fan flow (`[wind]`).
    pub wind: Wind,
    /// The valve schedule (`[emission]`).
    pub emission: Emission,
    /// Static obstacles (`[[obstacle]]` tables); none by default.
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<Obstacle>,
    /// A trial succeeds when the agent (the robot's centre, or the moth) comes within this distance of the source.
    pub success_radius_m: f64,
    /// A trial fails when this time runs out.
    pub time_limit_s: f64,
    /// The clocks (`[steps]`); the paper's values by default.
    #[serde(default)]
    pub steps: Steps,
    /// The synthetic plume's parameters (`[plume]`, MODELS.md sections 3 and 4).
    #[serde(default)]
    pub plume: PlumeConfig,
    /// The floor sensor array of a wind tunnel (`[sensor_array]`), if it has one.
    #[serde(default)]
    pub sensor_array: Option<SensorArrayConfig>,
    /// Where this arena was read from (not part of the file).
    #[serde(skip)]
    pub origin: Option<PathBuf>,
}

impl Arena {
    /// Reads, parses and validates an arena file.
    pub fn load(path: impl AsRef<Path>) -> Result<Arena, ArenaError> {
        let path = path.as_ref();
        let text = crate::util::read_input(path).map_err(|cause| ArenaError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates arena TOML; `origin` names the file in error messages.
    pub fn from_toml_str(text: &str, origin: impl AsRef<Path>) -> Result<Arena, ArenaError> {
        let origin = origin.as_ref();
        let mut arena: Arena = toml::from_str(text).map_err(|e| ArenaError::Parse {
            path: origin.to_path_buf(),
            message: crate::util::shorten_lines(&e.to_string()),
        })?;
        arena.origin = Some(origin.to_path_buf());
        arena.validate()?;
        Ok(arena)
    }

    /// The arena as TOML (the inverse of [`Arena::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("an arena always serialises")
    }

    /// The name used for this arena in error messages: its file, or `<name>` when built in code.
    pub fn display_origin(&self) -> PathBuf {
        self.origin
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("<arena {}>", self.name)))
    }

    /// Checks every value once. The rest of the program relies on what this establishes.
    pub fn validate(&self) -> Result<(), ArenaError> {
        let path = self.display_origin();
        let bad = |field: &str, problem: String| ArenaError::Invalid {
            path: path.clone(),
            field: field.to_string(),
            problem,
        };
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(field, format!("must be a finite number, got {v}")))
            }
        };
        let positive = |field: &str, v: f64| {
            finite(field, v)?;
            if v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be positive, got {v}")))
            }
        };

        crate::util::check_name(&self.name).map_err(|problem| bad("name", problem))?;
        let f = &self.field;
        // A polygon's outline first: its box is derived from it, so the box's messages would
        // name keys the file does not have.
        f.validate_polygon()
            .map_err(|(field, problem)| bad(&field, problem))?;
        let polygon = !f.is_rectangle();
        for (name, v) in [
            ("field.x_min_m", f.x_min_m),
            ("field.x_max_m", f.x_max_m),
            ("field.y_min_m", f.y_min_m),
            ("field.y_max_m", f.y_max_m),
        ] {
            finite(name, v)?;
        }
        if f.x_max_m <= f.x_min_m {
            return Err(bad(
                "field.x_max_m",
                format!(
                    "must exceed field.x_min_m ({} <= {}): the field has no width",
                    f.x_max_m, f.x_min_m
                ),
            ));
        }
        if f.y_max_m <= f.y_min_m {
            return Err(bad(
                "field.y_max_m",
                format!(
                    "must exceed field.y_min_m ({} <= {}): the field has no height",
                    f.y_max_m, f.y_min_m
                ),
            ));
        }
        if f.width_m() > 1.0e3 || f.height_m() > 1.0e3 {
            return Err(bad(
                if polygon { "field.polygon_m" } else { "field" },
                format!(
                    "{} x {} m is larger than this simulator supports (1 km)",
                    f.width_m(),
                    f.height_m()
                ),
            ));
        }
        if polygon && f.area_m2() < 1e-6 {
            return Err(bad(
                "field.polygon_m",
                format!(
                    "encloses {} m^2: the field has no area (are the vertices in metres?)",
                    f.area_m2()
                ),
            ));
        }
        positive("field.wall_thickness_m", f.wall_thickness_m)?;

        finite("source.x_m", self.source.x_m)?;
        finite("source.y_m", self.source.y_m)?;
        if !f.contains(self.source.x_m, self.source.y_m) {
            return Err(bad(
                "source",
                format!(
                    "({}, {}) lies outside the field{}",
                    self.source.x_m,
                    self.source.y_m,
                    outside_hint(f)
                ),
            ));
        }

        if self.starts.is_empty() {
            return Err(bad("start", "at least one [[start]] pose is needed".into()));
        }
        for (i, s) in self.starts.iter().enumerate() {
            finite(&format!("start[{i}].x_m"), s.x_m)?;
            finite(&format!("start[{i}].y_m"), s.y_m)?;
            finite(&format!("start[{i}].heading_rad"), s.heading_rad)?;
            if !f.contains(s.x_m, s.y_m) {
                return Err(bad(
                    &format!("start[{i}]"),
                    format!(
                        "({}, {}) lies outside the field{}",
                        s.x_m,
                        s.y_m,
                        outside_hint(f)
                    ),
                ));
            }
        }

        finite("wind.speed_mps", self.wind.speed_mps)?;
        finite("wind.direction_rad", self.wind.direction_rad)?;
        if self.wind.speed_mps < 0.0 {
            return Err(bad(
                "wind.speed_mps",
                format!(
                    "must not be negative, got {} (turn the direction instead)",
                    self.wind.speed_mps
                ),
            ));
        }
        if self.wind.speed_mps > 50.0 {
            return Err(bad(
                "wind.speed_mps",
                format!("{} m/s is not an indoor fan", self.wind.speed_mps),
            ));
        }

        positive("emission.period_s", self.emission.period_s)?;
        positive("emission.open_s", self.emission.open_s)?;
        finite("emission.phase_s", self.emission.phase_s)?;
        if self.emission.open_s > self.emission.period_s {
            return Err(bad(
                "emission.open_s",
                format!(
                    "the valve cannot be open {} s in a {} s period",
                    self.emission.open_s, self.emission.period_s
                ),
            ));
        }
        if self.emission.phase_s < 0.0 {
            return Err(bad(
                "emission.phase_s",
                format!("must not be negative, got {}", self.emission.phase_s),
            ));
        }

        if self.obstacles.len() > 10_000 {
            return Err(bad(
                "obstacle",
                format!(
                    "{} obstacles: more than the 10000 this simulator supports",
                    self.obstacles.len()
                ),
            ));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(&format!("obstacle[{i}]"))
                .map_err(|(field, problem)| bad(&field, problem))?;
            let (cx, cy) = o.centre();
            if !f.contains(cx, cy) {
                return Err(bad(
                    &format!("obstacle[{i}]"),
                    format!(
                        "its centre ({cx}, {cy}) lies outside the field{}",
                        outside_hint(f)
                    ),
                ));
            }
            if o.contains(self.source.x_m, self.source.y_m) {
                return Err(bad(
                    &format!("obstacle[{i}]"),
                    format!(
                        "covers the source at ({}, {})",
                        self.source.x_m, self.source.y_m
                    ),
                ));
            }
            for (j, s) in self.starts.iter().enumerate() {
                if o.contains(s.x_m, s.y_m) {
                    return Err(bad(
                        &format!("start[{j}]"),
                        format!("({}, {}) lies inside obstacle[{i}]", s.x_m, s.y_m),
                    ));
                }
            }
        }

        positive("success_radius_m", self.success_radius_m)?;
        for (j, s) in self.starts.iter().enumerate() {
            let d = (s.x_m - self.source.x_m).hypot(s.y_m - self.source.y_m);
            if d <= self.success_radius_m {
                return Err(bad(
                    &format!("start[{j}]"),
                    format!(
                        "({}, {}) lies {d:.3} m from the source, within success_radius_m = {} m: every trial from it would succeed at once",
                        s.x_m, s.y_m, self.success_radius_m
                    ),
                ));
            }
        }
        positive("time_limit_s", self.time_limit_s)?;
        if self.time_limit_s > 86_400.0 {
            return Err(bad(
                "time_limit_s",
                format!(
                    "{} s is more than a day of simulated time",
                    self.time_limit_s
                ),
            ));
        }

        let st = &self.steps;
        positive("steps.physics_s", st.physics_s)?;
        if st.physics_s < 1.0e-4 || st.physics_s > 0.05 {
            return Err(bad(
                "steps.physics_s",
                format!(
                    "{} s is outside the supported 0.0001..0.05 s (a smaller step costs time, a larger one lets the robot pass through walls)",
                    st.physics_s
                ),
            ));
        }
        for (name, v) in [
            ("steps.plume_s", st.plume_s),
            ("steps.sensor_s", st.sensor_s),
            ("steps.control_s", st.control_s),
        ] {
            positive(name, v)?;
            let ratio = v / st.physics_s;
            if (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) || ratio.round() < 1.0 {
                return Err(bad(
                    name,
                    format!(
                        "{v} s is not a whole multiple of steps.physics_s = {} s",
                        st.physics_s
                    ),
                ));
            }
        }
        let per_control = st.control_s / st.sensor_s;
        if (per_control - per_control.round()).abs() > 1e-6 * per_control.max(1.0) {
            return Err(bad(
                "steps.control_s",
                format!(
                    "{} s is not a whole multiple of steps.sensor_s = {} s",
                    st.control_s, st.sensor_s
                ),
            ));
        }
        self.plume
            .validate()
            .map_err(|(field, problem)| bad(&field, problem))?;
        if let Some(array) = &self.sensor_array {
            array
                .validate()
                .map_err(|(field, problem)| bad(&field, problem))?;
        }
        Ok(())
    }

    /// Distance from (x, y) to the source, in metres.
    pub fn distance_to_source(&self, x: f64, y: f64) -> f64 {
        (x - self.source.x_m).hypot(y - self.source.y_m)
    }

    /// Time the mean flow takes to cross the field along its diameter (a rectangle's diagonal), s (the wind speed taken
    /// as at least 0.05 m/s): how long a plume needs to fill the field, and so the sizing of the
    /// filament store and of a plume's settling time.
    pub fn crossing_time_s(&self) -> f64 {
        self.field.diameter_m() / self.wind.speed_mps.max(0.05)
    }

    /// The arena rotated by `angle_rad` about the source: field corners, fan, starts and obstacles
    /// turn together (the wind-tunnel sensor array, if any, is dropped). The field becomes the bounding box of the rotated rectangle, so use angles
    /// that are multiples of 90 degrees to keep the same area.
    pub fn rotated_about_source(&self, angle_rad: f64) -> Arena {
        let (s, c) = angle_rad.sin_cos();
        let (ox, oy) = (self.source.x_m, self.source.y_m);
        let rot = |x: f64, y: f64| {
            let (dx, dy) = (x - ox, y - oy);
            (ox + c * dx - s * dy, oy + s * dx + c * dy)
        };
        let f = &self.field;
        let corners = [
            rot(f.x_min_m, f.y_min_m),
            rot(f.x_max_m, f.y_min_m),
            rot(f.x_min_m, f.y_max_m),
            rot(f.x_max_m, f.y_max_m),
        ];
        let fold = |pick: fn(&(f64, f64)) -> f64, init: f64, op: fn(f64, f64) -> f64| {
            corners.iter().map(pick).fold(init, op)
        };
        // Round away the 1e-16 noise of sin/cos so that multiples of 90 degrees give clean files.
        let clean = |v: f64| (v * 1e12).round() / 1e12;
        let mut out = self.clone();
        out.field.x_min_m = clean(fold(|p| p.0, f64::INFINITY, f64::min));
        out.field.x_max_m = clean(fold(|p| p.0, f64::NEG_INFINITY, f64::max));
        out.field.y_min_m = clean(fold(|p| p.1, f64::INFINITY, f64::min));
        out.field.y_max_m = clean(fold(|p| p.1, f64::NEG_INFINITY, f64::max));
        out.wind.direction_rad = self.wind.direction_rad + angle_rad;
        for p in &mut out.starts {
            let (x, y) = rot(p.x_m, p.y_m);
            *p = Pose2 {
                x_m: clean(x),
                y_m: clean(y),
                heading_rad: p.heading_rad + angle_rad,
            };
        }
        for o in &mut out.obstacles {
            *o = o.rotated_about(ox, oy, angle_rad);
        }
        // The wind tunnel's floor array is a grid on the tunnel's own axes; a rotated arena is
        // for closed-loop trials and carries none.
        out.sensor_array = None;
        out.name = format!("{}-rot{:.0}", self.name, angle_rad.to_degrees());
        out.origin = None;
        out
    }
}

impl Arena {
    /// The arena turned by `angle_rad` (counter-clockwise) about its source: the field's outline,
    /// the fan, the starts (positions and headings) and the obstacles turn together, so every
    /// distance and every angle to the flow is kept. Unlike [`Arena::rotated_about_source`] the
    /// field keeps its shape and area: it becomes a polygon field (the turned outline). The
    /// wind tunnel's sensor array, laid on the tunnel's own axes, is dropped.
    pub fn turned_about_source(&self, angle_rad: f64) -> Arena {
        let r = crate::motion::Rot2::new(angle_rad);
        let (ox, oy) = (self.source.x_m, self.source.y_m);
        let turn = |x: f64, y: f64| r.to_world_at(ox, oy, x - ox, y - oy);
        let mut out = self.clone();
        let outline: Vec<[f64; 2]> = self
            .field
            .vertices()
            .into_iter()
            .map(|[x, y]| {
                let (x, y) = turn(x, y);
                [x, y]
            })
            .collect();
        out.field = Field {
            wall_thickness_m: self.field.wall_thickness_m,
            ..Field::polygon(outline, self.field.boundary)
        };
        out.wind.direction_rad = self.wind.direction_rad + angle_rad;
        for p in &mut out.starts {
            let (x, y) = turn(p.x_m, p.y_m);
            *p = Pose2 {
                x_m: x,
                y_m: y,
                heading_rad: p.heading_rad + angle_rad,
            };
        }
        for o in &mut out.obstacles {
            *o = o.turned_about(ox, oy, angle_rad);
        }
        out.sensor_array = None;
        out.name = format!("{}-turned{:.0}", self.name, angle_rad.to_degrees());
        out.origin = None;
        out
    }
}

/// What "the field" is, for a point found outside it, and what to do.
fn outside_hint(f: &Field) -> String {
    let shape = if f.is_rectangle() {
        format!(
            "x {}..{}, y {}..{} m",
            f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m
        )
    } else {
        // At most eight vertices: a long outline would drown the message.
        let v = f.vertices();
        let list: Vec<String> = v
            .iter()
            .take(8)
            .map(|p| format!("({}, {})", p[0], p[1]))
            .collect();
        let more = if v.len() > 8 {
            format!(", ... ({} vertices)", v.len())
        } else {
            String::new()
        };
        format!("the polygon {}{more}", list.join(", "))
    };
    format!(" ({shape}): move it inside, or enlarge [field]")
}

#[cfg(test)]
mod tests;
