use super::*;

const ARENAS: [&str; 4] = [
    "robot-open",
    "robot-obstacle",
    "tunnel-open",
    "tunnel-obstacle",
];

fn arena_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("arenas")
        .join(format!("{name}.toml"))
}

fn robot_open_text() -> String {
    std::fs::read_to_string(arena_path("robot-open")).unwrap()
}

fn error_of(text: &str) -> String {
    Arena::from_toml_str(text, "bad.toml")
        .expect_err("this arena must be refused")
        .to_string()
}

#[test]
fn shipped_arenas_load() {
    for name in ARENAS {
        let a = Arena::load(arena_path(name)).unwrap();
        assert_eq!(a.name, name);
    }
    let robot = Arena::load(arena_path("robot-open")).unwrap();
    assert!((robot.field.width_m() - 1.80).abs() < 1e-12);
    assert!((robot.field.height_m() - 1.35).abs() < 1e-12);
    assert!(
        (robot.distance_to_source(robot.starts[0].x_m, robot.starts[0].y_m) - 1.5).abs() < 1e-12
    );
    let tunnel = Arena::load(arena_path("tunnel-obstacle")).unwrap();
    assert_eq!(tunnel.field.boundary, Boundary::Walls);
    assert_eq!(tunnel.starts.len(), 3);
    assert_eq!(tunnel.obstacles.len(), 1);
}

#[test]
fn toml_round_trip() {
    for name in ARENAS {
        let a = Arena::load(arena_path(name)).unwrap();
        let b = Arena::from_toml_str(&a.to_toml_string(), "round-trip").unwrap();
        assert_eq!(Arena { origin: None, ..a }, Arena { origin: None, ..b });
    }
}

#[test]
fn valve_schedule_is_open_200ms_every_second() {
    let a = Arena::load(arena_path("robot-open")).unwrap();
    let open: usize = (0..10_000)
        .filter(|i| a.emission.is_open(*i as f64 * 0.001))
        .count();
    assert_eq!(open, 2000);
    assert!(a.emission.is_open(3.1));
    assert!(!a.emission.is_open(3.25));
}

#[test]
fn unknown_key_is_named() {
    let text = robot_open_text().replace("success_radius_m", "sucess_radius_m");
    let msg = error_of(&text);
    assert!(msg.contains("bad.toml"), "{msg}");
    assert!(msg.contains("sucess_radius_m"), "{msg}");
}

#[test]
fn missing_field_is_named() {
    let text = robot_open_text().replace("time_limit_s = 300.0", "");
    let msg = error_of(&text);
    assert!(msg.contains("time_limit_s"), "{msg}");
}

#[test]
fn nan_is_refused() {
    let text = robot_open_text().replace("speed_mps = 0.85", "speed_mps = nan");
    let msg = error_of(&text);
    assert!(
        msg.contains("wind.speed_mps") && msg.contains("finite"),
        "{msg}"
    );
}

#[test]
fn negative_size_is_refused() {
    let text = robot_open_text().replace("x_max_m = 1.65", "x_max_m = -1.65");
    let msg = error_of(&text);
    assert!(msg.contains("field.x_max_m"), "{msg}");
}

#[test]
fn start_inside_obstacle_is_refused() {
    let text = format!(
        "{}\n[[obstacle]]\nshape = \"circle\"\nx_m = 1.5\ny_m = 0.0\nradius_m = 0.1\n",
        robot_open_text()
    );
    let msg = error_of(&text);
    assert!(
        msg.contains("start[0]") && msg.contains("obstacle[0]"),
        "{msg}"
    );
}

#[test]
fn negative_obstacle_radius_is_refused() {
    let text = format!(
        "{}\n[[obstacle]]\nshape = \"circle\"\nx_m = 1.0\ny_m = 0.0\nradius_m = -0.1\n",
        robot_open_text()
    );
    let msg = error_of(&text);
    assert!(msg.contains("obstacle[0].radius_m"), "{msg}");
}

#[test]
fn step_not_a_multiple_is_refused() {
    let text = robot_open_text().replace("sensor_s = 0.1 ", "sensor_s = 0.1033 ");
    let msg = error_of(&text);
    assert!(
        msg.contains("steps.sensor_s") && msg.contains("multiple"),
        "{msg}"
    );
}

#[test]
fn box_signed_distance() {
    let b = Obstacle::Box {
        x_m: 1.0,
        y_m: 0.0,
        size_x_m: 0.2,
        size_y_m: 0.4,
        angle_rad: std::f64::consts::FRAC_PI_2,
    };
    // Rotated 90 degrees: 0.4 m along world x, 0.2 m along world y.
    assert!((b.signed_distance(1.3, 0.0) - 0.1).abs() < 1e-12);
    assert!((b.signed_distance(1.0, 0.2) - 0.1).abs() < 1e-12);
    assert!(b.contains(1.15, 0.05));
    assert!(!b.contains(1.0, 0.15));
}

#[test]
fn rotation_turns_everything_together() {
    let a = Arena::load(arena_path("robot-obstacle")).unwrap();
    let r = a.rotated_about_source(std::f64::consts::FRAC_PI_2);
    r.validate().unwrap();
    assert!((r.field.width_m() - a.field.height_m()).abs() < 1e-9);
    assert!((r.starts[0].x_m - 0.0).abs() < 1e-9 && (r.starts[0].y_m - 1.5).abs() < 1e-9);
    let (dx, dy) = r.wind.downwind();
    assert!(dx.abs() < 1e-12 && (dy - 1.0).abs() < 1e-12);
    let (ox, oy) = r.obstacles[0].centre();
    assert!(ox.abs() < 1e-9 && (oy - 0.75).abs() < 1e-9);
}
