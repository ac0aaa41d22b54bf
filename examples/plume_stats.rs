//! The plume's statistics against the targets of issue 15 (docs/MODELS.md section 4b): robot-open's
//! probes sensed like the robot's MiCS5524 (10 Hz, noise, ADC; detection 0.03 V over clean air,
//! P-Moth's hit rule), its width table, and the tunnel's pulse detection near the source
//! (paper figure 6c: the array's 100 Hz sensors, rising edges of 0.05 V over a 0.5 s minimum,
//! as `cpt-arena plume` counts them).
//!
//! Run: `cargo run --release --example plume_stats [-- SECONDS SEEDS [ARENA]]` (defaults: 300 s
//! after settling, seeds 1..=4, arenas/robot-open.toml). Each statistic is the mean over seeds,
//! with its range.
use cpt_arena::arena::Arena;
use cpt_arena::experiment::plume_map::stats::{
    Detection, StatsOptions, Survey, probe_stats, survey, wind_frame_point,
};

fn arena(path: &str) -> Arena {
    Arena::load(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn summary(values: &[f64]) -> String {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{mean:>7.3} [{lo:.3}, {hi:.3}]")
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds: f64 = args.first().map_or(300.0, |s| s.parse().unwrap());
    let seeds: u64 = args.get(1).map_or(4, |s| s.parse().unwrap());
    let path = args.get(2).map_or("arenas/robot-open.toml", String::as_str);
    let a = arena(path);
    let places = [
        ("0.75 m, on axis", 0.75, 0.0),
        ("1.5 m, on axis", 1.5, 0.0),
        ("1.5 m, 0.2 m left", 1.5, 0.2),
        ("1.5 m, 0.2 m right", 1.5, -0.2),
        ("0.75 m, 0.2 m left", 0.75, 0.2),
    ];
    let probes: Vec<(f64, f64)> = places
        .iter()
        .map(|&(_, d, s)| wind_frame_point(&a, d, s))
        .collect();
    let distances = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5];
    let opts = StatsOptions::default();
    let runs: Vec<Survey> = (1..=seeds)
        .map(|seed| survey(&a, seed, &probes, &distances, seconds, &opts))
        .collect();
    println!(
        "{} ({seconds} s after settling, seeds 1..={seeds}; mean [min, max] over seeds)",
        a.name
    );
    println!(
        "{:<20} {:>22} {:>22} {:>22} {:>22} {:>22} {:>22}",
        "probe", "intermittency", "hits_per_s", "puff_fraction", "peak_cv", "mean_ppm", "p95_ppm"
    );
    for (i, (name, _, _)) in places.iter().enumerate() {
        let col = |f: &dyn Fn(&cpt_arena::experiment::plume_map::stats::ProbeStats) -> f64| {
            summary(&runs.iter().map(|r| f(&r.probes[i])).collect::<Vec<_>>())
        };
        println!(
            "{:<20} {:>22} {:>22} {:>22} {:>22} {:>22} {:>22}",
            name,
            col(&|p| p.intermittency),
            col(&|p| p.hits_per_s),
            col(&|p| p.puff_fraction),
            col(&|p| p.peak_cv),
            col(&|p| p.mean_ppm.unwrap()),
            col(&|p| p.p95_ppm.unwrap()),
        );
    }
    println!(
        "\n{:<12} {:>22} {:>22} {:>22} {:>22}",
        "distance_m", "instantaneous_hw_m", "mean_hw_m", "centre_scatter_m", "scatter / inst"
    );
    for (i, d) in distances.iter().enumerate() {
        let col = |f: &dyn Fn(&cpt_arena::experiment::plume_map::stats::WidthRow) -> f64| {
            summary(&runs.iter().map(|r| f(&r.widths[i])).collect::<Vec<_>>())
        };
        println!(
            "{:<12} {:>22} {:>22} {:>22} {:>22}",
            d,
            col(&|w| w.instantaneous_half_width_m),
            col(&|w| w.mean_half_width_m),
            col(&|w| w.centre_scatter_m),
            col(&|w| w.centre_scatter_m / w.instantaneous_half_width_m),
        );
    }

    // The tunnel: the array's sensors within 0.1 m of the source, pulses detected of 10.
    let t = arena("arenas/tunnel-open.toml");
    let array = t.sensor_array.clone().unwrap();
    let near: Vec<(f64, f64)> = array
        .x_m
        .iter()
        .flat_map(|&x| array.y_m.iter().map(move |&y| (x, y)))
        .filter(|&(x, y)| t.distance_to_source(x, y) <= 0.1 + 1e-9)
        .collect();
    let topts = StatsOptions {
        sensor: array.sensor.clone(),
        detection: Detection {
            rise_v: 0.05,
            hit_window_s: 0.5,
        },
        ..StatsOptions::default()
    };
    println!("\ntunnel-open: pulses detected of 10 (edges per valve period x 10, at most 10)");
    for seed in 1..=seeds {
        let stats = probe_stats(&t, seed, &near, seconds, &topts);
        let line: Vec<String> = stats
            .iter()
            .map(|p| {
                format!(
                    "({:.2},{:+.2}) {:.1}",
                    p.x_m,
                    p.y_m,
                    (p.hits_per_s * t.emission.period_s * 10.0).min(10.0)
                )
            })
            .collect();
        println!("seed {seed}: {}", line.join("  "));
    }
}
