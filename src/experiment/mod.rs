//! Experiments built on the trial runner: batches, comparisons, sweeps and rehearsals
//! (MODELS.md section 10).
pub mod stats;
