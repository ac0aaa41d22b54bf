//! GP engine timings against scikit-learn 1.9.1 on the same machine and data
//! (`tests/fixtures/gp/sklearn_timings.json`, made by `make_fixtures.py --timings`).
//!
//! `cargo bench --bench gp` (all N) or `cargo bench --bench gp -- 500 1000` (chosen N).
//! Prints, per N: fit time, single exact prediction with std, the fast (low-rank) prediction
//! with its measured error, and a batch of 1000 with std, each with the ratio
//! sklearn time / our time (> 1: we are faster).
//!
//! Then the fit on the moths' own mirrored rows (`cargo bench --bench gp -- mirrored` for that
//! part alone): the shipped pipeline's recordings built with mirror images at N = 1500, 3000 and
//! 6000 rows, fitted here and by scikit-learn (`benches/sklearn_fit.py`, run in the same command
//! on the same CSV, with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset so OpenBLAS picks its best
//! kernel), side by side.
use std::path::Path;
use std::time::Instant;

use cpt_arena::gp::{FitOptions, GpModel, io};
use faer::Par;

fn best_of(k: usize, mut f: impl FnMut() -> f64) -> f64 {
    (0..k).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gp");
    let sk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sklearn_timings.json")).unwrap())
            .unwrap();
    let (x, d, y) = io::read_training_csv(&dir.join("bench_train.csv")).unwrap();
    let q = io::read_inputs_csv(&dir.join("bench_query.csv"), d).unwrap();
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let mirrored_only = std::env::args().any(|a| a == "mirrored");
    if !mirrored_only {
        engine_table(&sk, &x, d, &y, &q, &args);
    }
    if args.is_empty() {
        mirrored_fits();
    }
}

fn engine_table(sk: &serde_json::Value, x: &[f64], d: usize, y: &[f64], q: &[f64], args: &[usize]) {
    let sizes = if args.is_empty() {
        vec![500, 1000, 2000, 4000]
    } else {
        args.to_vec()
    };
    println!(
        "{:>5} | {:>22} | {:>9} | {:>24} | {:>26} | {:>18} | {:>13} {:>9} {:>8}",
        "N",
        "fit s (sk/ours)",
        "dLML",
        "single exact us (sk/ours)",
        "single fast us (sk/ours)",
        "batch1000 ms (sk/ours)",
        "rank avg/max",
        "max rel e",
        "prep s"
    );
    // the machine's matrix-multiply speed, for the batch (a triangular solve: N^2 b flops)
    let gemm_gflops = {
        let a = faer::Mat::<f64>::from_fn(2000, 2000, |i, j| ((i * 7 + j * 3) % 11) as f64);
        let b = faer::Mat::<f64>::from_fn(2000, 1000, |i, j| ((i + j) % 5) as f64);
        let s = best_of(3, || {
            let t0 = Instant::now();
            std::hint::black_box(&a * &b);
            t0.elapsed().as_secs_f64()
        });
        2.0 * 2000.0 * 2000.0 * 1000.0 / s / 1e9
    };
    println!("machine: faer GEMM 2000x2000 * 2000x1000 at {gemm_gflops:.0} GFLOP/s");
    for n in sizes {
        let Some(s) = sk["runs"].as_array().unwrap().iter().find(|r| r["n"] == n) else {
            eprintln!("no sklearn timing for N = {n}");
            continue;
        };
        let f = |k: &str| s[k].as_f64().unwrap();
        // GP_BENCH_SEQ=1: fit with Par::Seq (compare with faer's rayon parallelism)
        let fit_par = if std::env::var_os("GP_BENCH_SEQ").is_some() {
            Par::Seq
        } else {
            Par::rayon(0)
        };
        let opts = FitOptions {
            par: fit_par,
            ..FitOptions::default()
        };
        let t0 = Instant::now();
        let mut model = GpModel::fit(&x[..n * d], d, &y[..n * 2], &opts).unwrap();
        let fit_s = t0.elapsed().as_secs_f64();
        let d_lml = model.log_marginal_likelihood() - f("lml");
        let evals: u64 = model
            .fit_report()
            .unwrap()
            .starts
            .iter()
            .map(|s| s.evaluations)
            .sum();
        eprintln!(
            "N = {n}: fit {fit_s:.2} s, {evals} LML evaluations ({:.3} s each)",
            fit_s / evals as f64
        );

        // prediction timings: best of 3 rounds (the machine is shared)
        let mut scratch = model.scratch();
        let reps = if n <= 2000 { 200 } else { 50 };
        let single_s = best_of(3, || {
            let t0 = Instant::now();
            for row in q.chunks_exact(d).take(reps) {
                std::hint::black_box(model.predict_with(row, &mut scratch).unwrap());
            }
            t0.elapsed().as_secs_f64() / reps as f64
        });

        let mut exact = Vec::new();
        let batch_s = best_of(3, || {
            let t0 = Instant::now();
            exact = model.predict_batch(q, Par::rayon(0)).unwrap();
            t0.elapsed().as_secs_f64()
        });
        eprintln!(
            "N = {n}: batch of 1000 at {:.0} GFLOP/s (triangular solve N^2 b flops; GEMM {gemm_gflops:.0})",
            (n * n * 1000) as f64 / batch_s / 1e9
        );

        let t0 = Instant::now();
        model.prepare_fast_variance(1e-3, Par::rayon(0)).unwrap();
        let prep_s = t0.elapsed().as_secs_f64();
        let mut scratch = model.scratch();
        let mut ranks = 0usize;
        let mut fast = Vec::new();
        let fast_s = best_of(3, || {
            ranks = 0;
            let t0 = Instant::now();
            fast = q
                .chunks_exact(d)
                .map(|row| {
                    let p = model.predict_fast_with(row, &mut scratch).unwrap();
                    ranks += scratch.last_fast_rank();
                    p
                })
                .collect();
            t0.elapsed().as_secs_f64() / fast.len() as f64
        });
        let max_err = exact
            .iter()
            .zip(&fast)
            .flat_map(|(e, a)| (0..2).map(move |o| (a.std[o] / e.std[o] - 1.0).abs()))
            .fold(0.0, f64::max);
        let rank = format!(
            "{}/{}",
            ranks / fast.len(),
            model.fast_variance().unwrap().rank()
        );
        let sk_single = f("single_predict_std_s");
        println!(
            "{n:>5} | {:>7.2} / {:>6.2} = {:>5.1}x | {d_lml:>+9.1e} | {:>7.0} / {:>6.0} = {:>5.1}x | {:>7.0} / {:>6.1} = {:>6.1}x | {:>5.0} / {:>4.0} = {:>4.1}x | {rank:>13} {max_err:>9.1e} {prep_s:>8.2}",
            f("fit_s"),
            fit_s,
            f("fit_s") / fit_s,
            sk_single * 1e6,
            single_s * 1e6,
            sk_single / single_s,
            sk_single * 1e6,
            fast_s * 1e6,
            sk_single / fast_s,
            f("batch1000_predict_std_s") * 1e3,
            batch_s * 1e3,
            f("batch1000_predict_std_s") / batch_s,
        );
    }
}

/// Our fit against scikit-learn's on the moths' mirrored rows at N = 1500, 3000 and 6000.
fn mirrored_fits() {
    use cpt_arena::arena::Arena;
    use cpt_arena::dataset::{self, BuildOptions, SynthOptions};
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let arena_path = root.join("arenas/tunnel-open.toml");
    let arena = Arena::load(&arena_path).unwrap();
    let tmp = std::env::temp_dir().join(format!("cpt-arena-bench-gp-{}", std::process::id()));
    dataset::synth(&arena, &arena_path, &tmp, &SynthOptions::default()).unwrap();
    let recordings = dataset::read_recordings_dir(&tmp.join("recordings"), &arena).unwrap();
    println!();
    println!(
        "moths' mirrored rows (dataset synth seed 1, each row with its image), fit with all cores:"
    );
    println!(
        "{:>5} | {:>26} | {:>22} | {:>22}",
        "N", "fit s (sklearn/ours)", "LML sklearn / ours", "length scale sk / ours"
    );
    for n in [1500, 3000, 6000] {
        let opts = BuildOptions {
            max_rows: n,
            mirror: true,
            ..BuildOptions::default()
        };
        let built = dataset::build_training(&arena, &recordings, &opts).unwrap();
        let csv = tmp.join(format!("mirrored-{n}.csv"));
        std::fs::write(&csv, dataset::rows::training_csv(&built.rows)).unwrap();
        let (x, d, y) = io::read_training_csv(&csv).unwrap();
        let t0 = Instant::now();
        let model = GpModel::fit(
            &x,
            d,
            &y,
            &FitOptions {
                par: Par::rayon(0),
                ..FitOptions::default()
            },
        )
        .unwrap();
        let ours = t0.elapsed().as_secs_f64();
        let sk = std::process::Command::new("python3")
            .arg(root.join("benches/sklearn_fit.py"))
            .arg(&csv)
            .env_remove("OPENBLAS_CORETYPE")
            .env_remove("OPENBLAS_L2_SIZE")
            .output();
        let sk: Option<serde_json::Value> = sk
            .ok()
            .filter(|o| o.status.success())
            .and_then(|o| serde_json::from_slice(&o.stdout).ok());
        let ls = model.kernel().length_scales[0];
        match sk {
            Some(s) => {
                let fit = s["fit_s"].as_f64().unwrap();
                let sk_ls = s["theta"][1].as_f64().unwrap().exp();
                println!(
                    "{n:>5} | {fit:>8.2} / {ours:>6.2} = {:>5.1}x | {:>10.2} / {:>9.2} | {sk_ls:>10.4} / {ls:>9.4}",
                    fit / ours,
                    s["lml"].as_f64().unwrap(),
                    model.log_marginal_likelihood()
                );
            }
            None => println!(
                "{n:>5} | {:>8} / {ours:>6.2}          | scikit-learn not available (pip install scikit-learn==1.9.1)",
                "-"
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
