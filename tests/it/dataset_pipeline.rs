//! The paper's training pipeline (issue 5) end to end: appendix-A interpolation, appendix-B
//! rows, the trained model's behaviour, malformed recordings, determinism and the shipped model.
//!
//! Slow checks are `#[ignore]`d; run them with
//! `cargo test --release --test it -- --ignored dataset_pipeline::`.
use std::path::{Path, PathBuf};
use std::process::Output;

use cpt_arena::arena::Arena;
use cpt_arena::dataset::{
    self, InterpOptions, MothParams, MothTrialSeeds, Recording, fit_window, rows, run_trial,
};
use cpt_arena::gp::{GpModel, io};
use cpt_arena::stats::{RateTable, fisher_exact_two_sided};

use crate::support::cli::{bin, run, stderr};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tunnel() -> Arena {
    Arena::load(root().join("arenas/tunnel-open.toml")).unwrap()
}

/// A short trial (the first 20 s of one moth) with the plume established.
fn short_trial() -> Recording {
    let mut arena = tunnel();
    arena.time_limit_s = 20.0;
    let seeds = MothTrialSeeds {
        plume: 11,
        array: 12,
        moth: 13,
    };
    run_trial(&arena, &MothParams::default(), seeds)
        .unwrap()
        .recording
}

#[test]
fn interpolation_returns_each_sensors_value_and_is_bounded_between_sensors() {
    let arena = tunnel();
    let array = arena.sensor_array.as_ref().unwrap();
    let pos = array.positions();
    let n = pos.len();
    let rec = short_trial();
    let opts = InterpOptions::default();
    let (mut at_sensor, mut at_sensor_ok) = (0, 0);
    let (mut between, mut between_ok) = (0, 0);
    let mut worst_out_v: f64 = 0.0;
    for w in 0..(rec.len() / 15) {
        let frames = &rec.volts[w * 15 * n..(w + 1) * 15 * n];
        let gp = fit_window(&pos, frames, &opts).unwrap();
        // the white noise the window's fit found, in volts, plus one ADC step
        let noise_v = gp.scale_v * gp.kernel.noise_level.sqrt() + array.sensor.lsb_v();
        for f in 0..15 {
            let v = &frames[f * n..(f + 1) * n];
            for (i, p) in pos.iter().enumerate() {
                let (m, _) = gp.predict(f, p.0, p.1);
                at_sensor += 1;
                if (m - v[i]).abs() <= 3.0 * noise_v {
                    at_sensor_ok += 1;
                }
            }
            // the centre of every grid cell (4 sensors), and the midpoint of every x-edge
            let (nx, ny) = (array.x_m.len(), array.y_m.len());
            for ix in 0..nx - 1 {
                for iy in 0..ny - 1 {
                    let corners = [
                        ix * ny + iy,
                        ix * ny + iy + 1,
                        (ix + 1) * ny + iy,
                        (ix + 1) * ny + iy + 1,
                    ];
                    let lo = corners.iter().map(|&k| v[k]).fold(f64::INFINITY, f64::min);
                    let hi = corners
                        .iter()
                        .map(|&k| v[k])
                        .fold(f64::NEG_INFINITY, f64::max);
                    let cx = 0.5 * (array.x_m[ix] + array.x_m[ix + 1]);
                    let cy = 0.5 * (array.y_m[iy] + array.y_m[iy + 1]);
                    let (m, _) = gp.predict(f, cx, cy);
                    between += 1;
                    let out = (lo - m).max(m - hi).max(0.0);
                    worst_out_v = worst_out_v.max(out);
                    if out <= 2.0 * noise_v {
                        between_ok += 1;
                    }
                }
            }
        }
    }
    let frac_at = at_sensor_ok as f64 / at_sensor as f64;
    let frac_between = between_ok as f64 / between as f64;
    eprintln!(
        "at sensors {frac_at:.3} of {at_sensor} within 3 noise sd; cell centres {frac_between:.3} \
         of {between} within the corners' range +- 2 noise sd (worst {worst_out_v:.3} V out)"
    );
    assert!(frac_at >= 0.99, "{frac_at}");
    assert!(frac_between >= 0.97, "{frac_between}");
    // and never far out: a tenth of a volt is a large part of the clean-air-to-plume swing
    assert!(worst_out_v < 0.1, "{worst_out_v}");
}

#[test]
fn interpolation_of_a_smooth_field_is_smooth_and_of_a_constant_is_that_constant() {
    let arena = tunnel();
    let pos = arena.sensor_array.as_ref().unwrap().positions();
    // a Gaussian blob (a puff) over the array and a constant frame
    let blob: Vec<f64> = pos
        .iter()
        .map(|p| {
            0.12 + 0.4 * (-((p.0 - 0.2).powi(2) + p.1.powi(2)) / (2.0 * 0.06f64.powi(2))).exp()
        })
        .collect();
    let mut frames = blob.clone();
    frames.extend(std::iter::repeat_n(0.2, pos.len()));
    let gp = fit_window(&pos, &frames, &InterpOptions::default()).unwrap();
    for (x, y) in [(0.175, 0.025), (0.225, -0.025), (0.325, 0.0)] {
        let truth = 0.12 + 0.4 * (-((x - 0.2f64).powi(2) + y * y) / (2.0 * 0.06f64.powi(2))).exp();
        let (m, _) = gp.predict(0, x, y);
        assert!((m - truth).abs() < 0.03, "({x}, {y}): {m} against {truth}");
        let (c, _) = gp.predict(1, x, y);
        assert!((c - 0.2).abs() < 1e-6, "{c}");
    }
}

#[test]
fn wind_frame_turns_with_the_fan() {
    // fan along +x: the tunnel's own frame
    let (a, b) = rows::to_wind_frame(-0.01, 0.002, 0.0);
    assert!((a + 0.01).abs() < 1e-15 && (b - 0.002).abs() < 1e-15);
    // fan along +y: a step toward -y is upwind (dx < 0); a step toward +x is to the right
    let (a, b) = rows::to_wind_frame(0.0, -0.01, std::f64::consts::FRAC_PI_2);
    assert!((a + 0.01).abs() < 1e-12 && b.abs() < 1e-12);
    let (a, b) = rows::to_wind_frame(0.01, 0.0, std::f64::consts::FRAC_PI_2);
    assert!(a.abs() < 1e-12 && (b + 0.01).abs() < 1e-12);
    // rows: four lags and p_t - p_{t-3}
    let c = [0.1, 0.2, 0.3, 0.4, 0.5];
    let x = [0.5, 0.49, 0.48, 0.47, 0.46];
    let y = [0.0; 5];
    let r = rows::trial_rows(&c, &x, &y, 0.0);
    assert_eq!(r.len(), 2);
    assert_eq!(r[0][..4], [0.4, 0.3, 0.2, 0.1]);
    assert!((r[0][4] + 0.03).abs() < 1e-12 && r[0][5] == 0.0);
}

#[test]
fn half_the_trials_are_chosen_among_the_successful_ones() {
    let success = [
        true, false, true, true, false, true, true, true, false, true,
    ];
    let chosen = dataset::select_trials(&success, 5);
    assert_eq!(chosen.len(), 5);
    assert!(chosen.iter().all(|&i| success[i]));
    assert!(chosen.windows(2).all(|w| w[0] < w[1]));
    // fewer successes than half: all of them
    let chosen = dataset::select_trials(&[true, false, false, false, false, false], 5);
    assert_eq!(chosen, vec![0]);
}

/// Rows of the committed training set (seed 1, the shipped model's).
fn fixture_rows() -> (Vec<f64>, usize, Vec<f64>) {
    io::read_training_csv(&root().join("tests/fixtures/dataset/moth-gp-training.csv")).unwrap()
}

#[test]
fn training_rows_have_the_right_shape_units_and_moth_speeds() {
    let text = std::fs::read_to_string(root().join("tests/fixtures/dataset/moth-gp-training.csv"))
        .unwrap();
    assert!(text.starts_with("c0,c1,c2,c3,dx,dy\n"));
    let (x, d, y) = fixture_rows();
    assert_eq!(d, 4);
    let n = x.len() / 4;
    assert_eq!(y.len(), 2 * n);
    assert_eq!(n, dataset::DEFAULT_MAX_ROWS);
    // inputs are MiCS5524 voltages: clean air ~0.12 V, never below the array's cleanest
    // sensor or above the 5 V supply
    assert!(x.iter().all(|&v| (0.0..5.0).contains(&v)));
    // outputs are metres over three 15 Hz frames (0.2 s): moth speeds, never more than a surge
    let span_s = 3.0 / 15.0;
    let speeds: Vec<f64> = y
        .chunks_exact(2)
        .map(|d| d[0].hypot(d[1]) / span_s)
        .collect();
    let mean = speeds.iter().sum::<f64>() / n as f64;
    let max = speeds.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "row speeds: mean {:.1} mm/s, max {:.1} mm/s",
        mean * 1e3,
        max * 1e3
    );
    assert!((0.005..0.02).contains(&mean), "mean speed {mean} m/s");
    assert!(max < 0.06, "max speed {max} m/s");
    // successful trials walk upwind: dx (downwind) is negative on average
    let mean_dx = y.chunks_exact(2).map(|d| d[0]).sum::<f64>() / n as f64;
    assert!(mean_dx < 0.0, "{mean_dx}");
}

/// The one command sequence that regenerates the shipped model, from the committed training CSV.
#[test]
fn shipped_model_is_regenerated_bit_for_bit_from_the_committed_training_set() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("model.json");
    let o = run(&[
        "train",
        "--data",
        "tests/fixtures/dataset/moth-gp-training.csv",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let made = std::fs::read(&out).unwrap();
    let shipped = std::fs::read(root().join("robots/moth-gp.json")).unwrap();
    assert!(
        made == shipped,
        "robots/moth-gp.json differs from `cpt-arena train --data tests/fixtures/dataset/moth-gp-training.csv`"
    );

    // and the model behaves like a moth: after a rising hit (a rise of at least the 0.05 V
    // that counts as a pulse in the tunnel, figure 6c, within four frames) it goes upwind on
    // average; in clean air it moves with a spread much larger than its mean
    let model = GpModel::load(&root().join("robots/moth-gp.json")).unwrap();
    let (x, _, _) = fixture_rows();
    let rising: Vec<f64> = x
        .chunks_exact(4)
        .filter(|c| c[0] - c[3] > 0.05)
        .flatten()
        .copied()
        .collect();
    let clean: Vec<f64> = x
        .chunks_exact(4)
        .filter(|c| c.iter().all(|&v| v < 0.2))
        .flatten()
        .copied()
        .collect();
    assert!(rising.len() >= 4 * 30 && clean.len() >= 4 * 30);
    let mean_of = |q: &[f64]| {
        let p = model.predict_batch(q, faer::Par::Seq).unwrap();
        let k = p.len() as f64;
        let mdx = p.iter().map(|p| p.mean[0]).sum::<f64>() / k;
        let mdy = p.iter().map(|p| p.mean[1]).sum::<f64>() / k;
        let sd = p.iter().map(|p| p.std[0].hypot(p.std[1])).sum::<f64>() / k;
        (mdx, mdy, sd)
    };
    let (rdx, rdy, _) = mean_of(&rising);
    let (cdx, cdy, csd) = mean_of(&clean);
    // a hand-made rising hit inside the plume, the median of the rising rows (the moths of
    // the patchy tunnel plume meet rises inside it: 1 of the 1500 rows rises 0.05 V from clean
    // air, so a rise from clean air is outside what the model was trained on)
    let hit = model.predict(&[0.32, 0.29, 0.26, 0.24]).unwrap();
    eprintln!(
        "rising: dx {rdx:.5} dy {rdy:.5} m; clean: dx {cdx:.5} dy {cdy:.5} sd {csd:.5} m; \
         hit: {:?}",
        hit.mean
    );
    assert!(rdx < 0.0 && rdx.abs() > rdy.abs(), "rising: {rdx} {rdy}");
    assert!(hit.mean[0] < 0.0, "{:?}", hit.mean);
    assert!(rdx < cdx, "a hit drives it further upwind than clean air");
    let clean_mean = cdx.hypot(cdy);
    assert!(
        csd > 3.0 * clean_mean,
        "clean air: mean {clean_mean}, spread {csd}"
    );
    assert!(csd > 0.001, "clean air spread {csd} m over 0.2 s");
    // and it has no side: at steady stimuli across the training range its mean crosswind
    // displacement is below 2 % of the spread of the moths' downwind displacement
    let drift = dataset::SteadyDrift::of(&model).unwrap();
    assert!(drift.max_ratio < 0.02, "{drift:?}");
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn good_recording(n_sensors: usize, frames: usize) -> String {
    let mut s = String::from("frame,t_s,x_m,y_m,heading_rad");
    for i in 0..n_sensors {
        s.push_str(&format!(",s{i:02}"));
    }
    s.push('\n');
    for f in 0..frames {
        s.push_str(&format!(
            "{f},{:.4},{:.4},0,3.14159",
            f as f64 / 15.0,
            0.5 - 0.002 * f as f64
        ));
        for i in 0..n_sensors {
            s.push_str(&format!(",{}", 0.12 + 0.01 * ((i + f) % 5) as f64));
        }
        s.push('\n');
    }
    s
}

fn build(dir: &Path) -> Output {
    run(&[
        "dataset",
        "build",
        "--recordings",
        dir.to_str().unwrap(),
        "--arena",
        "arenas/tunnel-open.toml",
        "--out",
        dir.join("training.csv").to_str().unwrap(),
    ])
}

#[test]
fn malformed_recordings_are_refused_with_a_clear_error_and_exit_code_2() {
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "missing column",
            good_recording(27, 20)
                .replacen("y_m,", "", 1)
                .replace(",0,3.14159", ",3.14159"),
            "missing column `y_m`",
        ),
        (
            "non-monotonic time",
            {
                let g = good_recording(27, 20);
                let mut lines: Vec<String> = g.lines().map(str::to_string).collect();
                lines[6] = lines[6].replacen(",0.3333,", ",0.1000,", 1);
                lines.join("\n") + "\n"
            },
            "line 7, column `t_s`: 0.1 does not increase after 0.2667",
        ),
        (
            "sensor count",
            good_recording(26, 20),
            "26 sensor columns (s00..), but the arena",
        ),
        (
            "not a number",
            good_recording(27, 20).replacen(",0.13,", ",abc,", 1),
            "is not a finite number",
        ),
    ];
    for (what, text, expect) in cases {
        let dir = tempfile::tempdir().unwrap();
        write(&dir.path().join("trial.csv"), &text);
        let o = build(dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(expect), "{what}: {err}");
        assert!(err.contains("trial.csv"), "{what}: names the file: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
    }
    // a well-formed recording that never reaches the source: a clear error too
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("trial.csv"), &good_recording(27, 20));
    let o = build(dir.path());
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("reached the source"), "{err}");
    assert!(
        err.contains(dir.path().to_str().unwrap()) && err.contains("success radius, 0.05 m"),
        "names the recordings and the radius: {err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // an arena without a sensor array
    let o = run(&[
        "dataset",
        "synth",
        "--arena",
        "arenas/robot-open.toml",
        "--out",
        dir.path().join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no sensor array"), "{}", stderr(&o));
}

fn synth(out: &Path, threads: &str) -> Output {
    bin()
        .env("RAYON_NUM_THREADS", threads)
        .args([
            "dataset",
            "synth",
            "--arena",
            "arenas/tunnel-open.toml",
            "--out",
            out.to_str().unwrap(),
            "--moths",
            "3",
            "--trials-per-moth",
            "2",
            "--seed",
            "4",
            "--max-rows",
            "200",
        ])
        .output()
        .unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_pipeline_is_deterministic_and_build_reproduces_synth() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let oa = synth(a.path(), "1");
    assert!(oa.status.success(), "{}", stderr(&oa));
    let ob = synth(b.path(), "2");
    assert!(ob.status.success(), "{}", stderr(&ob));
    let (fa, fb) = (files(a.path()), files(b.path()));
    assert_eq!(
        fa.len(),
        3 * 2 * 2 + 2,
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((na, ba), (nb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between 1 and 2 threads");
    }
    // `dataset build` of synth's recordings into `name`, as synth ran (seed 4) with `extra` flags
    let build = |name: &str, extra: &[&str]| {
        let csv = a.path().join(name);
        let recordings = a.path().join("recordings");
        let mut args = vec![
            "dataset",
            "build",
            "--recordings",
            recordings.to_str().unwrap(),
            "--arena",
            "arenas/tunnel-open.toml",
            "--out",
            csv.to_str().unwrap(),
            "--seed",
            "4",
        ];
        args.extend(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        (csv, o)
    };
    // `dataset build` on the recordings gives synth's training.csv byte for byte
    let (out, o) = build("rebuilt.csv", &["--max-rows", "200"]);
    assert!(std::fs::read(&out).unwrap() == std::fs::read(a.path().join("training.csv")).unwrap());
    // and it lists every recording it read, so a stray CSV in the directory is seen
    let listing = String::from_utf8_lossy(&o.stdout);
    let csvs: Vec<String> = std::fs::read_dir(a.path().join("recordings"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    assert!(
        listing.contains(&format!("{} recordings read from", csvs.len())),
        "{listing}"
    );
    for name in &csvs {
        assert!(
            listing.contains(name.as_str()),
            "{name} not listed: {listing}"
        );
    }
    // and the model trained from it is the same twice
    let (m1, m2) = (a.path().join("m1.json"), a.path().join("m2.json"));
    for m in [&m1, &m2] {
        let o = run(&[
            "train",
            "--data",
            out.to_str().unwrap(),
            "--out",
            m.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(std::fs::read(&m1).unwrap() == std::fs::read(&m2).unwrap());
    // summary.json states the rows kept and the success rate
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("summary.json")).unwrap()).unwrap();
    assert!(s["rows_kept"].as_u64().unwrap() <= 200);
    assert_eq!(s["success"]["trials"].as_u64(), Some(6));
    // by default every row enters with its mirror image (dy -> -dy), and the summary says so
    assert_eq!(s["mirrored"], true, "{s}");
    assert_eq!(s["odour_explains"]["loo_block"], 2, "{s}");
    let rows = |p: &Path| -> Vec<[f64; 6]> {
        let (x, _, y) = io::read_training_csv(p).unwrap();
        x.chunks_exact(4)
            .zip(y.chunks_exact(2))
            .map(|(c, o)| [c[0], c[1], c[2], c[3], o[0], o[1]])
            .collect()
    };
    let mirrored = rows(&out);
    assert!(dataset::rows::are_mirror_pairs(&mirrored));
    // the paper's literal procedure is one flag away: the same recordings, no images
    let (literal, _) = build("literal.csv", &["--max-rows", "200", "--mirror=false"]);
    let plain = rows(&literal);
    assert_eq!(plain.len(), 200);
    assert!(!dataset::rows::are_mirror_pairs(&plain));
    // every mirrored pair is a row of the selected trials and its image: the row cap kept pairs
    let all = rows(&build("all.csv", &["--max-rows", "1000000", "--mirror=false"]).0);
    assert!(mirrored.chunks_exact(2).all(|p| all.contains(&p[0])));
    // `train --mirror` adds images to a literal set, and refuses a set that has them already
    let m3 = a.path().join("m3.json");
    let o = run(&[
        "train",
        "--data",
        literal.to_str().unwrap(),
        "--out",
        m3.to_str().unwrap(),
        "--mirror",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(GpModel::load(&m3).unwrap().n_train(), 400);
    assert!(String::from_utf8_lossy(&o.stdout).contains("leave-pair-out"));
    let o = run(&[
        "train",
        "--data",
        out.to_str().unwrap(),
        "--out",
        m3.to_str().unwrap(),
        "--mirror",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("already pairs") && stderr(&o).contains("rebuilt.csv"),
        "{}",
        stderr(&o)
    );
}

/// The whole shipped pipeline: `cpt-arena dataset synth --arena arenas/tunnel-open.toml --out
/// DIR` gives the committed training set byte for byte, and `cpt-arena train` on it the
/// shipped model. Run with `cargo test --release --test it -- --ignored dataset_pipeline::`.
#[test]
#[ignore = "the full pipeline: about 10 s in release, minutes in debug"]
fn full_pipeline_regenerates_the_committed_training_set_and_model() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "dataset",
        "synth",
        "--arena",
        "arenas/tunnel-open.toml",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let made = std::fs::read(dir.path().join("training.csv")).unwrap();
    let committed =
        std::fs::read(root().join("tests/fixtures/dataset/moth-gp-training.csv")).unwrap();
    assert!(
        made == committed,
        "training.csv differs from the committed fixture"
    );
    let m = dir.path().join("model.json");
    let o = run(&[
        "train",
        "--data",
        dir.path().join("training.csv").to_str().unwrap(),
        "--out",
        m.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::read(&m).unwrap() == std::fs::read(root().join("robots/moth-gp.json")).unwrap()
    );
}

/// The success rate over many moths agrees with the paper's moths, 16 of 20 (80 %, Wilson
/// 58-92 %): two-sided Fisher's exact test at the 5 % level. The paper's figure is itself an
/// estimate from 20 trials, so "80 % inside our 200 trials' interval" would be a test of the
/// wrong thing (it failed at 182/200 = 91 %, which 16/20 does not contradict).
/// Run with `cargo test --release --test it -- --ignored dataset_pipeline::`.
#[test]
#[ignore = "200 trials: about 25 s in release"]
fn synthetic_moths_succeed_near_the_papers_rate() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "dataset",
        "synth",
        "--arena",
        "arenas/tunnel-open.toml",
        "--out",
        dir.path().to_str().unwrap(),
        "--moths",
        "100",
        "--seed",
        "8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    let count = |k: &str| s["success"][k].as_u64().unwrap();
    let (successes, trials) = (count("successes"), count("trials"));
    let p = fisher_exact_two_sided(RateTable {
        base_successes: 16,
        base_n: 20,
        cand_successes: successes,
        cand_n: trials,
    });
    let speed = s["mean_speed_mps"].as_f64().unwrap();
    eprintln!("{successes}/{trials} against the paper's 16/20: Fisher p = {p:.3}; {speed:.4} m/s");
    assert!(
        p >= 0.05,
        "{successes}/{trials} differs from the paper's 16/20 (p = {p})"
    );
    assert!((0.008..0.016).contains(&speed), "{speed}");
}

/// A tunnel whose fan blows along +y: the rows come out in the wind frame all the same
/// (upwind = negative dx), so a model trained in any tunnel drives the robot upwind.
#[test]
fn rows_are_in_the_wind_frame_whatever_the_fan_direction() {
    let base = tunnel();
    let mut rot = base.rotated_about_source(std::f64::consts::FRAC_PI_2);
    // the grid turns with the tunnel: (x, y) -> (-y, x)
    let a = base.sensor_array.clone().unwrap();
    let mut grid = a.clone();
    grid.x_m = a.y_m.iter().rev().map(|y| -y).collect();
    grid.y_m = a.x_m.clone();
    rot.sensor_array = Some(grid);
    rot.time_limit_s = 150.0;
    rot.validate().unwrap();
    assert!((rot.wind.direction_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let moth = MothParams::default();
    let recs: Vec<(String, Recording)> = (0..4)
        .map(|i| {
            let s = MothTrialSeeds {
                plume: 40 + i,
                array: 50 + i,
                moth: 60 + i,
            };
            (
                format!("t{i}"),
                run_trial(&rot, &moth, s).unwrap().recording,
            )
        })
        .collect();
    let built = dataset::build_training(&rot, &recs, &dataset::BuildOptions::default()).unwrap();
    assert!(built.success.successes >= 1);
    let n = built.rows.len() as f64;
    let mdx = built.rows.iter().map(|r| r[4]).sum::<f64>() / n;
    let mdy = built.rows.iter().map(|r| r[5]).sum::<f64>() / n;
    eprintln!("fan along +y: mean dx {mdx:.5} m, dy {mdy:.5} m over {n} rows");
    // upwind progress (0.45 m in < 150 s) shows as negative dx; the cross-wind mean is small
    assert!(mdx < -1e-4, "{mdx}");
    assert!(mdy.abs() < mdx.abs(), "{mdy} against {mdx}");
}

/// `train --bootstrap K` resamples the recorded trials with replacement and writes one model
/// per resample, the same bytes on every run; the folder runs as draws (`--models`).
#[test]
fn a_bootstrap_over_recordings_writes_one_model_per_resample_reproducibly() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_cpt-arena");
    let root = env!("CARGO_MANIFEST_DIR");
    let synth = tmp.path().join("synth");
    let o = std::process::Command::new(bin)
        .args([
            "dataset",
            "synth",
            "--arena",
            "arenas/tunnel-open.toml",
            "--moths",
            "2",
        ])
        .args(["--trials-per-moth", "2", "--max-rows", "200", "--out"])
        .arg(&synth)
        .current_dir(root)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let train = |out: &std::path::Path| {
        let o = std::process::Command::new(bin)
            .args([
                "train",
                "--bootstrap",
                "3",
                "--max-rows",
                "200",
                "--recordings",
            ])
            .arg(synth.join("recordings"))
            .arg("--out")
            .arg(out)
            .current_dir(root)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (0..3)
            .map(|k| std::fs::read(out.join(format!("model{k:02}.json"))).unwrap())
            .collect::<Vec<_>>()
    };
    let a = train(&tmp.path().join("a"));
    let b = train(&tmp.path().join("b"));
    assert_eq!(a, b, "the same seed, the same models");
    assert!(a[0] != a[1] || a[1] != a[2], "the resamples differ");
    // Resamples: as many recordings as there are, with replacement, named apart.
    let arena = cpt_arena::arena::Arena::load(format!("{root}/arenas/tunnel-open.toml")).unwrap();
    let recs = cpt_arena::dataset::read_recordings_dir(&synth.join("recordings"), &arena).unwrap();
    let s = cpt_arena::dataset::bootstrap_recordings(&recs, 1, 0);
    assert_eq!(s.len(), recs.len());
    let mut names: Vec<&String> = s.iter().map(|(n, _)| n).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), s.len());
    assert_eq!(s, cpt_arena::dataset::bootstrap_recordings(&recs, 1, 0));
}
