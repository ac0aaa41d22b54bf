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
pub fn geometry_from_urdf(
    text: &str,
    path: &Path,
    params: &RobotParams,
    params_path: &Path,
) -> Result<RobotGeometry, RobotError> {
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
    let urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf {
        path: path.to_path_buf(),
        message: crate::util::shorten_lines(&e.to_string()),
    })?;
    let invalid = |element: String, problem: String| RobotError::UrdfInvalid {
        path: path.to_path_buf(),
        element,
        problem,
    };
    let not_mecanum = |missing: String| RobotError::NotMecanum {
        path: path.to_path_buf(),
        missing,
    };

    if urdf.links.is_empty() {
        return Err(not_mecanum("the URDF has no <link>: no chassis".into()));
    }
    let mut links = BTreeMap::new();
    for link in &urdf.links {
        if links.insert(link.name.as_str(), link).is_some() {
            return Err(invalid(
                format!("link `{}`", crate::util::excerpt(&link.name)),
                "is defined twice".into(),
            ));
        }
    }
    // The joint tree, in any order.
    let mut parent_joint: BTreeMap<&str, &urdf_rs::Joint> = BTreeMap::new();
    for joint in &urdf.joints {
        for end in [&joint.parent.link, &joint.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(invalid(
                    format!("joint `{}`", crate::util::excerpt(&joint.name)),
                    format!("refers to link `{end}`, which the URDF does not define"),
                ));
            }
        }
        if !finite_pose(&joint.origin) {
            return Err(invalid(
                format!("joint `{}` origin", crate::util::excerpt(&joint.name)),
                "must hold finite numbers".into(),
            ));
        }
        if parent_joint
            .insert(joint.child.link.as_str(), joint)
            .is_some()
        {
            return Err(invalid(
                format!("link `{}`", joint.child.link),
                "is the child of two joints".into(),
            ));
        }
    }
    let roots: Vec<&str> = links
        .keys()
        .copied()
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    let root = match roots.as_slice() {
        [one] => *one,
        [] => {
            return Err(not_mecanum(
                "the joints form a loop (every link is some joint's child): no root link to serve as the chassis; in the URDF, make the chassis link no joint's <child>".into(),
            ));
        }
        many => {
            return Err(not_mecanum(format!(
                "the links form {} separate trees (roots {}): no single chassis; in the URDF, join each extra root to the chassis with a fixed joint (<joint type=\"fixed\"> with <parent link=\"CHASSIS\"/> and <child link=\"ROOT\"/>)",
                many.len(),
                many.join(", ")
            )));
        }
    };
    let chassis = match &params.chassis_link {
        Some(name) => {
            if !links.contains_key(name.as_str()) {
                return Err(RobotError::Invalid {
                    path: params_path.to_path_buf(),
                    field: "chassis_link".into(),
                    problem: format!(
                        "{} has no link `{name}`; write one of its links (the root is `{root}`): {}",
                        path.display(),
                        link_names(&links)
                    ),
                });
            }
            name.as_str()
        }
        None => root,
    };

    // Pose of every link relative to the root (zero joint positions).
    let mut to_root: BTreeMap<&str, Isometry3<f64>> = BTreeMap::new();
    for &name in links.keys() {
        let mut chain = Vec::new();
        let mut cur = name;
        while let Some(j) = parent_joint.get(cur) {
            chain.push(*j);
            cur = j.parent.link.as_str();
            if chain.len() > links.len() {
                return Err(not_mecanum("the joints form a loop".into()));
            }
        }
        let mut pose = Isometry3::identity();
        for j in chain.iter().rev() {
            pose *= pose_of(&j.origin);
        }
        to_root.insert(name, pose);
    }
    let root_to_chassis = to_root[chassis].inverse();
    let in_chassis = |link: &str| root_to_chassis * to_root[link];

    // Structure before parameters: the wheel joints first, so the first message is the real
    // blocker, then the masses and inertias.
    // Wheels: the continuous joints (or the ones the TOML names).
    let continuous: Vec<&urdf_rs::Joint> = urdf
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Continuous)
        .collect();
    let wheel_joints: Vec<&urdf_rs::Joint> = match &params.wheel_joints {
        Some(names) => {
            if names.len() != 4 {
                return Err(RobotError::Invalid {
                    path: params_path.to_path_buf(),
                    field: "wheel_joints".into(),
                    problem: format!(
                        "names {} joints; a Mecanum robot has four (FL, FR, RL, RR)",
                        names.len()
                    ),
                });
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
                        return Err(RobotError::Invalid {
                            path: params_path.to_path_buf(),
                            field: "wheel_joints".into(),
                            problem: format!(
                                "joint `{n}` of {} is of type {:?}: a wheel turns (continuous or revolute)",
                                path.display(),
                                j.joint_type
                            ),
                        });
                    }
                    Some(j) => out.push(j),
                    None => {
                        return Err(RobotError::Invalid {
                            path: params_path.to_path_buf(),
                            field: "wheel_joints".into(),
                            problem: format!(
                                "{} has no joint `{n}`; its turning joints are: {}",
                                path.display(),
                                turning_joint_names(&urdf)
                            ),
                        });
                    }
                }
            }
            out
        }
        None => {
            if continuous.len() != 4 {
                let names: Vec<&str> = continuous.iter().map(|j| j.name.as_str()).collect();
                return Err(not_mecanum(format!(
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
            continuous
        }
    };
    // Mass, centre of mass and yaw inertia of the whole robot.
    let mut mass = 0.0;
    let mut moment = Vector3::zeros();
    let mut parts: Vec<(f64, Point3<f64>, Matrix3<f64>)> = Vec::new();
    for (&name, link) in &links {
        let inertial = &link.inertial;
        let m = inertial.mass.value;
        let i = &inertial.inertia;
        let numbers = [m, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
        if numbers.iter().any(|v| !v.is_finite()) || !finite_pose(&inertial.origin) {
            return Err(invalid(
                format!("link `{}` <inertial>", crate::util::excerpt(name)),
                "must hold finite numbers".into(),
            ));
        }
        if m < 0.0 {
            return Err(invalid(
                format!("link `{}` <mass>", crate::util::excerpt(name)),
                format!("must not be negative, got {m}"),
            ));
        }
        if m == 0.0 {
            continue;
        }
        let pose = in_chassis(name) * pose_of(&inertial.origin);
        let c = pose * Point3::origin();
        let local = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let r = pose.rotation.to_rotation_matrix();
        let rotated = r.matrix() * local * r.matrix().transpose();
        mass += m;
        moment += m * c.coords;
        parts.push((m, c, rotated));
    }
    let mut notes = Vec::new();
    let (mass_kg, com) = if let Some(m) = params.mass_kg {
        if !(m.is_finite() && m > 0.0 && m <= MAX_ROBOT_MASS_KG) {
            return Err(RobotError::Invalid {
                path: params_path.to_path_buf(),
                field: "mass_kg".into(),
                problem: format!(
                    "must be a positive number of at most {MAX_ROBOT_MASS_KG} kg, got {m}"
                ),
            });
        }
        notes.push(format!("mass {m} kg from the robot TOML (URDF: {mass} kg)"));
        let com = if mass > 0.0 {
            moment / mass
        } else {
            Vector3::zeros()
        };
        (m, com)
    } else if mass > 0.0 {
        (mass, moment / mass)
    } else {
        return Err(not_mecanum(
            "no link has an <inertial> mass (or set `mass_kg` and `inertia_kgm2` in the robot TOML)"
                .into(),
        ));
    };
    let inertia_kgm2 = if let Some(iz) = params.inertia_kgm2 {
        if !(iz.is_finite() && iz > 0.0 && iz <= MAX_ROBOT_MASS_KG) {
            return Err(RobotError::Invalid {
                path: params_path.to_path_buf(),
                field: "inertia_kgm2".into(),
                problem: format!(
                    "must be a positive number of at most {MAX_ROBOT_MASS_KG} kg m^2, got {iz}"
                ),
            });
        }
        iz
    } else {
        let iz: f64 = parts
            .iter()
            .map(|(m, c, i)| i[(2, 2)] + m * ((c.x - com.x).powi(2) + (c.y - com.y).powi(2)))
            .sum();
        if iz.is_nan() || iz <= 0.0 {
            return Err(not_mecanum(
                "the links' <inertia> give no yaw inertia (or set `inertia_kgm2` in the robot TOML)"
                    .into(),
            ));
        }
        iz
    };

    let mut wheels = Vec::new();
    for j in &wheel_joints {
        let link = links[j.child.link.as_str()];
        let p = in_chassis(&link.name) * Point3::origin();
        let radius = match params.wheels.radius_m {
            Some(r) => r,
            None => wheel_radius(link).ok_or_else(|| {
                not_mecanum(format!(
                    "wheel link `{}` has no cylinder or sphere to give its radius (set `wheels.radius_m` in the robot TOML)",
                    link.name
                ))
            })?,
        };
        if !(radius.is_finite() && radius > 0.0) {
            return Err(invalid(
                format!("wheel link `{}` radius", crate::util::excerpt(&link.name)),
                format!("must be a positive number, got {radius}"),
            ));
        }
        wheels.push(WheelGeometry {
            joint: j.name.clone(),
            x_m: p.x,
            y_m: p.y,
            radius_m: radius,
        });
    }
    let wheels = if params.wheel_joints.is_some() {
        wheels
    } else {
        order_wheels(wheels).map_err(not_mecanum)?
    };
    let wheels: [WheelGeometry; 4] = wheels.try_into().expect("four wheels");
    for w in &wheels {
        if wheels
            .iter()
            .filter(|o| (o.x_m - w.x_m).abs() < 1e-6 && (o.y_m - w.y_m).abs() < 1e-6)
            .count()
            > 1
        {
            return Err(not_mecanum(format!(
                "two wheels share the position ({:.3}, {:.3}) in the chassis frame: give each wheel joint its own <origin xyz> in the URDF, or name the four wheels in `wheel_joints` in the robot TOML",
                w.x_m, w.y_m
            )));
        }
    }

    // The sensor: a link of its own, or a mount on a link (the TOML's `[sensor_mount]`).
    let (sensor_link, offset) = match &params.sensor_mount {
        Some(m) => (
            m.link.as_str(),
            Point3::new(m.xyz_m[0], m.xyz_m[1], m.xyz_m[2]),
        ),
        None => (params.sensor_link.as_str(), Point3::origin()),
    };
    if !links.contains_key(sensor_link) {
        let names = links.keys().copied().collect::<Vec<_>>().join(", ");
        return Err(not_mecanum(match &params.sensor_mount {
            Some(_) => format!(
                "no link named `{sensor_link}` for `[sensor_mount] link` in the robot TOML; write one of the URDF's links there, `link = \"LINK\"` (links: {names})"
            ),
            None => format!(
                "no link named `{sensor_link}` for the gas sensor (links: {names}); name the sensor's link with `sensor_link = \"LINK\"` in the robot TOML, or mount it on a link: `[sensor_mount]` with `link = \"base_link\"` and `xyz_m = [0.12, 0.0, 0.05]` (its offset in that link's frame, m)"
            ),
        }));
    }
    let s = in_chassis(sensor_link) * offset;

    // Footprint: every collision shape, projected on the floor.
    let wheel_radius_of: BTreeMap<&str, f64> = wheel_joints
        .iter()
        .map(|j| {
            let w = wheels
                .iter()
                .find(|w| w.joint == j.name)
                .expect("a wheel per joint");
            (j.child.link.as_str(), w.radius_m)
        })
        .collect();
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for (&name, link) in &links {
        for (k, col) in link.collision.iter().enumerate() {
            if !finite_pose(&col.origin) {
                return Err(invalid(
                    format!(
                        "link `{}` <collision> {k} origin",
                        crate::util::excerpt(name)
                    ),
                    "must hold finite numbers".into(),
                ));
            }
            geometry_numbers_ok(&col.geometry).map_err(|p| {
                invalid(
                    format!("link `{}` <collision> {k}", crate::util::excerpt(name)),
                    p,
                )
            })?;
            let local = match primitive_points(&col.geometry) {
                Some(p) => p,
                None => {
                    let size = match params.mesh_box.get(name) {
                        Some(size) => {
                            notes.push(format!(
                                "link `{name}`: mesh replaced by the stated box {size:?} m"
                            ));
                            *size
                        }
                        None => match inertial_box(&link.inertial).or_else(|| {
                            // A mesh wheel without inertia: a disc of its radius, as wide as it.
                            wheel_radius_of.get(name).map(|r| [2.0 * r, *r, 2.0 * r])
                        }) {
                            Some(size) => {
                                notes.push(format!(
                                    "link `{name}`: mesh replaced by the box of its <inertial> (or wheel radius), {:.3} x {:.3} x {:.3} m",
                                    size[0], size[1], size[2]
                                ));
                                size
                            }
                            None => {
                                return Err(not_mecanum(format!(
                                    "link `{name}` has a mesh collision and no usable <inertial>; state its box in the robot TOML as `mesh_box.{name} = [x, y, z]`"
                                )));
                            }
                        },
                    };
                    if size.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                        return Err(RobotError::Invalid {
                            path: params_path.to_path_buf(),
                            field: format!("mesh_box.{name}"),
                            problem: format!("sizes must be positive numbers, got {size:?}"),
                        });
                    }
                    box_points(size)
                }
            };
            let pose = in_chassis(name) * pose_of(&col.origin);
            pts.extend(local.iter().map(|p| {
                let q = pose * p;
                [q.x, q.y]
            }));
        }
    }
    if pts.is_empty() {
        // No collision shape at all: fall back to the chassis inertial box.
        let link = links[chassis];
        let size = inertial_box(&link.inertial).ok_or_else(|| {
            not_mecanum(format!(
                "no link has a <collision> shape, and the chassis `{chassis}` has no usable <inertial> to stand in for one: add a <collision> box to `{chassis}` in the URDF, or an <inertial> with its mass and inertia"
            ))
        })?;
        notes.push(format!(
            "no <collision> shapes: footprint from the chassis <inertial> box {:.3} x {:.3} m",
            size[0], size[1]
        ));
        let pose = in_chassis(chassis) * pose_of(&link.inertial.origin);
        pts.extend(box_points(size).iter().map(|p| {
            let q = pose * p;
            [q.x, q.y]
        }));
    }
    let footprint = convex_hull(pts);
    if footprint.len() < 3 {
        return Err(not_mecanum(
            "the collision shapes have no area on the floor (all on a line or a point, seen from above): give the chassis a <collision> box in the URDF, or state a mesh's box with `mesh_box.LINK = [x, y, z]` in the robot TOML".into(),
        ));
    }

    Ok(RobotGeometry {
        name: urdf.name.clone(),
        chassis_link: chassis.to_string(),
        mass_kg,
        inertia_kgm2,
        com_m: [com.x, com.y],
        footprint_m: footprint,
        wheels,
        sensor_m: [s.x, s.y],
        notes,
    })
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
