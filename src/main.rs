use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cpt_arena::cli::Cli::parse();
    match cpt_arena::cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
