//! Helpers shared by the modules of this test binary. (`tests/support/counting_alloc.rs` is
//! deliberately not one of them: see `main.rs`.)
pub mod cli;
pub mod gp;
