//! End-to-end tests of `drive` and `calibrate` through the real binary, each in a fresh
//! temporary directory: good runs, determinism, and every kind of bad file giving exit code 2
//! with one message that names the file and the field.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).current_dir(root()).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts exit code 2, no panic, one `error:` line that mentions every needle.
fn assert_refused(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{err}"
    );
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn arena_text() -> String {
    std::fs::read_to_string(root().join("arenas/robot-open.toml")).unwrap()
}

fn drive_with_arena(text: &str) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "bad-arena.toml", text);
    run(&[
        "drive",
        "--arena",
        p.to_str().unwrap(),
        "--velocity",
        "0.1,0,0",
        "--duration",
        "1",
    ])
}

#[test]
fn drive_prints_commanded_and_achieved() {
    let o = run(&[
        "drive",
        "--arena",
        "arenas/robot-open.toml",
        "--robot",
        "robots/mecanum.urdf",
        "--velocity",
        "0,0.2,0",
        "--duration",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "commanded displacement",
        "achieved displacement",
        "heading drift",
        "mean slip",
    ] {
        assert!(out.contains(needle), "{out}");
    }
}

#[test]
fn drive_json_is_byte_identical_twice() {
    let args = [
        "drive",
        "--arena",
        "arenas/robot-obstacle.toml",
        "--velocity",
        "0.15,-0.05,0.1",
        "--duration",
        "3",
        "--json",
    ];
    let a = run(&args);
    let b = run(&args);
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout);
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert_eq!(v["mean_slip_mps"].as_array().unwrap().len(), 4);
}

#[test]
fn calibrate_reports_dead_band_and_speeds() {
    let o = run(&["calibrate", "--robot", "robots/mecanum.toml", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["deadband_pwm"], 31);
    let rows = v["speeds"].as_array().unwrap();
    assert_eq!(rows.len(), 15);
    let ratio = |dir: &str, speed: f64| {
        rows.iter()
            .find(|r| {
                r["direction"] == dir && (r["commanded_mps"].as_f64().unwrap() - speed).abs() < 1e-9
            })
            .unwrap()["ratio"]
            .as_f64()
            .unwrap()
    };
    assert!(ratio("forward", 0.2) > ratio("sideways", 0.2));
}

#[test]
fn arena_missing_field() {
    let o = drive_with_arena(&arena_text().replace("time_limit_s = 300.0", ""));
    assert_refused(&o, &["bad-arena.toml", "time_limit_s"]);
}

#[test]
fn arena_negative_size() {
    let o = drive_with_arena(&arena_text().replace("y_max_m = 0.675", "y_max_m = -0.9"));
    assert_refused(&o, &["bad-arena.toml", "field.y_max_m"]);
}

#[test]
fn arena_start_inside_obstacle() {
    let text = format!(
        "{}\n[[obstacle]]\nshape = \"box\"\nx_m = 1.5\ny_m = 0.0\nsize_x_m = 0.3\nsize_y_m = 0.3\n",
        arena_text()
    );
    assert_refused(
        &drive_with_arena(&text),
        &["bad-arena.toml", "start[0]", "obstacle[0]"],
    );
}

#[test]
fn arena_nan() {
    let o = drive_with_arena(&arena_text().replace("x_m = 1.5", "x_m = nan"));
    assert_refused(&o, &["bad-arena.toml", "start[0].x_m", "finite"]);
}

#[test]
fn arena_unknown_key() {
    let o = drive_with_arena(&arena_text().replace("[wind]", "[wind]\ngust_mps = 2.0"));
    assert_refused(&o, &["bad-arena.toml", "gust_mps"]);
}

#[test]
fn arena_not_toml() {
    assert_refused(&drive_with_arena("<robot/>"), &["bad-arena.toml"]);
}

#[test]
fn missing_arena_file() {
    let o = run(&[
        "drive",
        "--arena",
        "no/such.toml",
        "--velocity",
        "0,0,0",
        "--duration",
        "1",
    ]);
    assert_refused(&o, &["no/such.toml"]);
}

fn robot_copy(dir: &Path, urdf: &str) -> PathBuf {
    let toml = std::fs::read_to_string(root().join("robots/mecanum.toml")).unwrap();
    write(dir, "r.toml", &toml);
    write(dir, "r.urdf", urdf)
}

fn calibrate_robot(urdf_path: &Path) -> Output {
    run(&["calibrate", "--robot", urdf_path.to_str().unwrap()])
}

#[test]
fn urdf_with_three_wheels() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(root().join("robots/mecanum.urdf")).unwrap();
    let start = urdf.find("<joint name=\"wheel_rr_joint\"").unwrap();
    let end = start + urdf[start..].find("</joint>").unwrap() + "</joint>".len();
    let mut three = format!("{}{}", &urdf[..start], &urdf[end..]);
    let link = three.find("<link name=\"wheel_rr\">").unwrap();
    let link_end = link + three[link..].find("</link>").unwrap() + "</link>".len();
    three.replace_range(link..link_end, "");
    let p = robot_copy(dir.path(), &three);
    assert_refused(&calibrate_robot(&p), &["r.urdf", "found 3", "four"]);
}

#[test]
fn urdf_not_xml() {
    let dir = tempfile::tempdir().unwrap();
    let p = robot_copy(dir.path(), "wheels = 4\n");
    assert_refused(&calibrate_robot(&p), &["r.urdf", "not a valid URDF"]);
}

#[test]
fn urdf_without_a_chassis() {
    let dir = tempfile::tempdir().unwrap();
    let p = robot_copy(dir.path(), "<robot name=\"empty\"></robot>");
    assert_refused(&calibrate_robot(&p), &["r.urdf", "no chassis"]);
}

#[test]
fn robot_toml_missing_beside_urdf() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(root().join("robots/mecanum.urdf")).unwrap();
    let p = write(dir.path(), "alone.urdf", &urdf);
    assert_refused(&calibrate_robot(&p), &["alone.toml", "beside the URDF"]);
}

#[test]
fn robot_toml_bad_value() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(root().join("robots/mecanum.urdf")).unwrap();
    let toml = std::fs::read_to_string(root().join("robots/mecanum.toml"))
        .unwrap()
        .replace("mu_traction = 0.7", "mu_traction = -0.7");
    write(dir.path(), "mecanum.urdf", &urdf);
    let p = write(dir.path(), "r.toml", &toml);
    assert_refused(&calibrate_robot(&p), &["r.toml", "wheels.mu_traction"]);
}

#[test]
fn bad_velocity_flag() {
    let o = run(&[
        "drive",
        "--arena",
        "arenas/robot-open.toml",
        "--velocity",
        "0.1,0",
        "--duration",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("VX,VY,WZ"), "{}", stderr(&o));
    let o = run(&[
        "drive",
        "--arena",
        "arenas/robot-open.toml",
        "--velocity",
        "0,0,0",
        "--duration",
        "-1",
    ]);
    assert_refused(&o, &["--duration"]);
}

#[test]
fn robot_show_says_what_was_inferred_and_where_from_and_draws_it() {
    let tmp = tempfile::tempdir().unwrap();
    let svg = tmp.path().join("top.svg");
    let o = run(&["robot", "show", "--json", "--svg", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["chassis_link"]["value"], "base_link");
    assert!(v["mass_kg"]["source"].as_str().unwrap().starts_with("urdf"));
    assert!(
        v["sensor_m"]["source"]
            .as_str()
            .unwrap()
            .contains("gas_sensor")
    );
    assert_eq!(v["wheels"].as_array().unwrap().len(), 4);
    assert_eq!(v["wheels"][0]["position"], "FL");
    // FL is ahead and to the left
    assert!(v["wheels"][0]["xy_m"][0].as_f64().unwrap() > 0.0);
    assert!(v["wheels"][0]["xy_m"][1].as_f64().unwrap() > 0.0);
    let drawing = std::fs::read_to_string(&svg).unwrap();
    assert!(drawing.starts_with("<svg") && drawing.contains("gas sensor"));
    assert_eq!(
        drawing.matches("<rect").count(),
        4,
        "one rectangle per wheel"
    );
    // the drawing replaces a drawing, never the robot's own files
    let o = run(&["robot", "show", "--svg", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let toml = tmp.path().join("mine.toml");
    std::fs::copy(root().join("robots/mecanum.toml"), &toml).unwrap();
    let o = run(&["robot", "show", "--svg", toml.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("is not an SVG drawing"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(&toml).unwrap(),
        std::fs::read(root().join("robots/mecanum.toml")).unwrap()
    );
    // the table names each value's source
    let o = run(&["robot", "show"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("urdf: the root link") && text.contains("toml `wheels.roller_angle_rad`"),
        "{text}"
    );
    // a robot that cannot be loaded is refused with exit 2
    let o = run(&["robot", "show", "--robot", "robots/nonexistent.urdf"]);
    assert_eq!(o.status.code(), Some(2));
}

#[cfg(unix)]
#[test]
fn a_xacro_robot_is_expanded_with_xacro_on_the_path_and_refused_without_it() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let urdf = std::fs::read_to_string(root().join("robots/mecanum.urdf"))
        .unwrap()
        .replace(
            "<robot name=",
            "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=",
        );
    let source = write(tmp.path(), "my.urdf.xacro", &urdf);
    let toml = std::fs::read_to_string(root().join("robots/mecanum.toml")).unwrap();
    write(tmp.path(), "my.toml", &toml);
    // a stand-in for ROS's xacro: prints the file without its xacro namespace
    let bin_dir = tmp.path().join("bin");
    std::fs::create_dir(&bin_dir).unwrap();
    let fake = write(
        &bin_dir,
        "xacro",
        "#!/bin/sh\nsed 's/ xmlns:xacro=\"[^\"]*\"//' \"$1\"\n",
    );
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let with = format!("{}:/usr/bin:/bin", bin_dir.display());
    let o = bin()
        .args(["robot", "show", "--robot", source.to_str().unwrap()])
        .env("PATH", &with)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("is a xacro source: expanded with"), "{text}");
    assert!(text.contains("wheel FL"), "{text}");
    // without a xacro program: refused, with the command to run
    let o = bin()
        .args(["robot", "show", "--robot", source.to_str().unwrap()])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_refused(&o, &["a xacro source, not a URDF", "my.urdf.xacro >"]);
    // a xacro that fails (a `$(find PKG)` outside ROS): its message, and how to expand it
    std::fs::write(
        &fake,
        "#!/bin/sh\necho \"error: substitution args not supported: No module named 'ament_index_python'\" >&2\nexit 2\n",
    )
    .unwrap();
    let o = bin()
        .args(["robot", "show", "--robot", source.to_str().unwrap()])
        .env("PATH", &with)
        .output()
        .unwrap();
    assert_refused(
        &o,
        &[
            "my.urdf.xacro",
            "ament_index_python",
            "a ROS workspace",
            "my.urdf.xacro > ",
            "my.urdf to --robot",
        ],
    );
}
