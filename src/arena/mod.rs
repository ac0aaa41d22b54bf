//! The arena: the field the robot (or moth) searches, its boundary, the odour source, the start
//! poses, the fan, the valve schedule, the obstacles, the success rule and the clocks.
//!
//! Arenas are TOML files (`arenas/*.toml`, SI units throughout, see docs/MODELS.md section 2) or are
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

impl Source {
    /// The `[source]` section's own numbers (that it lies inside the field is checked by the
    /// arena); on error returns (field, problem).
    fn validate(&self) -> Result<(), (String, String)> {
        finite("source.x_m", self.x_m)?;
        finite("source.y_m", self.y_m)
    }
}

/// The fan flow: uniform speed along a direction (docs/MODELS.md section 3).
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

    /// The `[wind]` section: finite numbers and a speed from 0 to 50 m/s; on error returns
    /// (field, problem).
    fn validate(&self) -> Result<(), (String, String)> {
        finite("wind.speed_mps", self.speed_mps)?;
        finite("wind.direction_rad", self.direction_rad)?;
        if self.speed_mps < 0.0 {
            return Err((
                "wind.speed_mps".into(),
                format!(
                    "must not be negative, got {} (turn the direction instead)",
                    self.speed_mps
                ),
            ));
        }
        if self.speed_mps > 50.0 {
            return Err((
                "wind.speed_mps".into(),
                format!("{} m/s is not an indoor fan", self.speed_mps),
            ));
        }
        Ok(())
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

    /// The `[emission]` section: a positive period, an opening no longer than it and a phase of
    /// at least zero; on error returns (field, problem).
    fn validate(&self) -> Result<(), (String, String)> {
        positive("emission.period_s", self.period_s)?;
        positive("emission.open_s", self.open_s)?;
        finite("emission.phase_s", self.phase_s)?;
        if self.open_s > self.period_s {
            return Err((
                "emission.open_s".into(),
                format!(
                    "the valve cannot be open {} s in a {} s period",
                    self.open_s, self.period_s
                ),
            ));
        }
        if self.phase_s < 0.0 {
            return Err((
                "emission.phase_s".into(),
                format!("must not be negative, got {}", self.phase_s),
            ));
        }
        Ok(())
    }
}

/// The clocks of a trial (docs/MODELS.md section 1). Every clock is a whole multiple of the physics step.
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

    /// The `[steps]` section: a physics step of 0.1 to 50 ms, every other clock a whole multiple
    /// of it, and the control period a whole multiple of the sensor period; on error returns
    /// (field, problem).
    fn validate(&self) -> Result<(), (String, String)> {
        positive("steps.physics_s", self.physics_s)?;
        if self.physics_s < 1.0e-4 || self.physics_s > 0.05 {
            return Err((
                "steps.physics_s".into(),
                format!(
                    "{} s is outside the supported 0.0001..0.05 s (a smaller step costs time, a larger one lets the robot pass through walls)",
                    self.physics_s
                ),
            ));
        }
        for (name, v) in [
            ("steps.plume_s", self.plume_s),
            ("steps.sensor_s", self.sensor_s),
            ("steps.control_s", self.control_s),
        ] {
            positive(name, v)?;
            let ratio = v / self.physics_s;
            if (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) || ratio.round() < 1.0 {
                return Err((
                    name.into(),
                    format!(
                        "{v} s is not a whole multiple of steps.physics_s = {} s",
                        self.physics_s
                    ),
                ));
            }
        }
        let per_control = self.control_s / self.sensor_s;
        if (per_control - per_control.round()).abs() > 1e-6 * per_control.max(1.0) {
            return Err((
                "steps.control_s".into(),
                format!(
                    "{} s is not a whole multiple of steps.sensor_s = {} s",
                    self.control_s, self.sensor_s
                ),
            ));
        }
        Ok(())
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
    /// One or more start poses (`[[start]]` tables); trials cycle through them (unless a
    /// `start_region` is given, which replaces them for trials).
    #[serde(rename = "start")]
    pub starts: Vec<Pose2>,
    /// A region each trial draws its start pose from (`[start_region]`), from its own seed;
    /// none by default. With it, `[[start]]` is the nominal start (`drive`, figures).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_region: Option<StartRegion>,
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
    /// The synthetic plume's parameters (`[plume]`, docs/MODELS.md sections 3 and 4).
    #[serde(default)]
    pub plume: PlumeConfig,
    /// The floor sensor array of a wind tunnel (`[sensor_array]`), if it has one.
    #[serde(default)]
    pub sensor_array: Option<SensorArrayConfig>,
    /// Where this arena was read from (not part of the file).
    #[serde(skip)]
    pub origin: Option<PathBuf>,
}

/// An arena that passed [`Arena::validate`]: made only by [`ValidArena::load`] (a file, checked
/// once as it is read) or [`ValidArena::new`] (an arena built or changed in code), and read-only
/// after that, so whatever holds one (an experiment's setup, its trials) trusts it without
/// checking it again. It reads as the [`Arena`] it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidArena(Arena);

impl ValidArena {
    /// Reads, parses and validates an arena file ([`Arena::load`]).
    pub fn load(path: impl AsRef<Path>) -> Result<ValidArena, ArenaError> {
        Arena::load(path).map(ValidArena)
    }

    /// Validates an arena built or changed in code.
    pub fn new(arena: Arena) -> Result<ValidArena, ArenaError> {
        arena.validate()?;
        Ok(ValidArena(arena))
    }

    /// The arena, to change (it must then pass [`ValidArena::new`] again).
    pub fn into_inner(self) -> Arena {
        self.0
    }
}

impl std::ops::Deref for ValidArena {
    type Target = Arena;
    fn deref(&self) -> &Arena {
        &self.0
    }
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
    ///
    /// Each section of the file has its own validator; the checks that relate sections (a point
    /// inside the field, an obstacle clear of the source and of the starts, a start outside the
    /// success radius) come right after the sections they relate. The checks run in a fixed
    /// order, and the first problem found is the one reported.
    pub fn validate(&self) -> Result<(), ArenaError> {
        self.first_problem()
            .map_err(|(field, problem)| ArenaError::Invalid {
                path: self.display_origin(),
                field,
                problem,
            })
    }

    /// The checks of [`Arena::validate`], in their order: the first problem found, as (field,
    /// problem).
    fn first_problem(&self) -> Result<(), (String, String)> {
        crate::util::check_name(&self.name).map_err(|problem| ("name".to_string(), problem))?;
        self.field.validate()?;
        self.source.validate()?;
        inside_field(&self.field, "source", "", self.source.x_m, self.source.y_m)?;
        self.validate_starts()?;
        self.validate_start_region()?;
        self.wind.validate()?;
        self.emission.validate()?;
        self.validate_obstacles()?;
        positive("success_radius_m", self.success_radius_m)?;
        self.check_starts_away_from_source()?;
        validate_time_limit(self.time_limit_s)?;
        self.steps.validate()?;
        self.plume.validate()?;
        if let Some(array) = &self.sensor_array {
            array.validate()?;
        }
        Ok(())
    }

    /// The `[[start]]` poses: at least one, each of finite numbers and inside the field (pose by
    /// pose, so the first bad pose is the one reported).
    fn validate_starts(&self) -> Result<(), (String, String)> {
        if self.starts.is_empty() {
            return Err((
                "start".into(),
                "at least one [[start]] pose is needed".into(),
            ));
        }
        for (i, s) in self.starts.iter().enumerate() {
            let at = format!("start[{i}]");
            validate_start(&at, s)?;
            inside_field(&self.field, &at, "", s.x_m, s.y_m)?;
        }
        Ok(())
    }

    /// The `[[obstacle]]` tables: at most 10 000, each with valid numbers
    /// ([`Obstacle::validate`]) and then placed in the arena (obstacle by obstacle).
    fn validate_obstacles(&self) -> Result<(), (String, String)> {
        if self.obstacles.len() > 10_000 {
            return Err((
                "obstacle".into(),
                format!(
                    "{} obstacles: more than the 10000 this simulator supports",
                    self.obstacles.len()
                ),
            ));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(&format!("obstacle[{i}]"))?;
            self.check_obstacle_placement(i, o)?;
        }
        Ok(())
    }

    /// Cross-section checks of obstacle `i`: its centre inside the field, the source not under
    /// it, and no start pose under it.
    fn check_obstacle_placement(&self, i: usize, o: &Obstacle) -> Result<(), (String, String)> {
        let at = format!("obstacle[{i}]");
        let (cx, cy) = o.centre();
        inside_field(&self.field, &at, "its centre ", cx, cy)?;
        if o.contains(self.source.x_m, self.source.y_m) {
            return Err((
                at,
                format!(
                    "covers the source at ({}, {})",
                    self.source.x_m, self.source.y_m
                ),
            ));
        }
        for (j, s) in self.starts.iter().enumerate() {
            if o.contains(s.x_m, s.y_m) {
                return Err((
                    format!("start[{j}]"),
                    format!("({}, {}) lies inside obstacle[{i}]", s.x_m, s.y_m),
                ));
            }
        }
        Ok(())
    }

    /// The `[start_region]`, if any: finite numbers, non-negative extents, every corner inside
    /// the field, and room outside the success circle and the obstacles (its centre not in
    /// either).
    fn validate_start_region(&self) -> Result<(), (String, String)> {
        let Some(r) = &self.start_region else {
            return Ok(());
        };
        for (name, v) in [
            ("x_m", r.x_m),
            ("y_m", r.y_m),
            ("heading_rad", r.heading_rad),
        ] {
            finite(&format!("start_region.{name}"), v)?;
        }
        for (name, v) in [
            ("along_m", r.along_m),
            ("across_m", r.across_m),
            ("heading_spread_rad", r.heading_spread_rad),
        ] {
            finite(&format!("start_region.{name}"), v)?;
            if v < 0.0 {
                return Err((
                    format!("start_region.{name}"),
                    format!("must not be negative, got {v}"),
                ));
            }
        }
        for (k, [x, y]) in r.corners(self.wind.direction_rad).into_iter().enumerate() {
            inside_field(
                &self.field,
                "start_region",
                &format!("its corner {k} "),
                x,
                y,
            )?;
        }
        let d = (r.x_m - self.source.x_m).hypot(r.y_m - self.source.y_m);
        if d <= self.success_radius_m {
            return Err((
                "start_region".into(),
                format!(
                    "its centre ({}, {}) lies within success_radius_m of the source",
                    r.x_m, r.y_m
                ),
            ));
        }
        if let Some(k) = self.obstacles.iter().position(|o| o.contains(r.x_m, r.y_m)) {
            return Err((
                "start_region".into(),
                format!(
                    "its centre ({}, {}) lies inside obstacle[{k}]",
                    r.x_m, r.y_m
                ),
            ));
        }
        Ok(())
    }

    /// Cross-section check: no start pose within `success_radius_m` of the source.
    fn check_starts_away_from_source(&self) -> Result<(), (String, String)> {
        for (j, s) in self.starts.iter().enumerate() {
            let d = (s.x_m - self.source.x_m).hypot(s.y_m - self.source.y_m);
            if d <= self.success_radius_m {
                return Err((
                    format!("start[{j}]"),
                    format!(
                        "({}, {}) lies {d:.3} m from the source, within success_radius_m = {} m: every trial from it would succeed at once",
                        s.x_m, s.y_m, self.success_radius_m
                    ),
                ));
            }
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
        if let Some(r) = &mut out.start_region {
            // Along and across the wind stay as they are: the wind turns with the region.
            let (x, y) = rot(r.x_m, r.y_m);
            (r.x_m, r.y_m) = (clean(x), clean(y));
            r.heading_rad += angle_rad;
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
        if let Some(r) = &mut out.start_region {
            let (x, y) = turn(r.x_m, r.y_m);
            (r.x_m, r.y_m) = (x, y);
            r.heading_rad += angle_rad;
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

/// One `[[start]]` pose's own numbers; `at` is its TOML path (`start[2]`). On error returns
/// (field, problem).
fn validate_start(at: &str, s: &Pose2) -> Result<(), (String, String)> {
    finite(&format!("{at}.x_m"), s.x_m)?;
    finite(&format!("{at}.y_m"), s.y_m)?;
    finite(&format!("{at}.heading_rad"), s.heading_rad)
}

/// The top-level `time_limit_s`: positive, and at most a day.
fn validate_time_limit(time_limit_s: f64) -> Result<(), (String, String)> {
    positive("time_limit_s", time_limit_s)?;
    if time_limit_s > 86_400.0 {
        return Err((
            "time_limit_s".into(),
            format!("{time_limit_s} s is more than a day of simulated time"),
        ));
    }
    Ok(())
}

/// Cross-section check: the point (x, y), the file's `at`, lies inside the field. `what` comes
/// before the point in the message (`"its centre "`, or nothing).
fn inside_field(
    field: &Field,
    at: &str,
    what: &str,
    x: f64,
    y: f64,
) -> Result<(), (String, String)> {
    if field.contains(x, y) {
        return Ok(());
    }
    Err((
        at.to_string(),
        format!(
            "{what}({x}, {y}) lies outside the field{}",
            outside_hint(field)
        ),
    ))
}

/// `v`, the file's `field`, is a finite number; on error returns (field, problem).
fn finite(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!("must be a finite number, got {v}"),
        ))
    }
}

/// `v`, the file's `field`, is a finite positive number; on error returns (field, problem).
fn positive(field: &str, v: f64) -> Result<(), (String, String)> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err((field.to_string(), format!("must be positive, got {v}")))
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

/// A region each trial draws its start pose from (`[start_region]`): a rectangle centred at
/// (`x_m`, `y_m`), `along_m` either side along the wind and `across_m` either side across it,
/// the heading `heading_rad` plus or minus `heading_spread_rad`, all uniform. A pose inside the
/// success circle or an obstacle is drawn again.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartRegion {
    /// The centre's x, m.
    pub x_m: f64,
    /// The centre's y, m.
    pub y_m: f64,
    /// Half-extent along the wind, m.
    pub along_m: f64,
    /// Half-extent across the wind, m.
    pub across_m: f64,
    /// The heading at the centre of its range, rad.
    pub heading_rad: f64,
    /// Half-width of the heading's range, rad (0: always `heading_rad`).
    #[serde(default)]
    pub heading_spread_rad: f64,
}

impl StartRegion {
    /// The world position of the point `along`, `across` (m) from the centre in the wind frame
    /// of a fan blowing toward `wind_direction_rad`.
    pub fn at(&self, wind_direction_rad: f64, along: f64, across: f64) -> [f64; 2] {
        let (s, c) = wind_direction_rad.sin_cos();
        [
            self.x_m + c * along - s * across,
            self.y_m + s * along + c * across,
        ]
    }

    /// The region's four corners in the world frame.
    pub fn corners(&self, wind_direction_rad: f64) -> [[f64; 2]; 4] {
        let (a, b) = (self.along_m, self.across_m);
        [(-a, -b), (a, -b), (a, b), (-a, b)].map(|(u, v)| self.at(wind_direction_rad, u, v))
    }
}
