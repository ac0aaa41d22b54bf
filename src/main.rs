use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    // Every path and name given is written into the outputs as text (experiment.json,
    // trials.jsonl), so an argument that is not UTF-8 would be recorded as something else.
    if let Some((k, arg)) = std::env::args_os()
        .enumerate()
        .skip(1)
        .find(|(_, a)| a.to_str().is_none())
    {
        cli::output::error(&anyhow::anyhow!(
            "argument {k} ({}) is not valid UTF-8: cpt-arena records the paths and names it is given as text in its outputs, so each must be UTF-8 (rename the file or folder)",
            arg.to_string_lossy()
        ));
        return ExitCode::from(2);
    }
    let cli = match cli::flags::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return cli::output::clap_exit(&e),
    };
    match cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            cli::output::error(&err);
            ExitCode::from(2)
        }
    }
}
