//! A trial's path as a figure (over the arena and the trial's mean plume) and as CSV.
use crate::arena::{Arena, FieldGrid};
use crate::trial::{TrajectoryRow, TrialResult};
use crate::util::CsvText;

use super::svg::{PathView, trajectory_svg};

/// A trial's path for [`trajectory_figure`]: its start pose, then the robot's position at
/// every sensor sample of its trajectory, each with the controller's state.
pub fn trial_path<'a>(label: String, result: &'a TrialResult) -> PathView<'a> {
    let mut points = vec![(result.start.x_m, result.start.y_m, "start")];
    points.extend(result.trajectory.iter().map(|t| (t.x_m, t.y_m, t.state)));
    PathView { label, points }
}

/// As [`trial_path`], ending at the trial's final pose (in the last sample's state).
pub fn trial_path_to_end<'a>(label: String, result: &'a TrialResult) -> PathView<'a> {
    let mut path = trial_path(label, result);
    let state = path.points.last().map_or("end", |p| p.2);
    path.points.push((result.end.x_m, result.end.y_m, state));
    path
}

/// The arena, a mean plume (`mean`: a grid and its mean concentration per cell, ppm), the
/// source with its success circle, and `paths` coloured by controller state, under `title`.
/// SVG text.
pub fn trajectory_figure(
    arena: &Arena,
    mean: (&FieldGrid, &[f64]),
    paths: &[PathView<'_>],
    title: &str,
) -> String {
    trajectory_svg(arena, Some(mean), paths, title)
}

/// `trajectory.csv`: `t_s,x_m,y_m,heading_rad,volts,state`, one row per sensor sample (time to
/// 1 ms; positions, heading and volts to 6 decimals).
pub fn trajectory_csv(rows: &[TrajectoryRow]) -> Vec<u8> {
    let mut csv = CsvText::new(["t_s", "x_m", "y_m", "heading_rad", "volts", "state"]);
    for row in rows {
        csv.row([
            format!("{:.3}", row.t_s),
            format!("{:.6}", row.x_m),
            format!("{:.6}", row.y_m),
            format!("{:.6}", row.heading_rad),
            format!("{:.6}", row.volts),
            row.state.to_string(),
        ]);
    }
    csv.into_bytes()
}
