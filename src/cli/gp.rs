//! `cpt-arena gp fit` and `cpt-arena gp predict`: thin glue over [`crate::gp`].
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Subcommand};
use faer::Par;

use crate::gp::{FitOptions, GpModel, io};

/// Gaussian-process regression: fit a model to training data, predict with a saved model.
#[derive(Debug, Args)]
pub struct GpArgs {
    /// The subcommand to run: `fit` or `predict`.
    #[command(subcommand)]
    pub command: GpCommand,
}

/// The subcommands of `cpt-arena gp`.
#[derive(Debug, Subcommand)]
pub enum GpCommand {
    /// Fit hyperparameters by maximising the log marginal likelihood and save the model.
    Fit(FitArgs),
    /// Predict mean and std of dx, dy for each input row of a CSV.
    Predict(PredictArgs),
}

/// Flags of `cpt-arena gp fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Training CSV with header c0,c1,c2,c3,dx,dy (inputs, then outputs).
    #[arg(long)]
    pub data: PathBuf,
    /// Model file to write (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// One RBF length scale per input instead of one shared length scale.
    #[arg(long)]
    pub ard: bool,
    /// Extra optimiser starts, uniform in log space within the bounds.
    #[arg(long, default_value_t = 0)]
    pub restarts: usize,
    /// Seed of the restart starts.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Flags of `cpt-arena gp predict`.
#[derive(Debug, Args)]
pub struct PredictArgs {
    /// Model file written by `gp fit`.
    #[arg(long)]
    pub model: PathBuf,
    /// Input CSV with header c0,c1,c2,c3.
    #[arg(long)]
    pub input: PathBuf,
    /// Output CSV (mean_dx,std_dx,mean_dy,std_dy); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs a `gp` subcommand.
pub fn run(args: GpArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        GpCommand::Fit(a) => fit(a),
        GpCommand::Predict(a) => predict(a),
    }
}

fn fit(a: FitArgs) -> anyhow::Result<ExitCode> {
    let (x, d, y) = io::read_training_csv(&a.data)?;
    let opts = FitOptions {
        ard: a.ard,
        restarts: a.restarts,
        seed: a.seed,
        // the command runs alone: use every core for the N x N work
        par: Par::rayon(0),
        ..FitOptions::default()
    };
    let model =
        GpModel::fit(&x, d, &y, &opts).with_context(|| format!("fitting {}", a.data.display()))?;
    model.save(&a.out)?;
    let k = model.kernel();
    println!("rows = {}", model.n_train());
    println!("constant = {:?}", k.constant);
    println!("length_scale = {:?}", k.length_scales);
    println!("noise_level = {:?}", k.noise_level);
    println!(
        "log_marginal_likelihood = {:?}",
        model.log_marginal_likelihood()
    );
    if let Some(r) = model.fit_report()
        && r.max_jitter > 0.0
    {
        println!(
            "note: K was not positive definite at some trial hyperparameters; jitter up to {:e} was added",
            r.max_jitter
        );
    }
    if model.jitter() > 0.0 {
        println!(
            "note: the model's K needed jitter {:e} on its diagonal",
            model.jitter()
        );
    }
    println!("wrote {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}

fn predict(a: PredictArgs) -> anyhow::Result<ExitCode> {
    let model = GpModel::load(&a.model)?;
    let x = io::read_inputs_csv(&a.input, model.input_dim())?;
    let preds = model.predict_batch(&x, Par::rayon(0))?;
    match &a.out {
        Some(path) => {
            // In memory first, then one atomic write: never a half-written predictions file.
            let mut buf = Vec::new();
            io::write_predictions_csv(&mut buf, &preds)
                .with_context(|| format!("writing {}", path.display()))?;
            crate::util::write_atomic(path, &buf)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        None => io::write_predictions_csv(std::io::stdout().lock(), &preds)
            .context("writing predictions to standard output")?,
    }
    Ok(ExitCode::SUCCESS)
}
