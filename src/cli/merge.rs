//! `cpt-arena merge`: the shards of one batch, merged into what one machine would have written.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::experiment::batch::merge_shards;

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard directories (each from `batch --shard I/K`).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory for the merged batch.
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: MergeArgs) -> anyhow::Result<ExitCode> {
    let summary = merge_shards(&args.dirs, &args.out)?;
    super::batch::print_summary(&format!("merged ({})", args.out.display()), &summary);
    Ok(ExitCode::SUCCESS)
}
