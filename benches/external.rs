//! The external controller's overhead: a batch driven by the trivial Python program
//! (`examples/external/upwind.py`, walk upwind at 0.1 m/s) against the same batch driven by its
//! built-in equivalent (the same strategy as a Rust [`Controller`]), on the same seeds, timed
//! pair by pair in one run. The target (issue 21): the program's batch takes at most 1.5 x the
//! built-in's wall time.
//!
//! Run: `cargo bench --bench external [TRIALS ...]` (default batches of 200 and 1,000 trials; the
//! built-in on one thread per core, the program's batch on as many and on twice as many
//! workers). It also prints what one start of the program costs (paid once per worker) and the
//! round trip per control tick.
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use cpt_arena::controller::external::{ExternalSpec, Program};
use cpt_arena::controller::{Controller, ControllerSetup, Motion, Observation};
use cpt_arena::experiment::batch::{BatchOptions, Experiment, Shard, run_batch};
use cpt_arena::experiment::{BodySpec, Setup};
use cpt_arena::robot::BodyVelocity;
use rand_chacha::ChaCha8Rng;

/// What `upwind.py` does: upwind at `speed` m/s, whatever the odour.
struct Upwind {
    velocity: BodyVelocity,
}

impl Controller for Upwind {
    fn name(&self) -> &str {
        "upwind"
    }
    fn reset(&mut self, setup: &ControllerSetup, _rng: ChaCha8Rng) {
        // Upwind, in the wind frame x < 0.
        let [x, y] = setup.wind_to_body([-0.1, 0.0]);
        self.velocity = BodyVelocity::new(x, y, 0.0);
    }
    fn tick(&mut self, _obs: &Observation<'_>) -> Motion {
        Motion::new(self.velocity, "upwind")
    }
}

/// Pairs per batch size: this machine's run-to-run spread is wide (one pair of 200 trials gave
/// 1.43x, the next 1.89x), so the median of five.
const PAIRS: usize = 5;

fn time_batch(setup: &Setup, trials: u64, jobs: usize) -> (f64, f64, u64) {
    let dir = tempfile::tempdir().unwrap();
    let exp = Experiment::new(setup.inputs.clone(), 3, trials, Shard::WHOLE);
    let options = BatchOptions {
        jobs,
        resume: false,
        record: false,
    };
    let t0 = Instant::now();
    let s = run_batch(
        setup,
        &exp,
        dir.path(),
        &options,
        &mut (),
        &AtomicBool::new(false),
    )
    .unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let rows = std::fs::read_to_string(dir.path().join("trials.jsonl")).unwrap();
    let sim: f64 = rows
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["end_time_s"]
                .as_f64()
                .unwrap()
        })
        .sum();
    (wall, sim, s.successes)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena = root.join("arenas/robot-open.toml");
    let robot = root.join("robots/mecanum.urdf");
    // Batch sizes: the arguments, or the gate's 200 trials and a sweep point's 1,000.
    let mut sizes: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    if sizes.is_empty() {
        sizes = vec![200, 1000];
    }
    let builtin = Setup::builder(&arena)
        .robot(&robot)
        .custom("upwind", || {
            Box::new(Upwind {
                velocity: BodyVelocity::default(),
            })
        })
        .build()
        .unwrap();
    // The interpreter itself, not a launcher in front of it: pyenv's `python3` shim is a bash
    // script that runs several programs before Python starts (about 0.1 s per start here, a
    // quarter of a 200-trial batch), which is the launcher's cost, not the protocol's.
    let python = std::process::Command::new("python3")
        .args(["-c", "import sys; print(sys.executable)"])
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "python3".into());
    let program = format!(
        "{python} {}",
        root.join("examples/external/upwind.py").display()
    );
    let external = Setup::builder(&arena)
        .body(BodySpec::Robot(&robot))
        .program(ExternalSpec::new(Program::Exec(program.clone())))
        .build()
        .unwrap();
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    println!("robot-open, the built-in on --jobs {cores}, pairs timed in turn");
    println!("program: {program}");
    // What one start of the program costs (it exits at the end of its input): paid once per
    // worker, whatever the batch's size.
    let mut starts: Vec<f64> = (0..5)
        .map(|_| {
            let words: Vec<&str> = program.split(' ').collect();
            let t0 = Instant::now();
            std::process::Command::new(words[0])
                .args(&words[1..])
                .stdin(std::process::Stdio::null())
                .status()
                .unwrap();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    starts.sort_by(f64::total_cmp);
    println!("one start of the program: {:.3} s (median of 5)", starts[2]);
    // The program's batch on as many workers as cores, and on twice as many (a worker waiting on
    // its program's reply blocks in poll, so another could use the core meanwhile; measured
    // here it does not pay: the extra processes switch more).
    for &trials in &sizes {
        for jobs in [cores, 2 * cores] {
            println!("{trials} trials, external on --jobs {jobs}");
            println!(
                "pair  built-in s  external s  ratio  (simulated s, successes: built-in / external)"
            );
            let mut ratios = Vec::new();
            for pair in 0..PAIRS {
                let (wb, sb, kb) = time_batch(&builtin, trials, cores);
                let (we, se, ke) = time_batch(&external, trials, jobs);
                ratios.push(we / wb);
                println!(
                    "{pair:>4}  {wb:>10.2}  {we:>10.2}  {:>5.2}  ({sb:.0} / {se:.0} s, {kb} / {ke})",
                    we / wb
                );
                if pair == PAIRS - 1 && jobs == cores {
                    // per control tick of one worker, beyond the built-in's time
                    let ticks = sb / 0.4 / cores as f64;
                    println!(
                        "      per 0.4 s tick: built-in {:.0} us, the program's round trip {:.0} us (its start taken out)",
                        wb / ticks * 1e6,
                        (we - wb - starts[2]) / ticks * 1e6
                    );
                }
            }
            ratios.sort_by(f64::total_cmp);
            println!(
                "median ratio {:.2} (target: at most 1.5)",
                ratios[ratios.len() / 2]
            );
        }
    }
}
