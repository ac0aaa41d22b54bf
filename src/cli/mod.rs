//! The `cpt-arena` command line: flags parse into argument structs here, are validated and turned
//! into library objects in one place per subcommand, and the work is done by the library.
//!
//! Exit codes: 0 success, 1 "found a problem" (a regression in `compare`), 2 error.
use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod gp;

#[derive(Debug, Parser)]
#[command(name = "cpt-arena", version, about = "Chemical plume tracing arena: a Mecanum robot, a synthetic plume and a GP controller")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Gaussian-process regression: fit and predict.
    Gp(gp::GpArgs),
}

/// Runs one parsed command line. Errors are reported by the binary with exit code 2.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Gp(args) => gp::run(args),
    }
}
