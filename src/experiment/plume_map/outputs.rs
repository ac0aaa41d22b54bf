//! The plume map's files: CSV through the csv crate (fields formatted as before) and SVG
//! figures from [`crate::report::svg`].
use std::path::Path;

use crate::arena::Arena;
use crate::experiment::plume_map::stats::{Detection, Survey};
use crate::report::svg::{self, ColourScale};
use crate::sensor::Mics5524Params;
use crate::util::CsvText;

use super::{PlumeMap, PlumeMapError};

/// A CSV with one row per grid cell: `x_m,y_m` (to 0.1 mm), then `columns`, whose fields
/// `cell(g)` gives for cell `g`.
fn grid_csv<const N: usize>(
    map: &PlumeMap,
    columns: [&str; N],
    cell: impl Fn(usize) -> [String; N],
) -> Vec<u8> {
    let mut csv = CsvText::new(["x_m", "y_m"].into_iter().chain(columns));
    for (g, &(x, y)) in map.grid.points.iter().enumerate() {
        csv.row(
            [format!("{x:.4}"), format!("{y:.4}")]
                .into_iter()
                .chain(cell(g)),
        );
    }
    csv.into_bytes()
}

/// `mean_map.csv`: `x_m,y_m,mean_volts,mean_ppm`, one row per grid cell (positions to 0.1 mm,
/// volts and ppm to 6 decimals).
pub fn mean_map_csv(map: &PlumeMap) -> Vec<u8> {
    grid_csv(map, ["mean_volts", "mean_ppm"], |g| {
        [
            format!("{:.6}", map.mean_v[g]),
            format!("{:.6}", map.mean_ppm[g]),
        ]
    })
}

/// `detection_rate.csv`: `x_m,y_m,edges,pulses,rate`, one row per grid cell (positions to
/// 0.1 mm, the rate to 4 decimals).
pub fn detection_rate_csv(map: &PlumeMap) -> Vec<u8> {
    grid_csv(map, ["edges", "pulses", "rate"], |g| {
        [
            map.edges[g].to_string(),
            map.pulses.to_string(),
            format!("{:.4}", map.detection_rate[g]),
        ]
    })
}

/// `intermittency_map.csv`: `x_m,y_m,intermittency`, one row per grid cell (positions to
/// 0.1 mm, the fraction to 4 decimals).
pub fn intermittency_map_csv(map: &PlumeMap) -> Vec<u8> {
    grid_csv(map, ["intermittency"], |g| {
        [format!("{:.4}", map.intermittency[g])]
    })
}

/// `probe.csv`: `time_s,probe,x_m,y_m,ppm,volts`, every sample at each probe (time to 1 ms,
/// positions as given, ppm and volts to 6 decimals).
pub fn probe_csv(map: &PlumeMap) -> Vec<u8> {
    let mut csv = CsvText::new(["time_s", "probe", "x_m", "y_m", "ppm", "volts"]);
    for p in &map.probe_samples {
        csv.row([
            format!("{:.3}", p.t_s),
            p.probe.to_string(),
            p.x_m.to_string(),
            p.y_m.to_string(),
            format!("{:.6}", p.ppm),
            format!("{:.6}", p.volts),
        ]);
    }
    csv.into_bytes()
}

/// Writes every output of `map` into `dir`: the four CSVs, the mean map and the detection
/// rate as heat maps (the volts' scale from the clean-air output of `sensor` up), the
/// snapshot of the plume at the end, and `plume.svg`, the snapshot beside the mean and
/// intermittency maps (`detection` the rule of the latter), with `probes` marked.
pub(super) fn write_all(
    dir: &Path,
    arena: &Arena,
    sensor: &Mics5524Params,
    detection: &Detection,
    probes: &[(f64, f64)],
    map: &PlumeMap,
) -> Result<(), PlumeMapError> {
    write(dir, "mean_map.csv", &mean_map_csv(map))?;
    write(dir, "detection_rate.csv", &detection_rate_csv(map))?;
    write(dir, "intermittency_map.csv", &intermittency_map_csv(map))?;
    write(dir, "probe.csv", &probe_csv(map))?;
    let heat_map = |values: &[f64], scale: ColourScale<'_>, title: String| {
        svg::heat_map_svg(
            arena,
            (map.grid.nx, map.grid.ny),
            values,
            &scale,
            &format!("{}: {title}", arena.name),
            probes,
        )
    };
    let vmin = sensor
        .clean_air_volts()
        .min(map.mean_v.iter().copied().fold(f64::INFINITY, f64::min));
    let vmax = map.mean_v.iter().copied().fold(vmin + 0.01, f64::max);
    let mean_svg = heat_map(
        &map.mean_v,
        ColourScale {
            lo: vmin,
            hi: vmax,
            unit: "V",
            meaning: "the sampled output of a MiCS5524 in each cell (noise and ADC included), V",
        },
        format!("mean sensor output over {:.0} s", map.duration_s),
    );
    write(dir, "mean_map.svg", mean_svg.as_bytes())?;
    let rate_svg = heat_map(
        &map.detection_rate,
        ColourScale {
            lo: 0.0,
            hi: 1.0,
            unit: "rate",
            meaning: "rising edges detected per valve opening in each cell (capped at 1)",
        },
        format!("detection rate of the {} pulses", map.pulses),
    );
    write(dir, "detection_rate.svg", rate_svg.as_bytes())?;
    let meaning = format!(
        "fraction of samples at least {} V above clean air ({:.3} V) in each cell",
        detection.rise_v,
        sensor.clean_air_volts()
    );
    let intermittency_svg = heat_map(
        &map.intermittency,
        ColourScale {
            lo: 0.0,
            hi: 1.0,
            unit: "fraction",
            meaning: &meaning,
        },
        format!("intermittency over {:.0} s", map.duration_s),
    );
    let snapshot = svg::snapshot_svg(arena, &map.plume, probes);
    write(dir, "snapshot.svg", snapshot.as_bytes())?;
    let figure = svg::side_by_side(&[snapshot, mean_svg, intermittency_svg]);
    write(dir, "plume.svg", figure.as_bytes())
}

/// `probes.csv` (per probe: `probe,x_m,y_m,intermittency,hits_per_s,puff_fraction,peak_cv,
/// mean_ppm,p95_ppm,samples,periods`), `probes.json` (the same and the width table) and
/// `widths.csv` (`distance_m,instantaneous_half_width_m,mean_half_width_m,centre_scatter_m,
/// snapshots`).
pub(super) fn write_survey(dir: &Path, survey: &Survey) -> Result<(), PlumeMapError> {
    let mut csv = CsvText::new([
        "probe",
        "x_m",
        "y_m",
        "intermittency",
        "hits_per_s",
        "puff_fraction",
        "peak_cv",
        "mean_ppm",
        "p95_ppm",
        "samples",
        "periods",
    ]);
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    for (k, p) in survey.probes.iter().enumerate() {
        csv.row([
            k.to_string(),
            format!("{}", p.x_m),
            format!("{}", p.y_m),
            format!("{:.4}", p.intermittency),
            format!("{:.4}", p.hits_per_s),
            format!("{:.4}", p.puff_fraction),
            format!("{:.4}", p.peak_cv),
            opt(p.mean_ppm),
            opt(p.p95_ppm),
            p.samples.to_string(),
            p.periods.to_string(),
        ]);
    }
    write(dir, "probes.csv", &csv.into_bytes())?;
    let mut widths = CsvText::new([
        "distance_m",
        "instantaneous_half_width_m",
        "mean_half_width_m",
        "centre_scatter_m",
        "snapshots",
    ]);
    for w in &survey.widths {
        widths.row([
            format!("{}", w.distance_m),
            format!("{:.4}", w.instantaneous_half_width_m),
            format!("{:.4}", w.mean_half_width_m),
            format!("{:.4}", w.centre_scatter_m),
            w.snapshots.to_string(),
        ]);
    }
    write(dir, "widths.csv", &widths.into_bytes())?;
    let mut json = serde_json::to_string_pretty(survey).expect("serialisable");
    json.push('\n');
    write(dir, "probes.json", json.as_bytes())
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), PlumeMapError> {
    let path = dir.join(name);
    crate::util::write_atomic(&path, bytes).map_err(|cause| PlumeMapError::Write { path, cause })
}
