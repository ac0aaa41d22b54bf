//! The field: an axis-aligned rectangle (the original form), a rectangle turned about its centre
//! (`angle_deg`), or a simple polygon (`polygon_m`), with a walled or open boundary.
//!
//! In memory a field is its bounding box (`x_min_m` .. `y_max_m`) plus, for anything but the
//! axis-aligned rectangle, its outline as a counter-clockwise polygon (`polygon_m`). Code that
//! only needs a domain (grids, the plume's history length, the figures' frame) uses the box;
//! code that needs the edge (containment, walls, the plume's walls and outlet) asks the field.
use serde::{Deserialize, Serialize};

use super::{finite, positive};

/// How the field's edge behaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Rigid walls (static rapier colliders) just outside the field; the flow does not cross them.
    Walls,
    /// No walls: leaving the field ends a trial as a failure.
    Open,
}

/// The field, in metres, in the world frame.
///
/// In a file (`[field]`) it is written one of three ways:
/// - `x_min_m`, `x_max_m`, `y_min_m`, `y_max_m`: an axis-aligned rectangle;
/// - the same four keys and `angle_deg`: that rectangle turned counter-clockwise about its centre;
/// - `polygon_m = [[x, y], ...]`: a simple polygon, vertices counter-clockwise, not closed
///   (the last vertex joins the first).
///
/// Build one in code with [`Field::rectangle`] or [`Field::polygon`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FieldFile", into = "FieldFile")]
pub struct Field {
    /// Left edge (smallest x), m: of the rectangle, or of the outline's bounding box.
    pub x_min_m: f64,
    /// Right edge (largest x), m; must exceed `x_min_m`.
    pub x_max_m: f64,
    /// Bottom edge (smallest y), m.
    pub y_min_m: f64,
    /// Top edge (largest y), m; must exceed `y_min_m`.
    pub y_max_m: f64,
    /// The outline when the field is not the axis-aligned rectangle above: vertices (x, y) in m,
    /// counter-clockwise, simple; the box above is then its bounding box.
    pub polygon_m: Option<Vec<[f64; 2]>>,
    /// Walls or an open edge.
    pub boundary: Boundary,
    /// Thickness of the wall colliders placed outside the field (walls only).
    pub wall_thickness_m: f64,
}

/// The default wall thickness, m.
pub const DEFAULT_WALL_THICKNESS_M: f64 = 0.05;

/// The most vertices a polygon field may have (the simplicity check is quadratic).
pub const MAX_POLYGON_VERTICES: usize = 1000;

/// An edge of the outline: from `a` to `b`, with its outward unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// Start vertex (x, y), m.
    pub a: [f64; 2],
    /// End vertex (x, y), m.
    pub b: [f64; 2],
    /// Outward unit normal (for a counter-clockwise outline: the edge direction turned clockwise).
    pub normal: [f64; 2],
    /// Length, m.
    pub length_m: f64,
}

impl Edge {
    /// Signed distance of (x, y) from the edge's line, positive outside the field.
    pub fn outside_m(&self, x: f64, y: f64) -> f64 {
        (x - self.a[0]) * self.normal[0] + (y - self.a[1]) * self.normal[1]
    }

    /// Where along the edge (x, y) projects, as a fraction of its length (0 at `a`, 1 at `b`).
    pub fn along(&self, x: f64, y: f64) -> f64 {
        let (tx, ty) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        ((x - self.a[0]) * tx + (y - self.a[1]) * ty) / (self.length_m * self.length_m)
    }
}

impl Field {
    /// An axis-aligned rectangle with the default wall thickness.
    pub fn rectangle(
        x_min_m: f64,
        x_max_m: f64,
        y_min_m: f64,
        y_max_m: f64,
        boundary: Boundary,
    ) -> Field {
        Field {
            x_min_m,
            x_max_m,
            y_min_m,
            y_max_m,
            polygon_m: None,
            boundary,
            wall_thickness_m: DEFAULT_WALL_THICKNESS_M,
        }
    }

    /// A polygon field (vertices counter-clockwise, m) with the default wall thickness; its box
    /// is the vertices' bounding box. [`crate::arena::Arena::validate`] checks the polygon.
    pub fn polygon(vertices_m: Vec<[f64; 2]>, boundary: Boundary) -> Field {
        let [x_min_m, x_max_m, y_min_m, y_max_m] = bounding_box(&vertices_m);
        Field {
            x_min_m,
            x_max_m,
            y_min_m,
            y_max_m,
            polygon_m: Some(vertices_m),
            boundary,
            wall_thickness_m: DEFAULT_WALL_THICKNESS_M,
        }
    }

    /// The rectangle `x_min_m..x_max_m` by `y_min_m..y_max_m` turned counter-clockwise by
    /// `angle_rad` about its centre, as a polygon field.
    pub fn turned_rectangle(
        x_min_m: f64,
        x_max_m: f64,
        y_min_m: f64,
        y_max_m: f64,
        angle_rad: f64,
        boundary: Boundary,
    ) -> Field {
        let (cx, cy) = (0.5 * (x_min_m + x_max_m), 0.5 * (y_min_m + y_max_m));
        let (s, c) = angle_rad.sin_cos();
        let corners = [
            [x_min_m, y_min_m],
            [x_max_m, y_min_m],
            [x_max_m, y_max_m],
            [x_min_m, y_max_m],
        ]
        .map(|[x, y]| {
            let (dx, dy) = (x - cx, y - cy);
            [cx + c * dx - s * dy, cy + s * dx + c * dy]
        });
        Field::polygon(corners.to_vec(), boundary)
    }

    /// True for the axis-aligned rectangle (no `polygon_m`).
    pub fn is_rectangle(&self) -> bool {
        self.polygon_m.is_none()
    }

    /// Extent of the bounding box along x, m.
    pub fn width_m(&self) -> f64 {
        self.x_max_m - self.x_min_m
    }
    /// Extent of the bounding box along y, m.
    pub fn height_m(&self) -> f64 {
        self.y_max_m - self.y_min_m
    }

    /// True when (x, y) lies in the closed field (the rectangle, or the polygon and its edges).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let in_box =
            x >= self.x_min_m && x <= self.x_max_m && y >= self.y_min_m && y <= self.y_max_m;
        match &self.polygon_m {
            None => in_box,
            Some(p) => in_box && polygon_contains(p, x, y),
        }
    }

    /// Centre of the bounding box (x, y), m.
    pub fn centre(&self) -> (f64, f64) {
        (
            0.5 * (self.x_min_m + self.x_max_m),
            0.5 * (self.y_min_m + self.y_max_m),
        )
    }

    /// The outline's vertices, counter-clockwise (the rectangle's four corners from
    /// (x_min, y_min) when there is no polygon), m.
    pub fn vertices(&self) -> Vec<[f64; 2]> {
        match &self.polygon_m {
            Some(p) => p.clone(),
            None => vec![
                [self.x_min_m, self.y_min_m],
                [self.x_max_m, self.y_min_m],
                [self.x_max_m, self.y_max_m],
                [self.x_min_m, self.y_max_m],
            ],
        }
    }

    /// The outline's edges, counter-clockwise, with outward normals.
    pub fn edges(&self) -> Vec<Edge> {
        let v = self.vertices();
        edges_of(&v).collect()
    }

    /// The edges of a turned or polygon field without allocating (none for the rectangle).
    pub fn polygon_edges(&self) -> impl Iterator<Item = Edge> + '_ {
        edges_of(self.polygon_m.as_deref().unwrap_or(&[]))
    }

    /// Area, m^2.
    pub fn area_m2(&self) -> f64 {
        signed_area(&self.vertices())
    }

    /// The largest distance between two points of the field, m (the rectangle's diagonal).
    pub fn diameter_m(&self) -> f64 {
        match &self.polygon_m {
            None => self.width_m().hypot(self.height_m()),
            Some(p) => {
                let mut d: f64 = 0.0;
                for (i, a) in p.iter().enumerate() {
                    for b in &p[i + 1..] {
                        d = d.max((a[0] - b[0]).hypot(a[1] - b[1]));
                    }
                }
                d
            }
        }
    }

    /// Checks the `[field]` section: a polygon's outline first (its box is derived from it, so
    /// the box's messages would name keys the file does not have), then the box, its size, a
    /// polygon's area and the wall thickness. Returns (field, problem) on error.
    pub(crate) fn validate(&self) -> Result<(), (String, String)> {
        self.validate_polygon()?;
        let polygon = !self.is_rectangle();
        for (name, v) in [
            ("field.x_min_m", self.x_min_m),
            ("field.x_max_m", self.x_max_m),
            ("field.y_min_m", self.y_min_m),
            ("field.y_max_m", self.y_max_m),
        ] {
            finite(name, v)?;
        }
        if self.x_max_m <= self.x_min_m {
            return Err((
                "field.x_max_m".into(),
                format!(
                    "must exceed field.x_min_m ({} <= {}): the field has no width",
                    self.x_max_m, self.x_min_m
                ),
            ));
        }
        if self.y_max_m <= self.y_min_m {
            return Err((
                "field.y_max_m".into(),
                format!(
                    "must exceed field.y_min_m ({} <= {}): the field has no height",
                    self.y_max_m, self.y_min_m
                ),
            ));
        }
        if self.width_m() > 1.0e3 || self.height_m() > 1.0e3 {
            return Err((
                if polygon { "field.polygon_m" } else { "field" }.into(),
                format!(
                    "{} x {} m is larger than this simulator supports (1 km)",
                    self.width_m(),
                    self.height_m()
                ),
            ));
        }
        if polygon && self.area_m2() < 1e-6 {
            return Err((
                "field.polygon_m".into(),
                format!(
                    "encloses {} m^2: the field has no area (are the vertices in metres?)",
                    self.area_m2()
                ),
            ));
        }
        positive("field.wall_thickness_m", self.wall_thickness_m)
    }

    /// Checks the outline of a polygon field: returns (field, problem) on error, the problem
    /// saying what to write. The rectangle's own keys are checked by [`Field::validate`].
    pub(crate) fn validate_polygon(&self) -> Result<(), (String, String)> {
        let Some(p) = &self.polygon_m else {
            return Ok(());
        };
        let key = "field.polygon_m".to_string();
        if p.len() < 3 {
            return Err((
                key,
                format!(
                    "has {} vertices; a field needs at least 3: write polygon_m = [[x0, y0], [x1, y1], [x2, y2], ...] in metres, counter-clockwise",
                    p.len()
                ),
            ));
        }
        if p.len() > MAX_POLYGON_VERTICES {
            return Err((
                key,
                format!(
                    "has {} vertices, more than the {MAX_POLYGON_VERTICES} this simulator supports",
                    p.len()
                ),
            ));
        }
        for (i, v) in p.iter().enumerate() {
            if !(v[0].is_finite() && v[1].is_finite()) {
                return Err((
                    format!("field.polygon_m[{i}]"),
                    format!(
                        "must be two finite numbers [x, y] in metres, got [{}, {}]",
                        v[0], v[1]
                    ),
                ));
            }
        }
        let n = p.len();
        for i in 0..n {
            let (a, b) = (p[i], p[(i + 1) % n]);
            if (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-9 {
                return Err((
                    format!("field.polygon_m[{}]", (i + 1) % n),
                    format!(
                        "repeats vertex {i} ({}, {}): remove it (the outline closes by itself, do not repeat the first vertex at the end)",
                        a[0], a[1]
                    ),
                ));
            }
        }
        if let Some((i, j)) = first_crossing(p) {
            return Err((
                key,
                format!(
                    "edge {i} (vertex {i} to {}) crosses edge {j} (vertex {j} to {}): the outline must be a simple polygon; list the vertices in order around the field",
                    (i + 1) % n,
                    (j + 1) % n
                ),
            ));
        }
        let area = signed_area(p);
        if area < 0.0 {
            return Err((
                key,
                format!(
                    "runs clockwise (signed area {area:.4} m^2): list the vertices counter-clockwise (reverse the list)"
                ),
            ));
        }
        let [x0, x1, y0, y1] = bounding_box(p);
        if (x0, x1, y0, y1) != (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m) {
            return Err((
                "field".to_string(),
                format!(
                    "the box x {}..{}, y {}..{} is not the polygon's bounding box (x {x0}..{x1}, y {y0}..{y1}): build a polygon field with Field::polygon",
                    self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m
                ),
            ));
        }
        Ok(())
    }
}

/// The edges of a closed outline, vertex i to i + 1, with outward normals (counter-clockwise).
fn edges_of(v: &[[f64; 2]]) -> impl Iterator<Item = Edge> + '_ {
    (0..v.len()).map(move |i| {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
        let length_m = tx.hypot(ty);
        Edge {
            a,
            b,
            normal: [ty / length_m, -tx / length_m],
            length_m,
        }
    })
}

/// [x_min, x_max, y_min, y_max] of the points (infinite for none).
fn bounding_box(p: &[[f64; 2]]) -> [f64; 4] {
    p.iter().fold(
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ],
        |[x0, x1, y0, y1], v| [x0.min(v[0]), x1.max(v[0]), y0.min(v[1]), y1.max(v[1])],
    )
}

/// Shoelace area, positive for counter-clockwise vertices.
fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Point in a polygon, edges included: on an edge (to 1e-12 m) counts as inside, otherwise the
/// crossing-number rule.
pub(crate) fn polygon_contains(p: &[[f64; 2]], x: f64, y: f64) -> bool {
    let n = p.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        // On the edge: collinear and within its extent.
        let cross = (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if cross.abs() <= 1e-12 * len.max(1.0)
            && x >= a[0].min(b[0]) - 1e-12
            && x <= a[0].max(b[0]) + 1e-12
            && y >= a[1].min(b[1]) - 1e-12
            && y <= a[1].max(b[1]) + 1e-12
        {
            return true;
        }
        if (a[1] > y) != (b[1] > y) {
            let xc = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if x < xc {
                inside = !inside;
            }
        }
    }
    inside
}

/// The first pair of non-adjacent edges (i < j) that touch or cross, if any.
fn first_crossing(p: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = p.len();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if v > 0.0 {
            1
        } else if v < 0.0 {
            -1
        } else {
            0
        }
    };
    let on_segment = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        c[0] >= a[0].min(b[0])
            && c[0] <= a[0].max(b[0])
            && c[1] >= a[1].min(b[1])
            && c[1] <= a[1].max(b[1])
    };
    let intersects = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| {
        let (o1, o2, o3, o4) = (
            orient(a, b, c),
            orient(a, b, d),
            orient(c, d, a),
            orient(c, d, b),
        );
        (o1 != o2 && o3 != o4)
            || (o1 == 0 && on_segment(a, b, c))
            || (o2 == 0 && on_segment(a, b, d))
            || (o3 == 0 && on_segment(c, d, a))
            || (o4 == 0 && on_segment(c, d, b))
    };
    for i in 0..n {
        for j in i + 1..n {
            // Adjacent edges share a vertex; they overlap only when they fold back on each other.
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (a, b, c, d) = (p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]);
            if adjacent {
                // Folding back: the far vertex of one lies on the other (collinear, reversed).
                let (shared, x, y) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                if orient(x, shared, y) == 0
                    && (on_segment(x, shared, y) || on_segment(y, shared, x))
                {
                    return Some((i, j));
                }
                continue;
            }
            if intersects(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

/// `[field]` as written in a file: which keys are present decides the shape.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    x_min_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    x_max_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    y_min_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    y_max_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angle_deg: Option<f64>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "vertices_of_two"
    )]
    polygon_m: Option<Vec<[f64; 2]>>,
    boundary: Boundary,
    #[serde(default = "default_wall_thickness")]
    wall_thickness_m: f64,
}

/// `polygon_m` as written: each vertex exactly two numbers (a vertex of four is refused, not
/// cut to its first two).
fn vertices_of_two<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<Vec<[f64; 2]>>, D::Error> {
    let raw: Option<Vec<Vec<f64>>> = Option::deserialize(d)?;
    raw.map(|vertices| {
        vertices
            .into_iter()
            .enumerate()
            .map(|(i, v)| match v[..] {
                [x, y] => Ok([x, y]),
                _ => Err(serde::de::Error::custom(format!(
                    "polygon_m[{i}] has {} numbers; a vertex is [x, y] in metres",
                    v.len()
                ))),
            })
            .collect()
    })
    .transpose()
}

fn default_wall_thickness() -> f64 {
    DEFAULT_WALL_THICKNESS_M
}

const SHAPES: &str = "write the field as a rectangle (x_min_m, x_max_m, y_min_m, y_max_m in metres; add angle_deg to turn it counter-clockwise about its centre) or as a polygon (polygon_m = [[x, y], ...] in metres, counter-clockwise)";

impl TryFrom<FieldFile> for Field {
    type Error = String;

    fn try_from(f: FieldFile) -> Result<Field, String> {
        let rect = [
            ("x_min_m", f.x_min_m),
            ("x_max_m", f.x_max_m),
            ("y_min_m", f.y_min_m),
            ("y_max_m", f.y_max_m),
        ];
        let mut field = if let Some(polygon) = f.polygon_m {
            let mut extra: Vec<&str> = rect
                .iter()
                .filter(|(_, v)| v.is_some())
                .map(|(k, _)| *k)
                .collect();
            if f.angle_deg.is_some() {
                extra.push("angle_deg");
            }
            if !extra.is_empty() {
                return Err(format!(
                    "[field] has both polygon_m and {}: a polygon field takes only polygon_m (with boundary and wall_thickness_m); remove {} or polygon_m",
                    extra.join(", "),
                    extra.join(", ")
                ));
            }
            Field::polygon(polygon, f.boundary)
        } else {
            let missing: Vec<&str> = rect
                .iter()
                .filter(|(_, v)| v.is_none())
                .map(|(k, _)| *k)
                .collect();
            if !missing.is_empty() {
                return Err(format!("[field] lacks {}: {SHAPES}", missing.join(", ")));
            }
            let [x0, x1, y0, y1] = rect.map(|(_, v)| v.unwrap_or(f64::NAN));
            match f.angle_deg {
                // Zero is the plain rectangle, so that `angle_deg = 0` changes nothing.
                None | Some(0.0) => Field::rectangle(x0, x1, y0, y1, f.boundary),
                Some(a) if !a.is_finite() => {
                    return Err(format!(
                        "[field] angle_deg must be a finite number of degrees, got {a}"
                    ));
                }
                Some(a) => {
                    // The rectangle's own keys are checked before turning it, with their names.
                    for (k, v) in rect {
                        let v = v.unwrap_or(f64::NAN);
                        if !v.is_finite() {
                            return Err(format!("[field] {k} must be a finite number, got {v}"));
                        }
                    }
                    if x1 <= x0 || y1 <= y0 {
                        return Err(format!(
                            "[field] the rectangle to turn is empty (x {x0}..{x1}, y {y0}..{y1}): x_max_m must exceed x_min_m and y_max_m exceed y_min_m"
                        ));
                    }
                    Field::turned_rectangle(x0, x1, y0, y1, a.to_radians(), f.boundary)
                }
            }
        };
        field.wall_thickness_m = f.wall_thickness_m;
        Ok(field)
    }
}

impl From<Field> for FieldFile {
    fn from(f: Field) -> FieldFile {
        let rect = f.polygon_m.is_none();
        let some_if = |v: f64| rect.then_some(v);
        FieldFile {
            x_min_m: some_if(f.x_min_m),
            x_max_m: some_if(f.x_max_m),
            y_min_m: some_if(f.y_min_m),
            y_max_m: some_if(f.y_max_m),
            angle_deg: None,
            polygon_m: f.polygon_m,
            boundary: f.boundary,
            wall_thickness_m: f.wall_thickness_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Field {
        Field::polygon(
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            Boundary::Open,
        )
    }

    #[test]
    fn polygon_containment_includes_edges_and_excludes_notches() {
        // An L: the square with its top-right quarter cut away.
        let l = Field::polygon(
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 0.5],
                [0.5, 0.5],
                [0.5, 1.0],
                [0.0, 1.0],
            ],
            Boundary::Open,
        );
        assert!(l.validate_polygon().is_ok());
        assert!(l.contains(0.25, 0.75) && l.contains(0.75, 0.25));
        assert!(!l.contains(0.75, 0.75), "the notch is outside");
        assert!(
            l.contains(0.5, 0.75) && l.contains(1.0, 0.25),
            "edges are inside"
        );
        assert!(!l.contains(-0.01, 0.5));
        assert!((l.area_m2() - 0.75).abs() < 1e-12);
    }

    #[test]
    fn a_turned_rectangle_keeps_its_size_and_centre() {
        let f = Field::turned_rectangle(
            -0.15,
            1.65,
            -0.675,
            0.675,
            30f64.to_radians(),
            Boundary::Open,
        );
        assert!((f.area_m2() - 1.8 * 1.35).abs() < 1e-12);
        assert!((f.diameter_m() - 1.8f64.hypot(1.35)).abs() < 1e-12);
        let (cx, cy) = (0.75, 0.0);
        assert!(f.contains(cx, cy));
        // One point each side of each turned edge: 0.9 m along the turned long axis, 0.675 m
        // along the turned short one.
        let (s, c) = 30f64.to_radians().sin_cos();
        let along = |d: f64, e: f64| (cx + c * d - s * e, cy + s * d + c * e);
        let (x, y) = along(0.89, 0.0);
        assert!(f.contains(x, y));
        let (x, y) = along(0.91, 0.0);
        assert!(!f.contains(x, y));
        let (x, y) = along(0.0, 0.67);
        assert!(f.contains(x, y));
        let (x, y) = along(0.0, 0.68);
        assert!(!f.contains(x, y));
        for e in f.edges() {
            assert!((e.normal[0].hypot(e.normal[1]) - 1.0).abs() < 1e-12);
            assert!(e.outside_m(cx, cy) < 0.0, "normals point outward");
        }
    }

    #[test]
    fn bad_polygons_are_refused_with_what_to_write() {
        let mut f = square();
        f.polygon_m = Some(vec![[0.0, 0.0], [1.0, 0.0]]);
        let (k, m) = f.validate_polygon().unwrap_err();
        assert_eq!(k, "field.polygon_m");
        assert!(m.contains("at least 3"), "{m}");

        let cw = Field::polygon(
            vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
            Boundary::Open,
        );
        let (_, m) = cw.validate_polygon().unwrap_err();
        assert!(
            m.contains("counter-clockwise") && m.contains("reverse"),
            "{m}"
        );

        let bow = Field::polygon(
            vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
            Boundary::Open,
        );
        let (_, m) = bow.validate_polygon().unwrap_err();
        assert!(m.contains("crosses") && m.contains("simple"), "{m}");

        let closed = Field::polygon(
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]],
            Boundary::Open,
        );
        let (k, m) = closed.validate_polygon().unwrap_err();
        assert_eq!(k, "field.polygon_m[0]");
        assert!(m.contains("do not repeat the first vertex"), "{m}");

        let mut moved = square();
        moved.x_max_m = 2.0;
        let (k, m) = moved.validate_polygon().unwrap_err();
        assert_eq!(k, "field");
        assert!(m.contains("Field::polygon"), "{m}");
    }

    #[test]
    fn a_spike_that_folds_back_is_not_simple() {
        let f = Field::polygon(
            vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
            Boundary::Open,
        );
        assert!(f.validate_polygon().is_err());
    }
}
