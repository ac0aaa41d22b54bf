//! The command line's flags, parsed by clap into plain argument structs: one struct per
//! subcommand, with the flags that several subcommands share in one place ([`SetupFlags`],
//! [`ScaleFlag`] and [`BatchFlags`]). Turning them into library objects is each subcommand's
//! first step. This file depends on clap and the library only, so the fuzz target and the fuzz
//! regression test include it to parse command lines exactly as the binary does.
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use cpt_arena::dataset::pipeline::{DEFAULT_MAX_ROWS, DEFAULT_MIRROR};
use cpt_arena::experiment::batch::Shard;

/// `--shard`: a shard I/K, or `slurm` (the job array's task).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShardFlag {
    /// Trials I, I+K, ... as given.
    Fixed(Shard),
    /// The shard of this task of a SLURM job array, from the environment.
    Slurm,
}

impl std::str::FromStr for ShardFlag {
    type Err = String;
    fn from_str(s: &str) -> Result<ShardFlag, String> {
        if s.trim() == "slurm" {
            Ok(ShardFlag::Slurm)
        } else {
            s.parse()
                .map(ShardFlag::Fixed)
                .map_err(|e: String| format!("{e}; or `slurm` for the task of a SLURM job array"))
        }
    }
}

impl std::fmt::Display for ShardFlag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShardFlag::Fixed(s) => write!(f, "{s}"),
            ShardFlag::Slurm => write!(f, "slurm"),
        }
    }
}
use cpt_arena::experiment::sweep::Param;
use cpt_arena::experiment::{ControllerKind, DEFAULT_ROBOT};
use cpt_arena::robot::BodyVelocity;

/// Where the flags of `run`, `batch`, `sweep` and `rehearse` stand in their `--help` (a flag
/// shared between them keeps its place in each; `rehearse` moves `--trials`, `--out` and
/// `--robot` up, where they have always been).
mod order {
    pub const ARENA: usize = 10;
    pub const CONTROLLER: usize = 20;
    pub const MODEL: usize = 30;
    pub const ROBOT: usize = 40;
    pub const SCALE: usize = 50;
    pub const PARAM: usize = 60;
    pub const TRIALS: usize = 70;
    pub const SEED: usize = 80;
    pub const JOBS: usize = 90;
    pub const SHARD: usize = 100;
    pub const OUT: usize = 110;
    pub const RESUME: usize = 120;
}

/// The whole `cpt-arena` command line: one subcommand and its flags. Parse it with
/// [`Parser::parse`] and hand it to [`run()`].
// The help text is the explicit `about` below; `long_about = None` keeps this doc comment (and
// the one on `Command`) out of `--help`.
#[derive(Debug, Parser)]
#[command(
    name = "cpt-arena",
    version,
    about = "Chemical plume tracing arena: a Mecanum robot, a synthetic plume and a GP controller",
    long_about = None
)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands of `cpt-arena`, one variant per subcommand; each variant holds that
/// subcommand's flags and its doc comment is the subcommand's one-line help.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Drive the robot open loop and compare commanded with achieved motion.
    Drive(DriveArgs),
    /// Measure the robot as you would before real trials: PWM sweep and speed table.
    Calibrate(CalibrateArgs),
    /// What the loader inferred about a robot: `robot show`.
    Robot(RobotArgs),
    /// Run the synthetic plume of an arena and map what a MiCS5524 would read.
    Plume(PlumeArgs),
    /// Fit the robot's gas sensor to a log of the real one (`sensor fit`).
    Sensor(SensorArgs),
    /// Run one closed-loop trial and write trial.json, trajectory.csv and trajectory.svg.
    Run(RunArgs),
    /// Run many trials of one experiment (parallel, resumable, shardable).
    Batch(BatchArgs),
    /// Merge the shards of one batch (from `batch --shard I/K`).
    Merge(MergeArgs),
    /// Write a self-contained HTML view (replay) of a run, batch, sweep, rehearsal or tunnel.
    View(ViewArgs),
    /// Regression gate: is the candidate batch's success rate worse than the base's?
    Compare(CompareArgs),
    /// Sweep the displacement scale (and optionally one file parameter) on the same seeds.
    Sweep(SweepArgs),
    /// Rehearse the paper's robot experiment (GP, P-Moth, Casting) beside the paper's results.
    Rehearse(RehearseArgs),
    /// Gaussian-process regression: fit and predict.
    Gp(GpArgs),
    /// The paper's training pipeline: synthetic moths in the wind tunnel, or real recordings.
    Dataset(DatasetArgs),
    /// Train the GP controller's model from a training CSV.
    Train(TrainArgs),
    /// The paper's simulation experiment: moth-scale agents in the wind tunnel (figures 11-13).
    Tunnel(TunnelArgs),
}

impl Command {
    /// The `--jobs` the command was given, if it takes one and it was given.
    pub fn jobs(&self) -> Option<usize> {
        match self {
            Command::Batch(a) => a.batch.jobs,
            Command::Sweep(a) => a.batch.jobs,
            Command::Rehearse(a) => a.batch.jobs,
            Command::Tunnel(a) => a.jobs,
            _ => None,
        }
    }
}

/// Flags of `cpt-arena tunnel`.
#[derive(Debug, Args)]
pub struct TunnelArgs {
    /// Environments: open (A), obstacle (B) or both.
    #[arg(long, value_enum, default_value = "both")]
    pub env: TunnelEnvFlag,
    /// Trials per (environment, start, controller) cell [paper: 100].
    #[arg(long, default_value_t = 100)]
    pub trials: u64,
    /// What the agent senses: replay (the 9 x 5 array's record), mean (its mean map) or live
    /// (the synthetic plume at the agent).
    #[arg(long, default_value = "replay")]
    pub odour: cpt_arena::experiment::tunnel::OdourMode,
    /// How the agent executes the GP's three-frame displacement: moth-speed (a third per
    /// 0.07 s frame, at the moth's speed) or per-control-period (all of it within each frame).
    #[arg(long, value_enum, default_value = "moth-speed")]
    pub pace: PaceFlag,
    /// A real array record to replay, ENV=FILE (CSV of `frame,t_s,s00..s44`; repeatable).
    #[arg(long = "record", value_name = "ENV=FILE")]
    pub records: Vec<String>,
    /// GP model file (default: the shipped robots/moth-gp.json).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Master seed (every cell's trials and each environment's record).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only trials I, I+K, ... of every cell (shards numbered from 0); then `tunnel
    /// --merge DIR...` with the same flags writes the whole experiment and its table.
    #[arg(long)]
    pub shard: Option<ShardFlag>,
    /// Merge these shard directories (of `tunnel --shard`) into --out, then write the table.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub merge: Vec<PathBuf>,
    /// Train K models through the paper's pipeline (dataset synth + train in
    /// arenas/tunnel-open.toml, seeds derived from --seed) and run every cell with each: the
    /// table gives the median, quartiles and range over the draws (instead of --model).
    #[arg(long, value_name = "K", conflicts_with_all = ["model", "shard", "merge", "models"])]
    pub training_draws: Option<usize>,
    /// Run every cell with each model of this folder (every *.json, in name order: your own
    /// training runs, or resamples of real recordings) instead of --model; the table gives the
    /// median, quartiles and range over them, as with --training-draws.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["model", "shard", "merge"])]
    pub models: Option<PathBuf>,
    /// With --training-draws: each draw's rows enter with their mirror images (the default);
    /// `--mirror=false` is the paper's literal procedure.
    #[arg(long, default_value_t = DEFAULT_MIRROR, num_args = 0..=1, default_missing_value = "true",
          action = clap::ArgAction::Set, value_name = "BOOL", requires = "training_draws")]
    pub mirror: bool,
    /// Output directory: ENV/startK/CONTROLLER batches, ENV/array.csv, table.csv,
    /// summary.json, tunnel.svg (with --training-draws: draws/drawK/ per draw).
    #[arg(long)]
    pub out: PathBuf,
}

/// What `tunnel --pace` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PaceFlag {
    /// Over the three frames the displacement spans (the moth's speed).
    MothSpeed,
    /// Within one control period.
    PerControlPeriod,
}

/// What `tunnel --env` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TunnelEnvFlag {
    /// Environment A, the open tunnel.
    Open,
    /// Environment B, with the cylinder.
    Obstacle,
    /// Both.
    Both,
}

/// The robot and the GP controller's model: `--model`, `--robot` (`run`, `batch`, `sweep`,
/// `rehearse`).
#[derive(Debug, Args)]
pub struct SetupFlags {
    /// GP model file (gp controller; default: the shipped robots/moth-gp.json).
    #[arg(long, display_order = order::MODEL)]
    pub model: Option<PathBuf>,
    /// Robot URDF (with its TOML beside it) or robot TOML.
    #[arg(long, default_value = DEFAULT_ROBOT, display_order = order::ROBOT)]
    pub robot: PathBuf,
}

/// The body: `--agent` (`run`, `batch`, `sweep`).
#[derive(Debug, Args)]
pub struct AgentFlag {
    /// Body: robot (the Mecanum robot of --robot) or point (the moth-scale point agent: the
    /// paper's moth geometry, displacement scale 1 unless --scale; it fits the wind tunnel)
    #[arg(long, value_enum, default_value = "robot", display_order = order::ROBOT + 1)]
    pub agent: AgentKind,
}

/// What `--agent` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AgentKind {
    /// The Mecanum robot.
    Robot,
    /// The moth-scale point agent.
    Point,
}

/// One displacement scale: `--scale` (`run`, `batch`, `rehearse`; `sweep` takes a list).
#[derive(Debug, Args)]
pub struct ScaleFlag {
    /// Displacement scale (robot metres per moth metre); default: the robot file's.
    #[arg(long, allow_hyphen_values = true, display_order = order::SCALE)]
    pub scale: Option<f64>,
}

/// The flags of every subcommand that runs batches of trials (`batch`, `sweep`, `rehearse`):
/// the robot and model, `--trials`, `--seed` and `--jobs`. Each subcommand words `--trials`
/// and `--seed` for what they mean there.
#[derive(Debug, Args)]
pub struct BatchFlags {
    /// The robot and the GP model.
    #[command(flatten)]
    pub setup: SetupFlags,
    /// Number of trials (indices 0 .. N-1).
    #[arg(long, display_order = order::TRIALS)]
    pub trials: u64,
    /// Master seed: trial i's seeds derive from (seed, i) alone.
    #[arg(long, default_value_t = 0, display_order = order::SEED)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, display_order = order::JOBS)]
    pub jobs: Option<usize>,
}

/// What `--controller` names: a built-in controller, or `external` (a program of `--exec` or
/// `--connect`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerArg {
    /// A built-in controller.
    Builtin(ControllerKind),
    /// An external program.
    External,
}

impl std::str::FromStr for ControllerArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "external" {
            return Ok(ControllerArg::External);
        }
        s.parse().map(ControllerArg::Builtin).map_err(|_| {
            format!(
                "unknown controller `{s}` (choose one of {}, external)",
                ControllerKind::ALL.map(|k| k.as_str()).join(", ")
            )
        })
    }
}

/// The external controller program and how it is run: `--exec` or `--connect`, `--realtime`,
/// `--link-latency`, `--reply-timeout`, `--start-timeout`, `--fresh-process` (`run`, `batch`,
/// `sweep` with `--controller external`; `rehearse`, where a program is one more contender).
#[derive(Debug, Args)]
#[command(
    next_help_heading = "External controller program (--controller external; in rehearse, one more contender)"
)]
pub struct ExternalFlags {
    /// The program to start, a command line without a shell (quotes group words); it speaks
    /// JSON Lines on its stdin/stdout (docs/FORMATS.md, "External controller protocol").
    #[arg(long, value_name = "'CMD ARGS'", conflicts_with = "connect")]
    pub exec: Option<String>,
    /// A program already listening on HOST:PORT (TCP); one connection per worker.
    #[arg(long, value_name = "HOST:PORT")]
    pub connect: Option<String>,
    /// Keep pace with the wall clock (a program that times itself); commands then reach the
    /// body after the link latency and the program's reply time. Not reproducible.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: the link's one-way delay, s [paper 6.1: about 0.02 s over Bluetooth].
    #[arg(long, value_name = "S", requires = "realtime")]
    pub link_latency: Option<f64>,
    /// Seconds the program may take to answer one `samples` message before the trial ends as
    /// controller_error.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub reply_timeout: f64,
    /// Seconds the program may take to answer its first `samples` after a `hello` (loading a
    /// model, say).
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub start_timeout: f64,
    /// Start a fresh program for every trial (default: one per worker, reused through `reset`).
    #[arg(long)]
    pub fresh_process: bool,
}

/// Flags of `cpt-arena run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Arena file (TOML).
    #[arg(long, display_order = order::ARENA)]
    pub arena: PathBuf,
    /// Controller: gp, pmoth, casting, random, upwind (blind, a control), or external (a program:
    /// --exec or --connect).
    #[arg(long, display_order = order::CONTROLLER)]
    pub controller: ControllerArg,
    /// The robot and the GP model.
    #[command(flatten)]
    pub setup: SetupFlags,
    /// The displacement scale.
    #[command(flatten)]
    pub scale: ScaleFlag,
    /// Master seed; the trial's seeds derive from (seed, trial 0), like trial 0 of a batch.
    #[arg(long, default_value_t = 0, display_order = order::SEED)]
    pub seed: u64,
    /// The body.
    #[command(flatten)]
    pub agent: AgentFlag,
    /// Output directory (created if needed).
    #[arg(long, display_order = order::OUT)]
    pub out: PathBuf,
    /// The external program.
    #[command(flatten)]
    pub external: ExternalFlags,
}

/// Flags of `cpt-arena batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Arena file (TOML).
    #[arg(long, display_order = order::ARENA)]
    pub arena: PathBuf,
    /// Controller: gp, pmoth, casting, random, upwind (blind, a control), or external (a program:
    /// --exec or --connect).
    #[arg(long, display_order = order::CONTROLLER)]
    pub controller: ControllerArg,
    /// The displacement scale.
    #[command(flatten)]
    pub scale: ScaleFlag,
    /// The robot and model, `--trials`, `--seed`, `--jobs`.
    #[command(flatten)]
    pub batch: BatchFlags,
    /// Run only trials I, I+K, I+2K, ... (shards numbered from 0); merge them with `merge`.
    /// `slurm`: the shard of this task of a SLURM job array (SLURM_ARRAY_TASK_ID of
    /// SLURM_ARRAY_TASK_COUNT), which is also taken when --shard is left out inside a job array.
    #[arg(long, display_order = order::SHARD, value_name = "I/K|slurm")]
    pub shard: Option<ShardFlag>,
    /// The body.
    #[command(flatten)]
    pub agent: AgentFlag,
    /// Output directory.
    #[arg(long, display_order = order::OUT)]
    pub out: PathBuf,
    /// Continue an interrupted batch in --out: keep its finished trials, run the rest.
    #[arg(long, display_order = order::RESUME)]
    pub resume: bool,
    /// Keep every trial's replay (filament snapshots, samples, commands) in --out/replays/ for
    /// `cpt-arena view` (at most 2 MB per 300 s trial).
    #[arg(long)]
    pub record: bool,
    /// The external program.
    #[command(flatten)]
    pub external: ExternalFlags,
}

/// Flags of `cpt-arena sweep`.
#[derive(Debug, Args)]
// `mut_arg` moves the argument it changes to the end of the definition order, which the usage
// line follows: `--out` is moved after `--trials` again.
#[command(
    mut_arg("trials", |a| a.help("Trials per point (the same seeds at every point)")),
    mut_arg("seed", |a| a.help("Master seed")),
    mut_arg("out", |a| a),
)]
pub struct SweepArgs {
    /// Arena file (TOML).
    #[arg(long, display_order = order::ARENA)]
    pub arena: PathBuf,
    /// Controller: gp, pmoth, casting, random, upwind (blind, a control), or external (a program:
    /// --exec or --connect).
    #[arg(long, display_order = order::CONTROLLER)]
    pub controller: ControllerArg,
    /// Displacement scales to sweep, comma-separated (default: the robot file's).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        display_order = order::SCALE
    )]
    pub scale: Vec<f64>,
    /// A file parameter to sweep too: robot.KEY=V1,V2,... or arena.KEY=V1,V2,...
    #[arg(long, display_order = order::PARAM)]
    pub param: Option<Param>,
    /// What chooses the best point: `rate` (the highest success rate, ties broken by the
    /// shorter median time to source), `time` (the shortest median time to source among points
    /// with a success), or `both` (the shortest time among the points whose rate is not
    /// significantly below the best's: McNemar on the same seeds, alpha 0.05).
    #[arg(long, default_value = "rate", display_order = order::PARAM + 1)]
    pub objective: cpt_arena::experiment::sweep::Objective,
    /// The robot and model, `--trials` (per point), `--seed`, `--jobs`.
    #[command(flatten)]
    pub batch: BatchFlags,
    /// Run only trials I, I+K, I+2K, ... of every point (shards numbered from 0); then `sweep
    /// --merge DIR...` with the same flags writes the whole sweep and its table. `slurm`: the
    /// shard of this task of a SLURM job array, also taken when --shard is left out inside one.
    #[arg(long, display_order = order::SHARD, value_name = "I/K|slurm")]
    pub shard: Option<ShardFlag>,
    /// Merge these shard directories (each from `sweep --shard`, on the same flags) into --out,
    /// then write the table.
    #[arg(long, num_args = 1.., value_name = "DIR", conflicts_with = "shard",
          display_order = order::SHARD + 1)]
    pub merge: Vec<PathBuf>,
    /// The body.
    #[command(flatten)]
    pub agent: AgentFlag,
    /// Output directory.
    #[arg(long, display_order = order::OUT)]
    pub out: PathBuf,
    /// The external program.
    #[command(flatten)]
    pub external: ExternalFlags,
}

/// Flags of `cpt-arena rehearse`.
#[derive(Debug, Args)]
#[command(
    mut_arg("trials", |a| a
        .help("Trials per controller (the paper ran 20 on the real robot)")
        .default_value("20")
        .required(false)
        .display_order(order::ARENA + 1)),
    mut_arg("robot", |a| a.display_order(order::ARENA + 3)),
    mut_arg("model", |a| a.help("GP model file (default: the shipped robots/moth-gp.json)")),
    mut_arg("seed", |a| a.help("Master seed (every controller faces the same plumes)")),
)]
pub struct RehearseArgs {
    /// Arena file (TOML).
    #[arg(long, default_value = "arenas/robot-open.toml", display_order = order::ARENA)]
    pub arena: PathBuf,
    /// Output directory (one batch per controller inside; finished batches are reused).
    #[arg(long, default_value = "rehearsal", display_order = order::ARENA + 2)]
    pub out: PathBuf,
    /// The displacement scale.
    #[command(flatten)]
    pub scale: ScaleFlag,
    /// The robot and model, `--trials` (per controller), `--seed`, `--jobs`.
    #[command(flatten)]
    pub batch: BatchFlags,
    /// An external program rehearsed as one more contender (`--out/external`).
    #[command(flatten)]
    pub external: ExternalFlags,
    /// Train K models through the paper's pipeline (dataset synth + train in
    /// arenas/tunnel-open.toml, seeds derived from --seed) and rehearse with each: the table
    /// gives every controller's median, quartiles and range over the draws (instead of --model).
    #[arg(long, value_name = "K", conflicts_with_all = ["model", "models"])]
    pub training_draws: Option<usize>,
    /// Rehearse with each model of this folder (every *.json, in name order) instead of
    /// --model: the table gives every controller's median, quartiles and range over them.
    #[arg(long, value_name = "DIR", conflicts_with = "model")]
    pub models: Option<PathBuf>,
    /// With --training-draws: each draw's rows enter with their mirror images (the default);
    /// `--mirror=false` is the paper's literal procedure.
    #[arg(long, default_value_t = DEFAULT_MIRROR, num_args = 0..=1, default_missing_value = "true",
          action = clap::ArgAction::Set, value_name = "BOOL", requires = "training_draws")]
    pub mirror: bool,
    /// Run two controls on the same seeds beside the contenders (the default): a blind upwind
    /// drive (`--out/upwind`) and the GP with a source that releases nothing
    /// (`--out/gp-no-odour`), so the table shows how much of each rate the odour earns.
    /// `--controls=false` runs the contenders only; not with --training-draws.
    #[arg(long, default_value_t = true, num_args = 0..=1, default_missing_value = "true",
          action = clap::ArgAction::Set, value_name = "BOOL", conflicts_with_all = ["training_draws", "models"])]
    pub controls: bool,
    /// Your real trials to hold the simulated rates against (TOML: `name`, then per controller
    /// `[[controller]]` with `name`, `successes`, `trials`, optional `times_to_source_s`; see
    /// docs/FORMATS.md). Without it: the paper's real robot in the paper's arena, nothing
    /// elsewhere.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
}

/// Flags of `cpt-arena drive`.
#[derive(Debug, Args)]
pub struct DriveArgs {
    /// Arena file (TOML).
    #[arg(long)]
    pub arena: PathBuf,
    /// Robot URDF (with its TOML beside it) or robot TOML.
    #[arg(long, default_value = DEFAULT_ROBOT)]
    pub robot: PathBuf,
    /// Body-frame command VX,VY,WZ in m/s, m/s, rad/s (x forward, y left).
    #[arg(long, value_parser = parse_velocity, allow_hyphen_values = true)]
    pub velocity: BodyVelocity,
    /// How long to drive, s.
    #[arg(long)]
    pub duration: f64,
    /// Index of the arena's start pose to start from.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `cpt-arena calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Robot URDF (with its TOML beside it) or robot TOML.
    #[arg(long, default_value = DEFAULT_ROBOT)]
    pub robot: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also measure each wheel on its own (the robot lifted, each wheel's speed at every PWM
    /// count of the `[calibration]` table) and print the `per_wheel_rad_s` rows to paste into
    /// the table, so that the feedforward loop inverts each wheel's own motor.
    #[arg(long)]
    pub per_wheel: bool,
}

/// `cpt-arena robot`: its subcommands.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// `show`: everything the loader inferred, with where each value came from.
    #[command(subcommand)]
    pub command: RobotCommand,
}

/// The subcommands of `cpt-arena robot`.
#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Everything the loader inferred (chassis, footprint, wheels, sensor, mass, inertia), with
    /// where each value came from, and a top-view drawing.
    Show(RobotShowArgs),
    /// Fit each wheel's gain, the motor lag and the slip scale to camera-tracked open-loop
    /// drives of the real robot; write [motor] and [wheels] tables.
    Fit(RobotFitArgs),
}

/// Flags of `cpt-arena robot fit`.
#[derive(Debug, Args)]
pub struct RobotFitArgs {
    /// The track: CSV with the header [drive,]t_s,x_m,y_m,heading_rad and the command sent,
    /// pwm_fl,pwm_fr,pwm_rl,pwm_rr or vx_mps,vy_mps,wz_radps (held until the next row); each
    /// drive starts at rest at its first row.
    #[arg(long)]
    pub track: PathBuf,
    /// Robot URDF (with its TOML beside it) or robot TOML: the start of the fit and everything
    /// it does not fit.
    #[arg(long, default_value = DEFAULT_ROBOT)]
    pub robot: PathBuf,
    /// The fitted [motor] and [wheels] tables to write (.toml); the fit in full goes to the
    /// .json beside it, the tracked against the fitted poses to the .svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// Flags of `cpt-arena robot show`.
#[derive(Debug, Args)]
pub struct RobotShowArgs {
    /// Robot URDF (with its TOML beside it) or robot TOML.
    #[arg(long, default_value = DEFAULT_ROBOT)]
    pub robot: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write a top view (footprint, wheels with their rollers' direction, sensor, centre of
    /// mass) to this SVG file.
    #[arg(long)]
    pub svg: Option<PathBuf>,
}

/// Flags of `cpt-arena plume`: the plume map's, or the subcommand `fit` with its own (the two
/// exclude each other; the map's required flags are required only without a subcommand).
#[derive(Debug, Clone, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct PlumeArgs {
    /// `fit`: fit the plume to a sensor log. Without it, map the plume (the flags below).
    #[command(subcommand)]
    pub command: Option<PlumeCommand>,
    /// Arena file (TOML).
    #[arg(long, required = true)]
    pub arena: Option<PathBuf>,
    /// Simulated duration, s.
    #[arg(long, allow_negative_numbers = true, required = true)]
    pub duration: Option<f64>,
    /// A probe position "X,Y" in metres (repeatable). Default: the arena's first start pose.
    #[arg(long = "probe", value_name = "X,Y", allow_negative_numbers = true)]
    pub probes: Vec<String>,
    /// Output directory (created if missing).
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Seed of the plume and of the sensors' noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Grid cells along the field's longer side (the other side gets cells of the same size).
    #[arg(long, default_value_t = 24)]
    pub grid: usize,
    /// Rise above the recent minimum that counts as a detection, V.
    #[arg(long, default_value_t = 0.05)]
    pub threshold_v: f64,
    /// Window of the recent minimum of the edge detector, s.
    #[arg(long, default_value_t = 0.5)]
    pub window_s: f64,
    /// Sensor parameters (TOML, the fields of a `[sensor]` table); default docs/MODELS.md 5.
    #[arg(long)]
    pub sensor: Option<PathBuf>,
}

/// `cpt-arena sensor`: its subcommands.
#[derive(Debug, Args)]
pub struct SensorArgs {
    /// `fit`: fit baseline, noise, rise and decay to a log of the real sensor.
    #[command(subcommand)]
    pub command: SensorCommand,
}

/// The subcommands of `cpt-arena sensor`.
#[derive(Debug, Subcommand)]
pub enum SensorCommand {
    /// Fit the robot's MiCS5524 (baseline, noise, rise, decay) to a log of the real sensor at
    /// one fixed point, in clean air and with the valve's puffs; write a [sensor] table.
    Fit(SensorFitArgs),
}

/// Flags of `cpt-arena sensor fit`.
#[derive(Debug, Clone, Args)]
pub struct SensorFitArgs {
    /// The sensor log: CSV with the header t_s,volts (s, V; x_m,y_m allowed if constant), one
    /// row per sample at one fixed point, clean air first.
    #[arg(long)]
    pub log: PathBuf,
    /// The valve log: CSV with the header t_s,open (s on the log's clock, 1 or 0: the valve's
    /// state from each row on). Without it the log must be clean air, and only the baseline
    /// and the noise are fitted.
    #[arg(long)]
    pub valve: Option<PathBuf>,
    /// Robot URDF (with its TOML beside it) or robot TOML: its [sensor] is the start and gives
    /// the breakout's divider and the ADC.
    #[arg(long, default_value = DEFAULT_ROBOT)]
    pub robot: PathBuf,
    /// The fitted [sensor] table to write (.toml); the fit in full goes to the .json beside it,
    /// the log against the fitted sensor to the .svg.
    #[arg(long)]
    pub out: PathBuf,
}
/// The subcommands of `cpt-arena plume`.
#[derive(Debug, Clone, Subcommand)]
pub enum PlumeCommand {
    /// Fit the plume's meander and dispersion to a log of a sensor at fixed points of a room.
    Fit(PlumeFitArgs),
}

/// Flags of `cpt-arena plume fit`.
#[derive(Debug, Clone, Args)]
pub struct PlumeFitArgs {
    /// The sensor log: CSV with the header t_s,x_m,y_m,volts (s on the valve's clock, the
    /// sensor's position in m, its reading in V), one row per sample, a few fixed points.
    #[arg(long)]
    pub log: PathBuf,
    /// Arena file (TOML) of the room: field, source, fan, valve, obstacles and the starting
    /// [plume] table.
    #[arg(long)]
    pub arena: PathBuf,
    /// The fitted [plume] table to write (.toml); the fit in full goes to the .json beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// A parameter to fit (repeatable): meander_std_mps, meander_omega_radps,
    /// cluster_velocity_std_mps or diffusivity_m2ps. Default: the meander's standard deviation
    /// and the arena's relative dispersion.
    #[arg(long = "param", value_name = "NAME")]
    pub params: Vec<String>,
    /// Simulated runs (seeds 1..=N) averaged per evaluation [default: 2].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Most evaluations of the objective (each simulates the log's span per seed) [default: 60].
    #[arg(long)]
    pub max_evaluations: Option<usize>,
    /// The simulated sensor (TOML, the fields of a `[sensor]` table); default docs/MODELS.md 5.
    #[arg(long)]
    pub sensor: Option<PathBuf>,
}

/// Flags of `cpt-arena merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard directories (each from `batch --shard I/K`).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory for the merged batch.
    #[arg(long)]
    pub out: PathBuf,
}

/// Flags of `cpt-arena view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// A run, batch, sweep, rehearsal or tunnel directory.
    pub dir: PathBuf,
    /// The page to write (default DIR/view.html).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replay pages for this many trials of each outcome of a batch (the first by index).
    #[arg(long, default_value_t = 5)]
    pub replays: usize,
    /// A replay page for this trial of a batch too (repeatable).
    #[arg(long = "trial", value_name = "I")]
    pub trials: Vec<u64>,
}

/// Flags of `cpt-arena compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The base batch directory (with --plan: optional, its rate is the base rate).
    #[arg(required_unless_present = "plan")]
    pub base: Option<PathBuf>,
    /// The candidate batch directory (not with --plan).
    #[arg(required_unless_present = "plan", conflicts_with = "plan")]
    pub candidate: Option<PathBuf>,
    /// Plan a gate instead of running one: how many trials per batch detect a drop of
    /// --drop in the success rate at --alpha with --power (the base rate from BASE_DIR's
    /// summary or --rate).
    #[arg(long, requires = "drop")]
    pub plan: bool,
    /// With --plan: the drop to detect, as a rate difference (0.1 = ten points).
    #[arg(long, requires = "plan")]
    pub drop: Option<f64>,
    /// With --plan: the base success rate (0..1), when no BASE_DIR is given.
    #[arg(long, requires = "plan", conflicts_with = "base")]
    pub rate: Option<f64>,
    /// With --plan: the probability of detecting the drop when it is there.
    #[arg(long, default_value_t = 0.8, requires = "plan")]
    pub power: f64,
    /// Significance level of the one-sided test.
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Compare batches that ran in different arenas or with different robots.
    #[arg(long)]
    pub allow_different: bool,
    /// Compare a batch that has not finished (no summary.json, or fewer rows than trials):
    /// refused otherwise, since its rate is not the batch's.
    #[arg(long)]
    pub allow_partial: bool,
    /// Also write a JUnit XML report to FILE (one test case per compared batch or sweep point,
    /// a regression a failed case), the format CI servers display.
    #[arg(long, value_name = "FILE", conflicts_with = "plan")]
    pub junit: Option<PathBuf>,
}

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
    /// Extra optimiser starts, uniform in log space within the bounds (at most 1000).
    #[arg(long, default_value_t = 0,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=cpt_arena::gp::MAX_RESTARTS as u64))]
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

/// The paper's training pipeline: synthetic moths in the wind tunnel, or real recordings.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// The step to run: `synth` or `build`.
    #[command(subcommand)]
    pub command: DatasetCommand,
}

/// The subcommands of `cpt-arena dataset`.
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Run synthetic moths in a wind tunnel; write recordings, training.csv and summary.json.
    Synth(SynthArgs),
    /// Build training.csv (appendices A and B) from recordings made elsewhere.
    Build(BuildArgs),
}

/// Flags of `cpt-arena dataset synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Wind-tunnel arena with a `[sensor_array]` table (arenas/tunnel-open.toml).
    #[arg(long)]
    pub arena: PathBuf,
    /// Output directory: recordings/*.csv (+ .json), training.csv, summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Moths [paper: 10].
    #[arg(long, default_value_t = 10)]
    pub moths: usize,
    /// Trials per moth [paper: 2].
    #[arg(long, default_value_t = 2)]
    pub trials_per_moth: usize,
    /// Master seed (moths, plumes, sensor noise, trial choice, row cap).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training rows kept at most (a seeded subsample beyond; the GP fit is O(N^3)).
    #[arg(long, default_value_t = DEFAULT_MAX_ROWS)]
    pub max_rows: usize,
    /// Each training row also enters as its mirror image about the wind axis (dy -> -dy); the
    /// row cap keeps pairs. `--mirror=false` is the paper's literal procedure.
    #[arg(long, default_value_t = DEFAULT_MIRROR, num_args = 0..=1, default_missing_value = "true",
          action = clap::ArgAction::Set, value_name = "BOOL")]
    pub mirror: bool,
}

/// Flags of `cpt-arena dataset build`.
#[derive(Debug, Args)]
pub struct BuildArgs {
    /// Directory of recording CSVs (frame,t_s,x_m,y_m,heading_rad,s00..; docs/FORMATS.md, "Recording CSV").
    #[arg(long)]
    pub recordings: PathBuf,
    /// The arena the recordings were made in (its `[sensor_array]` gives the sensor positions).
    #[arg(long)]
    pub arena: PathBuf,
    /// Training CSV to write (c0,c1,c2,c3,dx,dy).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the trial choice and of the row cap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training rows kept at most.
    #[arg(long, default_value_t = DEFAULT_MAX_ROWS)]
    pub max_rows: usize,
    /// Each training row also enters as its mirror image about the wind axis (dy -> -dy); the
    /// row cap keeps pairs. `--mirror=false` is the paper's literal procedure.
    #[arg(long, default_value_t = DEFAULT_MIRROR, num_args = 0..=1, default_missing_value = "true",
          action = clap::ArgAction::Set, value_name = "BOOL")]
    pub mirror: bool,
}

/// Train the controller's GP model from a training CSV.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Training CSV with header c0,c1,c2,c3,dx,dy (from `dataset synth` or `dataset build`).
    #[arg(
        long,
        required_unless_present = "bootstrap",
        conflicts_with = "bootstrap"
    )]
    pub data: Option<PathBuf>,
    /// Model file to write (JSON, the `gp` module's format); with --bootstrap, the folder of
    /// the K models (`model00.json`, ...), for `tunnel --models` and `rehearse --models`.
    #[arg(long)]
    pub out: PathBuf,
    /// Resample the recorded trials of --recordings with replacement K times and write one
    /// model per resample (dataset build + train on each): the training draw as a
    /// distribution, for real data.
    #[arg(long, value_name = "K", requires = "recordings")]
    pub bootstrap: Option<usize>,
    /// With --bootstrap: the folder of recording CSVs (as `dataset build --recordings`).
    #[arg(long, value_name = "DIR", requires = "bootstrap")]
    pub recordings: Option<PathBuf>,
    /// With --bootstrap: the arena the recordings were made in.
    #[arg(
        long,
        default_value = "arenas/tunnel-open.toml",
        requires = "bootstrap"
    )]
    pub arena: PathBuf,
    /// With --bootstrap: the seed of the resamples (and of each build's trial choice).
    #[arg(long, default_value_t = 1, requires = "bootstrap")]
    pub seed: u64,
    /// With --bootstrap: training rows kept at most per model.
    #[arg(long, default_value_t = DEFAULT_MAX_ROWS, requires = "bootstrap")]
    pub max_rows: usize,
    /// Add each row's mirror image about the wind axis (dy -> -dy) before fitting, for a training
    /// CSV built without (`dataset build --mirror=false`, or made elsewhere). A CSV whose rows are
    /// already mirror pairs is refused.
    #[arg(long)]
    pub mirror: bool,
}

fn parse_velocity(s: &str) -> Result<BodyVelocity, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected VX,VY,WZ (three numbers separated by commas), got `{s}`"
        ));
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .map_err(|_| format!("`{p}` is not a number"))?;
        if !slot.is_finite() {
            return Err(format!("`{p}` is not a finite number"));
        }
    }
    Ok(BodyVelocity::new(v[0], v[1], v[2]))
}
