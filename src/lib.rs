//! cpt-arena: a simulator in which a Mecanum-wheeled robot traces a chemical plume to its source.
//!
//! Module map (data flows one way, top to bottom):
//! - [`arena`]: the arena file (field, boundary, source, start poses, fan, emission, obstacles).
pub mod arena;
pub mod cli;
pub mod gp;
pub mod util;
