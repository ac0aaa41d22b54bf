//! From a URDF (any author's) to the planar geometry of a Mecanum robot: footprint, mass, yaw
//! inertia, wheel positions and radii, and the sensor offset. Everything is expressed in the
//! chassis frame (x forward, y left) at zero joint positions and projected on the floor.
use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

use super::error::RobotError;
use super::params::RobotParams;

/// One wheel as the URDF places it, in the chassis frame.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelGeometry {
    /// Name of the wheel's joint in the URDF.
    pub joint: String,
    /// x of the wheel centre in the chassis frame (forward), m.
    pub x_m: f64,
    /// y of the wheel centre in the chassis frame (left), m.
    pub y_m: f64,
    /// Wheel radius, m (from its cylinder or sphere, or `wheels.radius_m`).
    pub radius_m: f64,
}

/// The planar robot the simulation needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotGeometry {
    /// The URDF's robot name.
    pub name: String,
    /// The link taken as the chassis.
    pub chassis_link: String,
    /// Total mass, kg (the sum of the links' `<inertial>` masses, or the robot TOML's `mass_kg`).
    pub mass_kg: f64,
    /// Yaw inertia about the centre of mass.
    pub inertia_kgm2: f64,
    /// Centre of mass in the chassis frame.
    pub com_m: [f64; 2],
    /// Convex hull of every collision shape projected on the floor (counter-clockwise).
    pub footprint_m: Vec<[f64; 2]>,
    /// FL, FR, RL, RR.
    pub wheels: [WheelGeometry; 4],
    /// The sensor inlet in the chassis frame.
    pub sensor_m: [f64; 2],
    /// What the loader assumed, for the user to check (mesh replacements and fallbacks).
    pub notes: Vec<String>,
}

impl RobotGeometry {
    /// Checks the numbers a simulation relies on: positive finite mass, inertia and wheel radii,
    /// finite centre of mass, wheel and sensor positions, and a footprint of at least three
    /// finite points. The loader only builds geometry that passes; this catches geometry set in
    /// code. `urdf` names the file in the error.
    pub fn validate(&self, urdf: &Path) -> Result<(), RobotError> {
        let bad = |element: String, problem: String| RobotError::UrdfInvalid {
            path: urdf.to_path_buf(),
            element,
            problem,
        };
        let positive = |element: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(
                    element.to_string(),
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        let finite = |element: String, p: [f64; 2]| {
            if p.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(bad(element, format!("must be finite, got {p:?}")))
            }
        };
        positive("robot mass_kg", self.mass_kg)?;
        positive("robot inertia_kgm2", self.inertia_kgm2)?;
        finite("robot centre of mass".into(), self.com_m)?;
        finite("sensor link position".into(), self.sensor_m)?;
        for w in &self.wheels {
            positive(&format!("joint `{}` wheel radius", w.joint), w.radius_m)?;
            finite(
                format!("joint `{}` wheel position", w.joint),
                [w.x_m, w.y_m],
            )?;
        }
        if self.footprint_m.len() < 3 {
            return Err(bad(
                "robot footprint".into(),
                format!("needs at least 3 points, got {}", self.footprint_m.len()),
            ));
        }
        for (k, p) in self.footprint_m.iter().enumerate() {
            finite(format!("robot footprint point {k}"), *p)?;
        }
        Ok(())
    }
}

fn pose_of(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    // URDF rpy: fixed-axis X, then Y, then Z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

fn finite_pose(p: &urdf_rs::Pose) -> bool {
    p.xyz.0.iter().chain(p.rpy.0.iter()).all(|v| v.is_finite())
}

/// Points on the surface of a primitive (in its own frame), enough for a floor-plane hull.
fn primitive_points(geometry: &urdf_rs::Geometry) -> Option<Vec<Point3<f64>>> {
    const N: usize = 24;
    let circle = |r: f64, z: f64| {
        (0..N).map(move |k| {
            let a = k as f64 * std::f64::consts::TAU / N as f64;
            Point3::new(r * a.cos(), r * a.sin(), z)
        })
    };
    match geometry {
        urdf_rs::Geometry::Box { size } => Some(box_points(size.0)),
        urdf_rs::Geometry::Cylinder { radius, length } => Some(
            circle(*radius, -0.5 * length)
                .chain(circle(*radius, 0.5 * length))
                .collect(),
        ),
        urdf_rs::Geometry::Capsule { radius, length } => {
            let mut pts: Vec<Point3<f64>> = Vec::new();
            for z in [-0.5 * length, 0.5 * length] {
                // A sphere's outline in every plane through the axis.
                for k in 0..N {
                    let a = k as f64 * std::f64::consts::TAU / N as f64;
                    for b in 0..N / 2 {
                        let e = b as f64 * std::f64::consts::PI / (N / 2) as f64;
                        pts.push(Point3::new(
                            radius * e.sin() * a.cos(),
                            radius * e.sin() * a.sin(),
                            z + radius * e.cos(),
                        ));
                    }
                }
            }
            Some(pts)
        }
        urdf_rs::Geometry::Sphere { radius } => {
            let mut pts = Vec::new();
            for k in 0..N {
                let a = k as f64 * std::f64::consts::TAU / N as f64;
                for b in 0..N / 2 {
                    let e = b as f64 * std::f64::consts::PI / (N / 2) as f64;
                    pts.push(Point3::new(
                        radius * e.sin() * a.cos(),
                        radius * e.sin() * a.sin(),
                        radius * e.cos(),
                    ));
                }
            }
            Some(pts)
        }
        urdf_rs::Geometry::Mesh { .. } => None,
    }
}

fn box_points(size: [f64; 3]) -> Vec<Point3<f64>> {
    let [hx, hy, hz] = size.map(|v| 0.5 * v);
    let mut pts = Vec::with_capacity(8);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                pts.push(Point3::new(sx * hx, sy * hy, sz * hz));
            }
        }
    }
    pts
}

fn geometry_numbers_ok(geometry: &urdf_rs::Geometry) -> Result<(), String> {
    let check = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(format!("{name} must be a positive number, got {v}"))
        }
    };
    match geometry {
        urdf_rs::Geometry::Box { size } => {
            for v in size.0 {
                check("box size", v)?;
            }
            Ok(())
        }
        urdf_rs::Geometry::Cylinder { radius, length }
        | urdf_rs::Geometry::Capsule { radius, length } => {
            check("radius", *radius)?;
            check("length", *length)
        }
        urdf_rs::Geometry::Sphere { radius } => check("radius", *radius),
        urdf_rs::Geometry::Mesh { .. } => Ok(()),
    }
}

/// The box with the inertia of a link's `<inertial>` (a solid box of the same mass and moments).
fn inertial_box(inertial: &urdf_rs::Inertial) -> Option<[f64; 3]> {
    let m = inertial.mass.value;
    let i = &inertial.inertia;
    if m <= 0.0 {
        return None;
    }
    let a2 = 6.0 * (i.iyy + i.izz - i.ixx) / m;
    let b2 = 6.0 * (i.ixx + i.izz - i.iyy) / m;
    let c2 = 6.0 * (i.ixx + i.iyy - i.izz) / m;
    // A flat plate has c = 0; only its floor-plane sides matter for the footprint.
    if a2 > 0.0 && b2 > 0.0 {
        Some([a2.sqrt(), b2.sqrt(), c2.max(1e-6).sqrt()])
    } else {
        None
    }
}

/// Convex hull of floor points, counter-clockwise (parry2d's, which works in f32: it picks the
/// hull's vertices, which are then taken at their full f64 precision).
pub(crate) fn convex_hull(pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let single: Vec<rapier2d::parry::math::Vector2> = pts
        .iter()
        .map(|p| rapier2d::parry::math::Vector2::new(p[0] as f32, p[1] as f32))
        .collect();
    rapier2d::parry::transformation::convex_hull_idx(&single)
        .into_iter()
        .map(|i| pts[i])
        .collect()
}

/// The farthest a robot's collision shapes may reach from its chassis origin, m: a tabletop
/// plume tracer is well under a metre across; beyond this a size or a position is a typo or the
/// wrong unit.
pub const MAX_ROBOT_EXTENT_M: f64 = 100.0;

/// The heaviest robot (kg), and the largest yaw inertia (kg m^2), a robot TOML may give: a
/// tabletop plume tracer weighs a few kilograms; beyond this a value is a typo or the wrong unit.
pub const MAX_ROBOT_MASS_KG: f64 = 1000.0;

/// The deepest nesting of XML elements a URDF may have. Real ones nest four or five deep; the
/// XML parser recurses per level, so a file nested a million deep would overflow the stack.
pub const MAX_XML_DEPTH: usize = 64;

/// Refuses, before the XML parser sees it, text whose elements nest deeper than
/// [`MAX_XML_DEPTH`]: a linear scan of the tags (comments, CDATA, declarations and quoted
/// attribute values skipped), naming the line where the limit is passed.
fn check_xml_depth(text: &str) -> Result<(), String> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    let skip_to = |from: usize, end: &[u8]| {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |p| from + p + end.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = skip_to(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_to(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") || rest.starts_with(b"<!") {
            i = skip_to(i + 2, b">");
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = skip_to(i + 2, b">");
        } else {
            // An opening tag: find its end outside quoted attribute values.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if j > i + 1 && b[j - 1] != b'/' {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    let line = text[..i].matches('\n').count() + 1;
                    return Err(format!(
                        "line {line}: elements nest deeper than {MAX_XML_DEPTH} levels (a URDF nests a few)"
                    ));
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}

/// The first line (1-based) that carries xacro markup, and an excerpt of it: the xacro
/// namespace, a `<xacro:...>` element or a `${...}` expression (none of which plain URDF has).
fn xacro_markup(text: &str) -> Option<(usize, String)> {
    text.lines().enumerate().find_map(|(i, l)| {
        (l.contains("xmlns:xacro") || l.contains("<xacro:") || l.contains("${"))
            .then(|| (i + 1, crate::util::excerpt(l.trim())))
    })
}

/// Where a xacro source's expansion goes: `robot.urdf.xacro` -> `robot.urdf`, `robot.xacro` ->
/// `robot.urdf`.
pub(crate) fn expanded_name(path: &Path) -> std::path::PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    if stem.ends_with(".urdf") {
        path.with_file_name(stem.as_ref())
    } else {
        path.with_extension("urdf")
    }
}

/// Builds the planar geometry from URDF text. `path` names the file in errors.
///
/// Structure before parameters: the links, the joint tree, the chassis and the wheel joints
/// first, so the first message is the real blocker; then the masses and inertias, the wheels'
/// positions and radii, the sensor and the footprint.
pub fn geometry_from_urdf(
    text: &str,
    path: &Path,
    params: &RobotParams,
    params_path: &Path,
) -> Result<RobotGeometry, RobotError> {
    let inputs = Inputs {
        params,
        urdf_path: path,
        params_path,
    };
    let urdf = parse_urdf(text, path)?;
    let tree = LinkTree::index(&urdf, &inputs)?;
    let root = tree.root(&inputs)?;
    let chassis = chassis_link(&tree, root, &inputs)?;
    let view = ChassisView::place_links(tree, chassis, &inputs)?;
    let wheel_joints = wheel_joints(&urdf, &inputs)?;
    let inertials = sum_inertials(&view, &inputs)?;
    let mut notes = Vec::new();
    let (mass_kg, com) = mass_and_centre(&inertials, &inputs, &mut notes)?;
    let inertia_kgm2 = yaw_inertia(&inertials, &com, &inputs)?;
    let wheels = wheels_from_joints(&wheel_joints, &view, &inputs)?;
    let sensor_m = sensor_position(&view, &inputs)?;
    let wheel_radii = wheel_radius_by_link(&wheel_joints, &wheels);
    let footprint_m = footprint_from_collisions(&view, &wheel_radii, &inputs, &mut notes)?;
    Ok(RobotGeometry {
        name: urdf.name.clone(),
        chassis_link: chassis.to_string(),
        mass_kg,
        inertia_kgm2,
        com_m: [com.x, com.y],
        footprint_m,
        wheels,
        sensor_m,
        notes,
    })
}

/// What [`geometry_from_urdf`] is given besides the URDF's text: the robot TOML's parameters,
/// and the two files, which its messages name.
struct Inputs<'a> {
    params: &'a RobotParams,
    urdf_path: &'a Path,
    params_path: &'a Path,
}

impl Inputs<'_> {
    /// The URDF parses but `element` of it is inconsistent.
    fn urdf_invalid(&self, element: String, problem: String) -> RobotError {
        RobotError::UrdfInvalid {
            path: self.urdf_path.to_path_buf(),
            element,
            problem,
        }
    }

    /// The URDF lacks what a Mecanum robot needs.
    fn not_mecanum(&self, missing: String) -> RobotError {
        RobotError::NotMecanum {
            path: self.urdf_path.to_path_buf(),
            missing,
        }
    }

    /// The robot TOML's `field` is wrong (out of range, or naming what the URDF lacks).
    fn toml_invalid(&self, field: String, problem: String) -> RobotError {
        RobotError::Invalid {
            path: self.params_path.to_path_buf(),
            field,
            problem,
        }
    }
}

/// Parses the URDF text, first refusing xacro markup (naming the file its expansion would go
/// to) and nesting deeper than [`MAX_XML_DEPTH`].
fn parse_urdf(text: &str, path: &Path) -> Result<urdf_rs::Robot, RobotError> {
    if let Some((line, excerpt)) = xacro_markup(text) {
        return Err(RobotError::Xacro {
            path: path.to_path_buf(),
            expanded: expanded_name(path),
            line,
            excerpt,
        });
    }
    check_xml_depth(text).map_err(|message| RobotError::Urdf {
        path: path.to_path_buf(),
        message,
    })?;
    urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
        path: path.to_path_buf(),
        message: crate::util::shorten_lines(&e.to_string()),
    })
}

/// The URDF's `<link>`s by name, and its joint tree: for each link, the `<joint>` whose child
/// it is.
struct LinkTree<'u> {
    links: BTreeMap<&'u str, &'u urdf_rs::Link>,
    parent_joint: BTreeMap<&'u str, &'u urdf_rs::Joint>,
}

impl<'u> LinkTree<'u> {
    /// Indexes the `<link>`s (at least one, no name twice) and the `<joint>`s, in any order:
    /// each joins two defined links with a finite `<origin>`, and no link is the child of two.
    fn index(urdf: &'u urdf_rs::Robot, inputs: &Inputs) -> Result<Self, RobotError> {
        if urdf.links.is_empty() {
            return Err(inputs.not_mecanum("the URDF has no <link>: no chassis".into()));
        }
        let mut links = BTreeMap::new();
        for link in &urdf.links {
            if links.insert(link.name.as_str(), link).is_some() {
                return Err(inputs.urdf_invalid(
                    format!("link `{}`", crate::util::excerpt(&link.name)),
                    "is defined twice".into(),
                ));
            }
        }
        let mut parent_joint: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
        for joint in &urdf.joints {
            for end in [&joint.parent.link, &joint.child.link] {
                if !links.contains_key(end.as_str()) {
                    return Err(inputs.urdf_invalid(
                        format!("joint `{}`", crate::util::excerpt(&joint.name)),
                        format!("refers to link `{end}`, which the URDF does not define"),
                    ));
                }
            }
            if !finite_pose(&joint.origin) {
                return Err(inputs.urdf_invalid(
                    format!("joint `{}` origin", crate::util::excerpt(&joint.name)),
                    "must hold finite numbers".into(),
                ));
            }
            if parent_joint
                .insert(joint.child.link.as_str(), joint)
                .is_some()
            {
                return Err(inputs.urdf_invalid(
                    format!("link `{}`", joint.child.link),
                    "is the child of two joints".into(),
                ));
            }
        }
        Ok(LinkTree {
            links,
            parent_joint,
        })
    }

    /// The tree's root: the one link that is no joint's `<child>`.
    fn root(&self, inputs: &Inputs) -> Result<&'u str, RobotError> {
        let roots: Vec<&str> = self
            .links
            .keys()
            .copied()
            .filter(|l| !self.parent_joint.contains_key(l))
            .collect();
        match roots.as_slice() {
            [one] => Ok(*one),
            [] => Err(inputs.not_mecanum(
                "the joints form a loop (every link is some joint's child): no root link to serve as the chassis; in the URDF, make the chassis link no joint's <child>".into(),
            )),
            many => Err(inputs.not_mecanum(format!(
                "the links form {} separate trees (roots {}): no single chassis; in the URDF, join each extra root to the chassis with a fixed joint (<joint type=\"fixed\"> with <parent link=\"CHASSIS\"/> and <child link=\"ROOT\"/>)",
                many.len(),
                many.join(", ")
            ))),
        }
    }
}

/// The chassis link: the one the robot TOML's `chassis_link` names (a link of the URDF), or
/// else the tree's root.
fn chassis_link<'u>(
    tree: &LinkTree<'u>,
    root: &'u str,
    inputs: &Inputs,
) -> Result<&'u str, RobotError> {
    let Some(name) = &inputs.params.chassis_link else {
        return Ok(root);
    };
    match tree.links.get_key_value(name.as_str()) {
        Some((&link, _)) => Ok(link),
        None => Err(inputs.toml_invalid(
            "chassis_link".into(),
            format!(
                "{} has no link `{name}`; write one of its links (the root is `{root}`): {}",
                inputs.urdf_path.display(),
                link_names(&tree.links)
            ),
        )),
    }
}

/// The URDF's links seen from the chassis: each link by name, and its pose in the chassis
/// frame at zero joint positions.
struct ChassisView<'u> {
    chassis: &'u str,
    links: BTreeMap<&'u str, &'u urdf_rs::Link>,
    poses: BTreeMap<&'u str, Isometry3<f64>>,
}

impl<'u> ChassisView<'u> {
    /// Places every link of `tree` in the frame of `chassis`, chaining the joints' `<origin>`s
    /// from the root (a chain longer than the tree is a loop of joints).
    fn place_links(
        tree: LinkTree<'u>,
        chassis: &'u str,
        inputs: &Inputs,
    ) -> Result<Self, RobotError> {
        let mut to_root: BTreeMap<&str, Isometry3<f64>> = BTreeMap::new();
        for &name in tree.links.keys() {
            let mut chain = Vec::new();
            let mut cur = name;
            while let Some(j) = tree.parent_joint.get(cur) {
                chain.push(*j);
                cur = j.parent.link.as_str();
                if chain.len() > tree.links.len() {
                    return Err(inputs.not_mecanum("the joints form a loop".into()));
                }
            }
            let mut pose = Isometry3::identity();
            for j in chain.iter().rev() {
                pose *= pose_of(&j.origin);
            }
            to_root.insert(name, pose);
        }
        let root_to_chassis = to_root[chassis].inverse();
        let poses = to_root
            .into_iter()
            .map(|(name, pose)| (name, root_to_chassis * pose))
            .collect();
        Ok(ChassisView {
            chassis,
            links: tree.links,
            poses,
        })
    }

    /// The pose of `link` in the chassis frame.
    fn pose(&self, link: &str) -> Isometry3<f64> {
        self.poses[link]
    }
}

/// The four wheel joints, FL, FR, RL, RR when the robot TOML's `wheel_joints` names them, or
/// else the URDF's continuous joints (in the URDF's order).
fn wheel_joints<'u>(
    urdf: &'u urdf_rs::Robot,
    inputs: &Inputs,
) -> Result<Vec<&'u urdf_rs::Joint>, RobotError> {
    match &inputs.params.wheel_joints {
        Some(names) => named_wheel_joints(urdf, names, inputs),
        None => continuous_wheel_joints(urdf, inputs),
    }
}

/// The `<joint>`s the robot TOML's `wheel_joints` names: four, each a turning joint (continuous
/// or revolute) of the URDF.
fn named_wheel_joints<'u>(
    urdf: &'u urdf_rs::Robot,
    names: &[String],
    inputs: &Inputs,
) -> Result<Vec<&'u urdf_rs::Joint>, RobotError> {
    if names.len() != 4 {
        return Err(inputs.toml_invalid(
            "wheel_joints".into(),
            format!(
                "names {} joints; a Mecanum robot has four (FL, FR, RL, RR)",
                names.len()
            ),
        ));
    }
    let mut out = Vec::new();
    for n in names {
        match urdf.joints.iter().find(|j| &j.name == n) {
            Some(j)
                if !matches!(
                    j.joint_type,
                    urdf_rs::JointType::Continuous | urdf_rs::JointType::Revolute
                ) =>
            {
                return Err(inputs.toml_invalid(
                    "wheel_joints".into(),
                    format!(
                        "joint `{n}` of {} is of type {:?}: a wheel turns (continuous or revolute)",
                        inputs.urdf_path.display(),
                        j.joint_type
                    ),
                ));
            }
            Some(j) => out.push(j),
            None => {
                return Err(inputs.toml_invalid(
                    "wheel_joints".into(),
                    format!(
                        "{} has no joint `{n}`; its turning joints are: {}",
                        inputs.urdf_path.display(),
                        turning_joint_names(urdf)
                    ),
                ));
            }
        }
    }
    Ok(out)
}

/// The URDF's `<joint type="continuous">`s, which must be exactly four when the robot TOML
/// names no wheel joints.
fn continuous_wheel_joints<'u>(
    urdf: &'u urdf_rs::Robot,
    inputs: &Inputs,
) -> Result<Vec<&'u urdf_rs::Joint>, RobotError> {
    let continuous: Vec<&urdf_rs::Joint> = urdf
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Continuous)
        .collect();
    if continuous.len() != 4 {
        let names: Vec<&str> = continuous.iter().map(|j| j.name.as_str()).collect();
        return Err(inputs.not_mecanum(format!(
            "found {} wheel joint(s) of type \"continuous\"{}; a Mecanum robot needs exactly four{}",
            continuous.len(),
            if names.is_empty() {
                String::new()
            } else {
                format!(" ({})", names.join(", "))
            },
            if continuous.len() > 4 {
                " (name them in `wheel_joints` in the robot TOML)"
            } else {
                ""
            }
        )));
    }
    Ok(continuous)
}

/// The links' `<inertial>`s in the chassis frame, summed over the links with a mass.
struct Inertials {
    /// Total mass, kg.
    mass_kg: f64,
    /// Sum of mass times centre, kg m.
    moment: Vector3<f64>,
    /// Each link's mass, centre and inertia tensor (turned into the chassis frame).
    parts: Vec<(f64, Point3<f64>, Matrix3<f64>)>,
}

/// Sums every link's `<inertial>` (finite numbers and a mass of at least zero) in the chassis
/// frame.
fn sum_inertials(view: &ChassisView, inputs: &Inputs) -> Result<Inertials, RobotError> {
    let mut sum = Inertials {
        mass_kg: 0.0,
        moment: Vector3::zeros(),
        parts: Vec::new(),
    };
    for (&name, link) in &view.links {
        let inertial = &link.inertial;
        let m = inertial.mass.value;
        let i = &inertial.inertia;
        let numbers = [m, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
        if numbers.iter().any(|v| !v.is_finite()) || !finite_pose(&inertial.origin) {
            return Err(inputs.urdf_invalid(
                format!("link `{}` <inertial>", crate::util::excerpt(name)),
                "must hold finite numbers".into(),
            ));
        }
        if m < 0.0 {
            return Err(inputs.urdf_invalid(
                format!("link `{}` <mass>", crate::util::excerpt(name)),
                format!("must not be negative, got {m}"),
            ));
        }
        if m == 0.0 {
            continue;
        }
        let pose = view.pose(name) * pose_of(&inertial.origin);
        let c = pose * Point3::origin();
        let local = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let r = pose.rotation.to_rotation_matrix();
        let rotated = r.matrix() * local * r.matrix().transpose();
        sum.mass_kg += m;
        sum.moment += m * c.coords;
        sum.parts.push((m, c, rotated));
    }
    Ok(sum)
}

/// The robot's mass and centre of mass: the robot TOML's `mass_kg` (noted) with the URDF's
/// centre of mass, or else the URDF's `<inertial>` masses.
fn mass_and_centre(
    inertials: &Inertials,
    inputs: &Inputs,
    notes: &mut Vec<String>,
) -> Result<(f64, Vector3<f64>), RobotError> {
    let (mass, moment) = (inertials.mass_kg, inertials.moment);
    if let Some(m) = inputs.params.mass_kg {
        if !(m.is_finite() && m > 0.0 && m <= MAX_ROBOT_MASS_KG) {
            return Err(inputs.toml_invalid(
                "mass_kg".into(),
                format!("must be a positive number of at most {MAX_ROBOT_MASS_KG} kg, got {m}"),
            ));
        }
        notes.push(format!("mass {m} kg from the robot TOML (URDF: {mass} kg)"));
        let com = if mass > 0.0 {
            moment / mass
        } else {
            Vector3::zeros()
        };
        Ok((m, com))
    } else if mass > 0.0 {
        Ok((mass, moment / mass))
    } else {
        Err(inputs.not_mecanum(
            "no link has an <inertial> mass (or set `mass_kg` and `inertia_kgm2` in the robot TOML)"
                .into(),
        ))
    }
}

/// The yaw inertia about the centre of mass `com`: the robot TOML's `inertia_kgm2`, or else
/// the links' `<inertia>` moved to `com` (parallel axes).
fn yaw_inertia(
    inertials: &Inertials,
    com: &Vector3<f64>,
    inputs: &Inputs,
) -> Result<f64, RobotError> {
    if let Some(iz) = inputs.params.inertia_kgm2 {
        if !(iz.is_finite() && iz > 0.0 && iz <= MAX_ROBOT_MASS_KG) {
            return Err(inputs.toml_invalid(
                "inertia_kgm2".into(),
                format!(
                    "must be a positive number of at most {MAX_ROBOT_MASS_KG} kg m^2, got {iz}"
                ),
            ));
        }
        return Ok(iz);
    }
    let iz: f64 = inertials
        .parts
        .iter()
        .map(|(m, c, i)| i[(2, 2)] + m * ((c.x - com.x).powi(2) + (c.y - com.y).powi(2)))
        .sum();
    if iz.is_nan() || iz <= 0.0 {
        return Err(inputs.not_mecanum(
            "the links' <inertia> give no yaw inertia (or set `inertia_kgm2` in the robot TOML)"
                .into(),
        ));
    }
    Ok(iz)
}

/// The four wheels, FL, FR, RL, RR: each wheel joint's child link placed in the chassis frame
/// with its radius, then sorted by position (unless the robot TOML named them in order); no
/// two may sit at one place.
fn wheels_from_joints(
    wheel_joints: &[&urdf_rs::Joint],
    view: &ChassisView,
    inputs: &Inputs,
) -> Result<[WheelGeometry; 4], RobotError> {
    let mut wheels = Vec::new();
    for j in wheel_joints {
        wheels.push(wheel_from_joint(j, view, inputs)?);
    }
    let wheels = if inputs.params.wheel_joints.is_some() {
        wheels
    } else {
        order_wheels(wheels).map_err(|missing| inputs.not_mecanum(missing))?
    };
    let wheels: [WheelGeometry; 4] = wheels.try_into().expect("four wheels");
    for w in &wheels {
        if wheels
            .iter()
            .filter(|o| (o.x_m - w.x_m).abs() < 1e-6 && (o.y_m - w.y_m).abs() < 1e-6)
            .count()
            > 1
        {
            return Err(inputs.not_mecanum(format!(
                "two wheels share the position ({:.3}, {:.3}) in the chassis frame: give each wheel joint its own <origin xyz> in the URDF, or name the four wheels in `wheel_joints` in the robot TOML",
                w.x_m, w.y_m
            )));
        }
    }
    Ok(wheels)
}

/// One wheel: the origin of the joint's child link in the chassis frame, and its radius (the
/// robot TOML's `wheels.radius_m`, or the link's cylinder or sphere).
fn wheel_from_joint(
    joint: &urdf_rs::Joint,
    view: &ChassisView,
    inputs: &Inputs,
) -> Result<WheelGeometry, RobotError> {
    let link = view.links[joint.child.link.as_str()];
    let p = view.pose(&link.name) * Point3::origin();
    let radius = match inputs.params.wheels.radius_m {
        Some(r) => r,
        None => wheel_radius(link).ok_or_else(|| {
            inputs.not_mecanum(format!(
                "wheel link `{}` has no cylinder or sphere to give its radius (set `wheels.radius_m` in the robot TOML)",
                link.name
            ))
        })?,
    };
    if !(radius.is_finite() && radius > 0.0) {
        return Err(inputs.urdf_invalid(
            format!("wheel link `{}` radius", crate::util::excerpt(&link.name)),
            format!("must be a positive number, got {radius}"),
        ));
    }
    Ok(WheelGeometry {
        joint: joint.name.clone(),
        x_m: p.x,
        y_m: p.y,
        radius_m: radius,
    })
}

/// The sensor inlet in the chassis frame: a link of its own (the robot TOML's `sensor_link`),
/// or a mount on a link (its `[sensor_mount]`).
fn sensor_position(view: &ChassisView, inputs: &Inputs) -> Result<[f64; 2], RobotError> {
    let params = inputs.params;
    let (sensor_link, offset) = match &params.sensor_mount {
        Some(m) => (
            m.link.as_str(),
            Point3::new(m.xyz_m[0], m.xyz_m[1], m.xyz_m[2]),
        ),
        None => (params.sensor_link.as_str(), Point3::origin()),
    };
    if !view.links.contains_key(sensor_link) {
        let names = link_names(&view.links);
        return Err(inputs.not_mecanum(match &params.sensor_mount {
            Some(_) => format!(
                "no link named `{sensor_link}` for `[sensor_mount] link` in the robot TOML; write one of the URDF's links there, `link = \"LINK\"` (links: {names})"
            ),
            None => format!(
                "no link named `{sensor_link}` for the gas sensor (links: {names}); name the sensor's link with `sensor_link = \"LINK\"` in the robot TOML, or mount it on a link: `[sensor_mount]` with `link = \"base_link\"` and `xyz_m = [0.12, 0.0, 0.05]` (its offset in that link's frame, m)"
            ),
        }));
    }
    let s = view.pose(sensor_link) * offset;
    Ok([s.x, s.y])
}

/// Each wheel link's radius, by link name (a mesh wheel without `<inertial>` stands in as a
/// disc of it).
fn wheel_radius_by_link<'u>(
    wheel_joints: &[&'u urdf_rs::Joint],
    wheels: &[WheelGeometry; 4],
) -> BTreeMap<&'u str, f64> {
    wheel_joints
        .iter()
        .map(|j| {
            let w = wheels
                .iter()
                .find(|w| w.joint == j.name)
                .expect("a wheel per joint");
            (j.child.link.as_str(), w.radius_m)
        })
        .collect()
}

/// The footprint: the floor-plane convex hull of every `<collision>` shape, or of the chassis
/// `<inertial>` box when the URDF has none; it must have an area.
fn footprint_from_collisions(
    view: &ChassisView,
    wheel_radii: &BTreeMap<&str, f64>,
    inputs: &Inputs,
    notes: &mut Vec<String>,
) -> Result<Vec<[f64; 2]>, RobotError> {
    let mut pts = collision_points(view, wheel_radii, inputs, notes)?;
    if pts.is_empty() {
        pts = chassis_inertial_points(view, inputs, notes)?;
    }
    // The hull is taken in f32 (parry's): a shape that reaches beyond any robot's size (a size
    // in the wrong unit) is refused here, before it overflows there.
    if let Some(p) = pts
        .iter()
        .find(|p| !(p[0].abs() <= MAX_ROBOT_EXTENT_M && p[1].abs() <= MAX_ROBOT_EXTENT_M))
    {
        return Err(inputs.urdf_invalid(
            "<collision> shapes".into(),
            format!(
                "reach ({:e}, {:e}) m on the floor, more than {MAX_ROBOT_EXTENT_M} m from the chassis origin: a size or a position in the wrong unit?",
                p[0], p[1]
            ),
        ));
    }
    let footprint = convex_hull(pts);
    if footprint.len() < 3 {
        return Err(inputs.not_mecanum(
            "the collision shapes have no area on the floor (all on a line or a point, seen from above): give the chassis a <collision> box in the URDF, or state a mesh's box with `mesh_box.LINK = [x, y, z]` in the robot TOML".into(),
        ));
    }
    Ok(footprint)
}

/// Every link's `<collision>` shapes (finite origin, positive sizes) projected on the floor in
/// the chassis frame; a mesh stands in as a box ([`mesh_stand_in_box`]).
fn collision_points(
    view: &ChassisView,
    wheel_radii: &BTreeMap<&str, f64>,
    inputs: &Inputs,
    notes: &mut Vec<String>,
) -> Result<Vec<[f64; 2]>, RobotError> {
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for (&name, link) in &view.links {
        for (k, col) in link.collision.iter().enumerate() {
            if !finite_pose(&col.origin) {
                return Err(inputs.urdf_invalid(
                    format!(
                        "link `{}` <collision> {k} origin",
                        crate::util::excerpt(name)
                    ),
                    "must hold finite numbers".into(),
                ));
            }
            geometry_numbers_ok(&col.geometry).map_err(|p| {
                inputs.urdf_invalid(
                    format!("link `{}` <collision> {k}", crate::util::excerpt(name)),
                    p,
                )
            })?;
            let local = match primitive_points(&col.geometry) {
                Some(p) => p,
                None => box_points(mesh_stand_in_box(name, link, wheel_radii, inputs, notes)?),
            };
            let pose = view.pose(name) * pose_of(&col.origin);
            pts.extend(local.iter().map(|p| {
                let q = pose * p;
                [q.x, q.y]
            }));
        }
    }
    Ok(pts)
}

/// The box (full sizes x, y, z, m) that stands in for link `name`'s mesh collision: the robot
/// TOML's `mesh_box.NAME`, or else the box of the link's `<inertial>` or, for a wheel, a disc
/// of its radius (noted either way).
fn mesh_stand_in_box(
    name: &str,
    link: &urdf_rs::Link,
    wheel_radii: &BTreeMap<&str, f64>,
    inputs: &Inputs,
    notes: &mut Vec<String>,
) -> Result<[f64; 3], RobotError> {
    let size = match inputs.params.mesh_box.get(name) {
        Some(size) => {
            notes.push(format!(
                "link `{name}`: mesh replaced by the stated box {size:?} m"
            ));
            *size
        }
        None => match inertial_box(&link.inertial).or_else(|| {
            // A mesh wheel without inertia: a disc of its radius, as wide as it.
            wheel_radii.get(name).map(|r| [2.0 * r, *r, 2.0 * r])
        }) {
            Some(size) => {
                notes.push(format!(
                    "link `{name}`: mesh replaced by the box of its <inertial> (or wheel radius), {:.3} x {:.3} x {:.3} m",
                    size[0], size[1], size[2]
                ));
                size
            }
            None => {
                return Err(inputs.not_mecanum(format!(
                    "link `{name}` has a mesh collision and no usable <inertial>; state its box in the robot TOML as `mesh_box.{name} = [x, y, z]`"
                )));
            }
        },
    };
    if size.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(inputs.toml_invalid(
            format!("mesh_box.{name}"),
            format!("sizes must be positive numbers, got {size:?}"),
        ));
    }
    Ok(size)
}

/// With no `<collision>` shape at all: the corners of the chassis `<inertial>` box on the floor
/// (noted).
fn chassis_inertial_points(
    view: &ChassisView,
    inputs: &Inputs,
    notes: &mut Vec<String>,
) -> Result<Vec<[f64; 2]>, RobotError> {
    let chassis = view.chassis;
    let link = view.links[chassis];
    let size = inertial_box(&link.inertial).ok_or_else(|| {
        inputs.not_mecanum(format!(
            "no link has a <collision> shape, and the chassis `{chassis}` has no usable <inertial> to stand in for one: add a <collision> box to `{chassis}` in the URDF, or an <inertial> with its mass and inertia"
        ))
    })?;
    notes.push(format!(
        "no <collision> shapes: footprint from the chassis <inertial> box {:.3} x {:.3} m",
        size[0], size[1]
    ));
    let pose = view.pose(chassis) * pose_of(&link.inertial.origin);
    Ok(box_points(size)
        .iter()
        .map(|p| {
            let q = pose * p;
            [q.x, q.y]
        })
        .collect())
}

fn wheel_radius(link: &urdf_rs::Link) -> Option<f64> {
    let from = |g: &urdf_rs::Geometry| match g {
        urdf_rs::Geometry::Cylinder { radius, .. } | urdf_rs::Geometry::Sphere { radius } => {
            Some(*radius)
        }
        _ => None,
    };
    link.collision
        .iter()
        .find_map(|c| from(&c.geometry))
        .or_else(|| link.visual.iter().find_map(|v| from(&v.geometry)))
}

/// Sorts four wheels into FL, FR, RL, RR by their position about the wheels' centroid.
fn order_wheels(wheels: Vec<WheelGeometry>) -> Result<Vec<WheelGeometry>, String> {
    let cx = wheels.iter().map(|w| w.x_m).sum::<f64>() / 4.0;
    let cy = wheels.iter().map(|w| w.y_m).sum::<f64>() / 4.0;
    let mut slots: [Option<WheelGeometry>; 4] = Default::default();
    for w in wheels {
        let front = w.x_m > cx;
        let left = w.y_m > cy;
        let slot = match (front, left) {
            (true, true) => 0,
            (true, false) => 1,
            (false, true) => 2,
            (false, false) => 3,
        };
        if let Some(prev) = &slots[slot] {
            return Err(format!(
                "wheels `{}` and `{}` sit on the same corner; a Mecanum robot needs one wheel front-left, front-right, rear-left and rear-right",
                prev.joint, w.joint
            ));
        }
        slots[slot] = Some(w);
    }
    Ok(slots.into_iter().map(|w| w.expect("filled")).collect())
}

/// The links' names, sorted, for messages.
fn link_names(links: &std::collections::BTreeMap<&str, &urdf_rs::Link>) -> String {
    links.keys().copied().collect::<Vec<_>>().join(", ")
}

/// The names of the URDF's continuous and revolute joints, for messages.
fn turning_joint_names(urdf: &urdf_rs::Robot) -> String {
    let names: Vec<&str> = urdf
        .joints
        .iter()
        .filter(|j| {
            matches!(
                j.joint_type,
                urdf_rs::JointType::Continuous | urdf_rs::JointType::Revolute
            )
        })
        .map(|j| j.name.as_str())
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}
