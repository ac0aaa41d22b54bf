//! Agreement with scikit-learn 1.9.1 (fixtures made by tests/fixtures/gp/make_fixtures.py):
//! LML and gradient at fixed hyperparameters, optima, and predictions.
use std::path::{Path, PathBuf};

use cpt_arena::gp::{FitOptions, GpModel, Kernel, io};
use faer::Par;
use serde_json::Value;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/gp")
        .join(name)
}

fn reference() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixture("sklearn_reference.json")).unwrap())
        .unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn small_model(theta: &[f64]) -> GpModel {
    let (x, d, y) = io::read_training_csv(&fixture("small_train.csv")).unwrap();
    let opts = FitOptions {
        optimize: false,
        initial: Some(Kernel::from_theta(theta).unwrap()),
        ..FitOptions::default()
    };
    GpModel::fit(&x, d, &y, &opts).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn lml_and_gradient_match_sklearn_at_fixed_hyperparameters() {
    let r = reference();
    let mut worst_lml: f64 = 0.0;
    let mut worst_grad: f64 = 0.0;
    for case in r["lml"].as_array().unwrap() {
        let theta = floats(&case["theta"]);
        let model = small_model(&theta);
        let (lml, grad) = model.log_marginal_likelihood_at(&theta, Par::Seq).unwrap();
        let want = case["lml"].as_f64().unwrap();
        let want_g = floats(&case["gradient"]);
        worst_lml = worst_lml.max(rel(lml, want));
        let scale = want_g.iter().fold(1.0_f64, |m, g| m.max(g.abs()));
        for (g, w) in grad.iter().zip(&want_g) {
            worst_grad = worst_grad.max((g - w).abs() / scale);
        }
        // the model's own LML at its hyperparameters is the same number
        assert!(rel(model.log_marginal_likelihood(), want) < 1e-9);
    }
    eprintln!("worst relative LML error {worst_lml:e}, gradient {worst_grad:e}");
    assert!(worst_lml < 1e-9, "LML relative error {worst_lml:e}");
    assert!(worst_grad < 1e-8, "gradient relative error {worst_grad:e}");
}

#[test]
fn predictions_match_sklearn_at_fixed_hyperparameters() {
    let r = reference();
    let q = io::read_inputs_csv(&fixture("small_query.csv"), 4).unwrap();
    let mut worst: f64 = 0.0;
    for case in r["predictions"].as_array().unwrap() {
        let theta = floats(&case["theta"]);
        let model = small_model(&theta);
        let batch = model.predict_batch(&q, Par::Seq).unwrap();
        let mut scratch = model.scratch();
        for (j, row) in q.chunks_exact(4).enumerate() {
            let p = model.predict_with(row, &mut scratch).unwrap();
            for o in 0..2 {
                let m = case["mean"][j][o].as_f64().unwrap();
                let s = case["std"][j][o].as_f64().unwrap();
                for v in [
                    (p.mean[o], m),
                    (batch[j].mean[o], m),
                    (p.std[o], s),
                    (batch[j].std[o], s),
                ] {
                    worst = worst.max(rel(v.0, v.1));
                }
            }
        }
    }
    eprintln!("worst relative prediction error {worst:e}");
    assert!(worst < 1e-6, "prediction relative error {worst:e}");
}

#[test]
fn optimum_is_at_least_as_good_as_sklearn() {
    let r = reference();
    let (x, d, y) = io::read_training_csv(&fixture("small_train.csv")).unwrap();
    for case in r["optima"].as_array().unwrap() {
        let opts = FitOptions {
            ard: case["ard"].as_bool().unwrap(),
            restarts: case["restarts"].as_u64().unwrap() as usize,
            seed: 0,
            ..FitOptions::default()
        };
        let model = GpModel::fit(&x, d, &y, &opts).unwrap();
        let want = case["lml"].as_f64().unwrap();
        let got = model.log_marginal_likelihood();
        eprintln!(
            "ard {} restarts {}: LML {got} (sklearn {want}), theta {:?} (sklearn {:?})",
            opts.ard,
            opts.restarts,
            model.kernel().theta(),
            floats(&case["theta"])
        );
        assert!(
            got >= want - 1e-7 * want.abs(),
            "LML {got} < sklearn {want}"
        );
    }
}

#[test]
fn optimum_on_300_benchmark_rows_is_at_least_as_good_as_sklearn() {
    let r = reference();
    let (x, d, y) = io::read_training_csv(&fixture("bench_train.csv")).unwrap();
    let n = 300;
    let model = GpModel::fit(&x[..n * d], d, &y[..n * 2], &FitOptions::default()).unwrap();
    let case = &r["optima_bench300"];
    let want = case["lml"].as_f64().unwrap();
    let got = model.log_marginal_likelihood();
    eprintln!(
        "N = 300: LML {got} (sklearn {want}), theta {:?} (sklearn {:?})",
        model.kernel().theta(),
        floats(&case["theta"])
    );
    assert!(
        got >= want - 1e-7 * want.abs(),
        "LML {got} < sklearn {want}"
    );
}

/// Slow (about 10 s): the optimum at N = 500, 1000, 2000 of the benchmark data against the LML
/// scikit-learn reached in its timing runs. `cargo test --test it -- --ignored gp_sklearn::`
#[test]
#[ignore]
fn optimum_on_benchmark_sizes_is_at_least_as_good_as_sklearn() {
    let t: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("sklearn_timings.json")).unwrap())
            .unwrap();
    let (x, d, y) = io::read_training_csv(&fixture("bench_train.csv")).unwrap();
    for run in t["runs"].as_array().unwrap() {
        let n = run["n"].as_u64().unwrap() as usize;
        if n > 2000 {
            continue;
        }
        let opts = FitOptions {
            par: Par::rayon(0),
            ..FitOptions::default()
        };
        let model = GpModel::fit(&x[..n * d], d, &y[..n * 2], &opts).unwrap();
        let want = run["lml"].as_f64().unwrap();
        let got = model.log_marginal_likelihood();
        eprintln!("N = {n}: LML {got} (sklearn {want})");
        assert!(
            got >= want - 1e-7 * want.abs(),
            "N = {n}: LML {got} < sklearn {want}"
        );
    }
}
