//! What the loader inferred about a robot, with where each value came from (`cpt-arena robot
//! show`), and a top-view drawing of it.
use serde::Serialize;

use crate::robot::Robot;
use crate::trial::derived_displacement_scale;

/// One inferred value and where it came from (`urdf`, `toml` or `fallback`, with the detail).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sourced<T> {
    /// The value (SI units).
    pub value: T,
    /// Where it came from.
    pub source: String,
}

fn sourced<T>(value: T, source: impl Into<String>) -> Sourced<T> {
    Sourced {
        value,
        source: source.into(),
    }
}

/// One wheel as inferred.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InferredWheel {
    /// FL, FR, RL or RR.
    pub position: &'static str,
    /// The joint's name in the URDF.
    pub joint: String,
    /// The wheel centre in the chassis frame (x forward, y left), m.
    pub xy_m: [f64; 2],
    /// Wheel radius, m.
    pub radius_m: Sourced<f64>,
}

/// Everything the loader inferred ([`inferred`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inferred {
    /// The URDF's robot name.
    pub name: String,
    /// The URDF file.
    pub urdf: String,
    /// The robot TOML file.
    pub toml: String,
    /// The chassis link.
    pub chassis_link: Sourced<String>,
    /// Total mass, kg.
    pub mass_kg: Sourced<f64>,
    /// Yaw inertia about the centre of mass, kg m^2.
    pub inertia_kgm2: Sourced<f64>,
    /// Centre of mass in the chassis frame, m.
    pub com_m: Sourced<[f64; 2]>,
    /// Footprint: the convex hull of the collision shapes projected on the floor, m.
    pub footprint_m: Sourced<Vec<[f64; 2]>>,
    /// The wheels, FL, FR, RL, RR.
    pub wheels: Vec<InferredWheel>,
    /// How the wheels were ordered.
    pub wheel_order: String,
    /// Roller angle to the wheel axle, rad.
    pub roller_angle_rad: Sourced<f64>,
    /// The gas sensor's inlet in the chassis frame, m.
    pub sensor_m: Sourced<[f64; 2]>,
    /// Top speed straight ahead and in every direction, m/s.
    pub max_speed_mps: [f64; 2],
    /// The displacement scale the robot runs with, and the one derived from its speeds at the
    /// paper's 0.4 s control period.
    pub displacement_scale: [f64; 2],
    /// What the loader assumed (mesh replacements, fallbacks).
    pub notes: Vec<String>,
}

/// What the loader inferred about `robot`, with where each value came from.
pub fn inferred(robot: &Robot) -> Inferred {
    let g = &robot.geometry;
    let p = &robot.params;
    let from_toml = |key: &str| format!("toml `{key}`");
    let chassis = match &p.chassis_link {
        Some(_) => from_toml("chassis_link"),
        None => "urdf: the root link".into(),
    };
    let mass = match p.mass_kg {
        Some(_) => from_toml("mass_kg"),
        None => "urdf: the sum of the links' <inertial> masses".into(),
    };
    let inertia = match p.inertia_kgm2 {
        Some(_) => from_toml("inertia_kgm2"),
        None => "urdf: the links' <inertial> yaw inertias about the centre of mass".into(),
    };
    let radius = match p.wheels.radius_m {
        Some(_) => from_toml("wheels.radius_m"),
        None => "urdf: the wheel link's cylinder or sphere".into(),
    };
    let footprint = if p.mesh_box.is_empty() {
        "urdf: every <collision> shape".to_string()
    } else {
        format!(
            "urdf <collision> shapes, with toml `mesh_box` for {}",
            p.mesh_box.keys().cloned().collect::<Vec<_>>().join(", ")
        )
    };
    let sensor = match &p.sensor_mount {
        Some(m) => format!("toml `[sensor_mount]` on link `{}`", m.link),
        None => format!("urdf: the origin of link `{}`", p.sensor_link),
    };
    const POSITIONS: [&str; 4] = ["FL", "FR", "RL", "RR"];
    Inferred {
        name: g.name.clone(),
        urdf: robot.urdf_path.display().to_string(),
        toml: robot.params_path.display().to_string(),
        chassis_link: sourced(g.chassis_link.clone(), chassis),
        mass_kg: sourced(g.mass_kg, mass),
        inertia_kgm2: sourced(g.inertia_kgm2, inertia),
        com_m: sourced(g.com_m, "urdf: the links' <inertial> origins"),
        footprint_m: sourced(g.footprint_m.clone(), footprint),
        wheels: g
            .wheels
            .iter()
            .zip(POSITIONS)
            .map(|(w, position)| InferredWheel {
                position,
                joint: w.joint.clone(),
                xy_m: [w.x_m, w.y_m],
                radius_m: sourced(w.radius_m, radius.clone()),
            })
            .collect(),
        wheel_order: match &p.wheel_joints {
            Some(_) => from_toml("wheel_joints"),
            None => "urdf: the four continuous joints, sorted by position".into(),
        },
        roller_angle_rad: sourced(
            p.wheels.roller_angle_rad,
            from_toml("wheels.roller_angle_rad"),
        ),
        sensor_m: sourced(g.sensor_m, sensor),
        max_speed_mps: [
            robot.max_forward_speed_mps(),
            robot.max_omnidirectional_speed_mps(),
        ],
        displacement_scale: [p.displacement_scale, derived_displacement_scale(robot, 0.4)],
        notes: g.notes.clone(),
    }
}

/// A top view of `robot` (SVG, chassis frame, x forward to the right, y left upward): the
/// footprint, the wheels with their rollers' direction on the floor, the sensor and the centre
/// of mass.
pub fn top_view_svg(robot: &Robot) -> String {
    let g = &robot.geometry;
    let mut pts: Vec<[f64; 2]> = g.footprint_m.clone();
    pts.extend(g.wheels.iter().map(|w| [w.x_m, w.y_m]));
    pts.push(g.sensor_m);
    let r = g.wheels.iter().map(|w| w.radius_m).fold(0.0, f64::max);
    let ext = pts
        .iter()
        .flat_map(|p| [p[0].abs(), p[1].abs()])
        .fold(0.0, f64::max)
        + r
        + 0.02;
    let (size, margin) = (480.0, 40.0);
    let k = (size - 2.0 * margin) / (2.0 * ext);
    let tx = |x: f64| size / 2.0 + k * x;
    let ty = |y: f64| size / 2.0 - k * y;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{size}\" height=\"{}\" viewBox=\"0 0 {size} {}\" font-family=\"sans-serif\" font-size=\"11\">\n",
        size + 40.0,
        size + 40.0
    );
    s.push_str(&format!(
            "<text x=\"8\" y=\"16\" font-size=\"13\">{}: top view, chassis frame (x forward, y left), {:.0} mm grid</text>\n",
            super::svg::escape(&g.name),
            50.0
        ));
    // a 50 mm grid
    let step = 0.05;
    let n = (ext / step).ceil() as i64;
    for i in -n..=n {
        let v = i as f64 * step;
        s.push_str(&format!(
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/><line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/>\n",
                tx(v), ty(-ext), tx(v), ty(ext), tx(-ext), ty(v), tx(ext), ty(v)
            ));
    }
    let poly: Vec<String> = g
        .footprint_m
        .iter()
        .map(|p| format!("{:.1},{:.1}", tx(p[0]), ty(p[1])))
        .collect();
    s.push_str(&format!(
        "<polygon points=\"{}\" fill=\"#cde\" stroke=\"#468\" stroke-width=\"1.5\"/>\n",
        poly.join(" ")
    ));
    let a = robot.params.wheels.roller_angle_rad;
    for (w, name) in g.wheels.iter().zip(["FL", "FR", "RL", "RR"]) {
        let (cx, cy) = (tx(w.x_m), ty(w.y_m));
        let (hw, hl) = (0.015 * k, w.radius_m * k);
        s.push_str(&format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#555\"/>\n",
            cx - hl,
            cy - hw,
            2.0 * hl,
            2.0 * hw
        ));
        // the roller axis on the floor: FL and RR one diagonal, FR and RL the other (an X
        // configuration seen from above)
        let sign = if name == "FL" || name == "RR" {
            1.0
        } else {
            -1.0
        };
        // at `a` from the axle (the y axis), across the wheel's width
        let half = hw / a.cos().abs().max(0.3);
        let (dx, dy) = (a.sin() * half, sign * a.cos() * half);
        s.push_str(&format!(
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#fc3\" stroke-width=\"2\"/>\n<text x=\"{:.1}\" y=\"{:.1}\">{name} {}</text>\n",
                cx - dx, cy + dy, cx + dx, cy - dy,
                cx - hl, cy - hw - 4.0,
                super::svg::escape(&w.joint)
            ));
    }
    let (sx, sy) = (tx(g.sensor_m[0]), ty(g.sensor_m[1]));
    s.push_str(&format!(
            "<circle cx=\"{sx:.1}\" cy=\"{sy:.1}\" r=\"5\" fill=\"#1a9850\"/><text x=\"{:.1}\" y=\"{:.1}\">gas sensor</text>\n",
            sx + 8.0,
            sy + 4.0
        ));
    let (mx, my) = (tx(g.com_m[0]), ty(g.com_m[1]));
    s.push_str(&format!(
            "<path d=\"M{:.1} {my:.1}h12M{mx:.1} {:.1}v12\" stroke=\"#d73027\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\">centre of mass</text>\n",
            mx - 6.0,
            my - 6.0,
            mx + 8.0,
            my + 16.0
        ));
    s.push_str(&format!(
            "<text x=\"8\" y=\"{:.0}\">footprint (blue), wheels (grey), rollers' direction (yellow)</text>\n<text x=\"8\" y=\"{:.0}\">mass {:.3} kg, sensor (green), centre of mass (red)</text>\n</svg>\n",
            size + 14.0,
            size + 30.0,
            g.mass_kg
        ));
    s
}
