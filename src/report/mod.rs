//! Reports: SVG figures of arenas, plumes, trajectories and experiment results.
pub mod svg;
