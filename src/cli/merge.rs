//! `cpt-arena merge`: the shards of one batch, merged into what one machine would have written.
use std::process::ExitCode;

use cpt_arena::experiment::batch::merge_shards;

use super::flags::MergeArgs;

/// Runs `cpt-arena merge`: merges the shard directories into `--out` ([`merge_shards`]: the
/// `experiment.json`, `trials.jsonl` and `summary.json` one machine would have written), prints
/// the merged summary to standard output and returns exit code 0. A directory that is not a
/// finished shard of the same batch, a shard given twice, a missing shard, and unreadable or
/// unwritable files are errors.
pub fn run(args: MergeArgs) -> anyhow::Result<ExitCode> {
    let summary = merge_shards(&args.dirs, &args.out)?;
    super::batch::print_summary(&format!("merged ({})", args.out.display()), &summary)?;
    Ok(ExitCode::SUCCESS)
}
