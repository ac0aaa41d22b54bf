//! End-to-end runs of `cpt-arena plume` through the real binary.
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_cpt-arena");
const FILES: [&str; 9] = [
    "mean_map.csv",
    "mean_map.svg",
    "detection_rate.csv",
    "detection_rate.svg",
    "probe.csv",
    "snapshot.svg",
    "probes.csv",
    "probes.json",
    "widths.csv",
];

fn arena(name: &str) -> String {
    format!("{}/arenas/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn plume(args: &[&str], out: &Path) -> Output {
    Command::new(BIN)
        .arg("plume")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn writes_every_output_and_the_same_seed_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    let args = [
        "--arena",
        &arena("tunnel-obstacle"),
        "--duration",
        "5",
        "--probe",
        "0.1,0",
        "--probe",
        "0.45,-0.05",
        "--grid",
        "11",
    ];
    for out in [&a, &b] {
        let o = plume(&args, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in FILES {
        let x = std::fs::read(a.join(f)).unwrap();
        assert!(!x.is_empty(), "{f} is empty");
        assert_eq!(
            x,
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between runs"
        );
    }
    let mut other = args.to_vec();
    other.extend(["--seed", "2"]);
    assert!(plume(&other, &c).status.success());
    assert_ne!(
        std::fs::read(a.join("probe.csv")).unwrap(),
        std::fs::read(c.join("probe.csv")).unwrap()
    );

    let probe = std::fs::read_to_string(a.join("probe.csv")).unwrap();
    let mut lines = probe.lines();
    assert_eq!(lines.next(), Some("time_s,probe,x_m,y_m,ppm,volts"));
    // 5 s at 10 Hz, two probes.
    assert_eq!(lines.count(), 2 * 50);
    let mean = std::fs::read_to_string(a.join("mean_map.csv")).unwrap();
    assert!(mean.starts_with("x_m,y_m,mean_volts,mean_ppm\n"));
    assert_eq!(mean.lines().count(), 1 + 11 * 4);
    let det = std::fs::read_to_string(a.join("detection_rate.csv")).unwrap();
    assert!(det.starts_with("x_m,y_m,edges,pulses,rate\n"));
    for f in ["mean_map.svg", "detection_rate.svg", "snapshot.svg"] {
        let s = std::fs::read_to_string(a.join(f)).unwrap();
        assert!(
            s.starts_with("<svg") && s.trim_end().ends_with("</svg>"),
            "{f}"
        );
    }
}

fn assert_refused(args: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let o = plume(args, &dir.path().join("out"));
    assert_eq!(o.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one message: {err}");
    assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
}

#[test]
fn bad_input_gives_one_error_and_exit_code_2() {
    let a = arena("robot-open");
    assert_refused(
        &["--arena", &a, "--duration", "5", "--probe", "3.0,0"],
        "outside the field",
    );
    assert_refused(&["--arena", &a, "--duration", "-1"], "--duration");
    assert_refused(
        &["--arena", &a, "--duration", "5", "--probe", "x"],
        "--probe",
    );
    let dir = tempfile::tempdir().unwrap();
    let sensor = dir.path().join("sensor.toml");
    std::fs::write(&sensor, "tau_rise_s = 0.0\n").unwrap();
    assert_refused(
        &[
            "--arena",
            &a,
            "--duration",
            "5",
            "--sensor",
            sensor.to_str().unwrap(),
        ],
        "tau_rise_s",
    );
    let bad = dir.path().join("bad.toml");
    // robot-open writes out its [plume] table: make its diffusivity negative.
    let text = std::fs::read_to_string(&a).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("diffusivity_m2ps"))
        .unwrap();
    let text = text.replace(line, "diffusivity_m2ps = -1.0");
    std::fs::write(&bad, text).unwrap();
    assert_refused(
        &["--arena", bad.to_str().unwrap(), "--duration", "5"],
        "plume.diffusivity_m2ps",
    );
}

#[test]
fn probes_csv_gives_each_probe_its_plume_statistics_and_widths_csv_the_width_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = plume(
        &[
            "--arena",
            &arena("robot-open"),
            "--duration",
            "30",
            "--probe",
            "0.75,0",
            "--probe",
            "1.5,0.6",
        ],
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "probe,x_m,y_m,intermittency,hits_per_s,puff_fraction,peak_cv,mean_ppm,p95_ppm,samples,periods"
    );
    let field = |line: &str, k: usize| -> f64 { line.split(',').nth(k).unwrap().parse().unwrap() };
    let (near, far) = (lines.next().unwrap(), lines.next().unwrap());
    // On the axis the odour comes and goes; 0.6 m off it, next to nothing arrives.
    assert!(field(near, 3) > 0.05 && field(near, 3) < 1.0, "{near}");
    assert!(field(far, 3) < field(near, 3), "{far} vs {near}");
    assert_eq!(field(near, 9), 300.0, "30 s at 10 Hz");
    let widths = std::fs::read_to_string(out.join("widths.csv")).unwrap();
    assert!(widths.starts_with(
        "distance_m,instantaneous_half_width_m,mean_half_width_m,centre_scatter_m,snapshots\n0.25,"
    ));
    // The time-averaged plume is wider than the instantaneous one.
    let last = widths.lines().last().unwrap();
    assert!(field(last, 2) > field(last, 1), "{last}");
}

#[test]
fn the_intermittency_map_is_zero_upwind_and_highest_on_the_axis_and_plume_svg_has_three_panels() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = ["--arena", &arena("robot-open"), "--duration", "40"];
    for out in [&a, &b] {
        let o = plume(&args, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for f in ["intermittency_map.csv", "plume.svg"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between runs"
        );
    }
    let csv = std::fs::read_to_string(a.join("intermittency_map.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("x_m,y_m,intermittency"));
    let cells: Vec<[f64; 3]> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    // robot-open: 24 x 18 cells, the source at the origin, the wind along +x.
    assert_eq!(cells.len(), 24 * 18);
    assert!(cells.iter().all(|c| (0.0..=1.0).contains(&c[2])));
    let max_where = |keep: &dyn Fn(&[f64; 3]) -> bool| {
        cells
            .iter()
            .filter(|c| keep(c))
            .map(|c| c[2])
            .fold(0.0, f64::max)
    };
    let upwind = max_where(&|c| c[0] < -0.05);
    let axis = max_where(&|c| c[0] > 0.5 && c[1].abs() < 0.1);
    let off_axis = max_where(&|c| c[0] > 0.5 && c[1].abs() > 0.4);
    assert!(upwind < 0.01, "upwind of the source: {upwind}");
    assert!(axis > 0.3, "on the axis downwind: {axis}");
    assert!(
        off_axis < axis / 3.0,
        "off the axis {off_axis}, on it {axis}"
    );
    assert_eq!(
        axis,
        max_where(&|_| true),
        "the highest cell is near the axis"
    );

    let svg = std::fs::read_to_string(a.join("plume.svg")).unwrap();
    let panels = svg.matches(r#"" y="0" "#).count();
    assert_eq!(panels, 3, "three panels side by side");
    for title in [
        "live filaments at t = 40.00 s",
        "mean sensor output over 40 s",
        "intermittency over 40 s",
        "fraction of samples at least 0.03 V above clean air",
    ] {
        assert!(svg.contains(title), "{title}");
    }
    // Each panel draws the source.
    assert_eq!(
        svg.matches(r#"r="5" fill="red""#).count(),
        3 + 1,
        "and the key's"
    );
}
