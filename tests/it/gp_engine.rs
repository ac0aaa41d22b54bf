//! The GP engine through its public API: bad data, persistence, determinism, sampling.
use std::path::Path;

use cpt_arena::gp::{FitOptions, GpError, GpModel, Kernel, io};
use faer::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/gp")
        .join(name)
}

fn small() -> (Vec<f64>, usize, Vec<f64>) {
    io::read_training_csv(&fixture("small_train.csv")).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn nan_in_data_is_an_error_naming_row_and_column() {
    let (mut x, d, y) = small();
    x[5 * d + 2] = f64::NAN;
    let e = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap_err();
    assert!(
        matches!(&e, GpError::NotFinite { line: 5, column, .. } if column == "c2"),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "t.csv",
        "c0,c1,c2,c3,dx,dy\n1,2,3,4,0.1,0.2\n1,2,NaN,4,0.1,0.2\n",
    );
    let e = io::read_training_csv(&p).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("line 3") && msg.contains("c2") && msg.contains("NaN"),
        "{msg}"
    );
    let p = write(dir.path(), "t2.csv", "c0,c1,c2,c3,dx,dy\n1,2,x,4,0.1,0.2\n");
    assert!(
        io::read_training_csv(&p)
            .unwrap_err()
            .to_string()
            .contains("\"x\"")
    );
}

#[test]
fn too_few_rows_is_an_error() {
    let (x, d, y) = small();
    let e = GpModel::fit(&x[..2 * d], d, &y[..4], &FitOptions::default()).unwrap_err();
    assert!(matches!(e, GpError::TooFewRows { rows: 2, min: 3 }), "{e}");
    let e = GpModel::fit(&[], d, &[], &FitOptions::default()).unwrap_err();
    assert!(matches!(e, GpError::TooFewRows { rows: 0, .. }), "{e}");
}

#[test]
fn wrong_column_count_and_header_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "a.csv",
        "c0,c1,c2,c3,dx,dy\n1,2,3,4,0.1,0.2\n1,2,3,0.1,0.2\n",
    );
    let e = io::read_training_csv(&p).unwrap_err();
    assert!(
        matches!(
            e,
            GpError::ColumnCount {
                line: 3,
                found: 5,
                expected: 6,
                ..
            }
        ),
        "{e}"
    );
    let p = write(dir.path(), "b.csv", "c0,c1,c2,c3,dy,dx\n1,2,3,4,0.1,0.2\n");
    let e = io::read_training_csv(&p).unwrap_err();
    assert!(e.to_string().contains("expected c0,c1,c2,c3,dx,dy"), "{e}");
    // a query file must have the model's input count
    let p = write(dir.path(), "q.csv", "c0,c1,c2\n1,2,3\n");
    let e = io::read_inputs_csv(&p, 4).unwrap_err();
    assert!(e.to_string().contains("expected c0,c1,c2,c3"), "{e}");
    // in memory: outputs that do not match the inputs
    let (x, d, y) = small();
    let e = GpModel::fit(&x, d, &y[..y.len() - 2], &FitOptions::default()).unwrap_err();
    assert!(matches!(e, GpError::Dimension { .. }), "{e}");
}

#[test]
fn constant_output_is_an_error() {
    let (x, d, mut y) = small();
    for r in y.chunks_exact_mut(2) {
        r[1] = 0.25;
    }
    let e = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap_err();
    assert!(
        matches!(&e, GpError::ConstantOutput { column, .. } if column == "dy"),
        "{e}"
    );
}

/// Duplicated rows are kept (repeated observations): the white-noise term (>= 1e-5) keeps K
/// positive definite, so the fit succeeds and predicts finite values.
#[test]
fn duplicated_rows_are_kept_and_fit() {
    let (mut x, d, mut y) = small();
    let n = x.len() / d;
    let xs = x[..10 * d].to_vec();
    let ys = y[..20].to_vec();
    x.extend_from_slice(&xs);
    y.extend_from_slice(&ys);
    // an exact duplicate of rows at the lowest noise bound: still positive definite
    let opts = FitOptions {
        optimize: false,
        initial: Some(Kernel::from_theta(&[0.0, 0.0, (1e-5f64).ln()]).unwrap()),
        ..FitOptions::default()
    };
    let m = GpModel::fit(&x, d, &y, &opts).unwrap();
    assert_eq!(m.n_train(), n + 10);
    let m2 = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    for model in [&m, &m2] {
        let p = model.predict(&x[..d]).unwrap();
        assert!(p.mean.iter().chain(&p.std).all(|v| v.is_finite()));
        assert!(model.log_marginal_likelihood().is_finite());
    }
}

/// A kernel whose K is singular in floating point (huge signal variance and length scale, noise
/// far below rounding: hyperparameters outside the fit bounds, given by hand) is rescued by
/// jitter, and the model says how much it added.
#[test]
fn jitter_escalation_reports_what_it_added() {
    let (x, d, y) = small();
    let opts = FitOptions {
        optimize: false,
        initial: Some(
            Kernel::from_theta(&[(1e12f64).ln(), (1e5f64).ln(), (1e-10f64).ln()]).unwrap(),
        ),
        ..FitOptions::default()
    };
    let m = GpModel::fit(&x, d, &y, &opts).unwrap();
    assert!(m.jitter() > 0.0, "expected jitter");
    assert!(m.jitter() <= 1e-4 * 1e12 * 1.000001);
    assert!(m.to_json().contains("\"jitter\""));
    let p = m.predict(&x[..d]).unwrap();
    assert!(p.mean.iter().chain(&p.std).all(|v| v.is_finite()));
}

#[test]
fn bad_queries_are_errors_not_panics() {
    let (x, d, y) = small();
    let m = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    assert!(matches!(
        m.predict(&[1.0, 2.0]),
        Err(GpError::Dimension { .. })
    ));
    assert!(matches!(
        m.predict(&[1.0, f64::NAN, 1.0, 1.0]),
        Err(GpError::NotFinite { .. })
    ));
    assert!(m.predict_batch(&[1.0; 7], Par::Seq).is_err());
    assert!(m.predict_batch(&[], Par::rayon(0)).unwrap().is_empty());
    assert!(m.log_marginal_likelihood_at(&[0.0], Par::Seq).is_err());
    assert!(Kernel::from_theta(&[0.0, 1.0]).is_err());
    // a scratch from another model (other N) is resized, not misused
    let other = GpModel::fit(&x[..10 * d], d, &y[..20], &FitOptions::default()).unwrap();
    let mut s = other.scratch();
    assert_eq!(
        m.predict_with(&x[..d], &mut s).unwrap(),
        m.predict(&x[..d]).unwrap()
    );
    assert_eq!(
        m.predict_fast_with(&x[..d], &mut s).unwrap(),
        m.predict(&x[..d]).unwrap()
    );
    assert!(Kernel::from_theta(&[0.0, f64::NAN, 1.0]).is_err());
}

#[test]
fn saved_model_loads_and_predicts_bit_identical_values() {
    let (x, d, y) = small();
    let opts = FitOptions {
        ard: true,
        restarts: 1,
        seed: 3,
        ..FitOptions::default()
    };
    let m = GpModel::fit(&x, d, &y, &opts).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.json");
    m.save(&p).unwrap();
    let l = GpModel::load(&p).unwrap();
    assert_eq!(l.kernel(), m.kernel());
    assert_eq!(l.to_json(), m.to_json());
    let q = io::read_inputs_csv(&fixture("small_query.csv"), 4).unwrap();
    let a = m.predict_batch(&q, Par::Seq).unwrap();
    let b = l.predict_batch(&q, Par::Seq).unwrap();
    let bits = |v: &[cpt_arena::gp::Prediction]| -> Vec<u64> {
        v.iter()
            .flat_map(|p| [p.mean[0], p.mean[1], p.std[0], p.std[1]])
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    for row in q.chunks_exact(4) {
        assert_eq!(m.predict(row).unwrap(), l.predict(row).unwrap());
    }
}

#[test]
fn newer_or_unknown_model_versions_are_refused() {
    let (x, d, y) = small();
    let m = GpModel::fit(
        &x,
        d,
        &y,
        &FitOptions {
            optimize: false,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let json = m.to_json();
    let dir = tempfile::tempdir().unwrap();
    let newer = json.replacen("\"version\": 1", "\"version\": 2", 1);
    let p = write(dir.path(), "v2.json", &newer);
    let e = GpModel::load(&p).unwrap_err();
    assert!(matches!(e, GpError::ModelVersion { .. }), "{e}");
    assert!(
        e.to_string().contains("format \"2\" is not supported"),
        "{e}"
    );
    let p = write(
        dir.path(),
        "other.json",
        "{\"format\": \"something\", \"version\": 1}",
    );
    assert!(
        GpModel::load(&p)
            .unwrap_err()
            .to_string()
            .contains("not a GP model file")
    );
    let p = write(dir.path(), "trunc.json", &json[..json.len() / 2]);
    assert!(matches!(
        GpModel::load(&p),
        Err(GpError::ModelFormat { .. })
    ));
}

#[test]
fn same_seed_same_model_bytes_and_restarts_depend_on_seed() {
    let (x, d, y) = small();
    let fit = |seed| {
        let o = FitOptions {
            restarts: 2,
            seed,
            ..FitOptions::default()
        };
        GpModel::fit(&x, d, &y, &o).unwrap()
    };
    let (a, b, c) = (fit(7), fit(7), fit(8));
    assert_eq!(a.to_json(), b.to_json());
    let starts = |m: &GpModel| {
        m.fit_report()
            .unwrap()
            .starts
            .iter()
            .map(|s| s.start_theta.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(starts(&a), starts(&b));
    assert_ne!(starts(&a)[1], starts(&c)[1]);
    assert_eq!(starts(&a)[0], Kernel::initial(4, false).theta());
}

#[test]
fn sampling_follows_the_predictive_distribution_and_the_callers_rng() {
    let (x, d, y) = small();
    let m = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    let q = &x[3 * d..4 * d];
    let p = m.predict(q).unwrap();
    let mut r1 = ChaCha8Rng::seed_from_u64(11);
    let mut r2 = ChaCha8Rng::seed_from_u64(11);
    let mut s = m.scratch();
    let n = 20_000;
    let mut sum = [0.0; 2];
    let mut sq = [0.0; 2];
    for _ in 0..n {
        let a = m.sample_with(q, &mut s, &mut r1).unwrap();
        assert_eq!(a, m.sample(q, &mut r2).unwrap());
        for o in 0..2 {
            sum[o] += a[o];
            sq[o] += a[o] * a[o];
        }
    }
    for o in 0..2 {
        let mean = sum[o] / n as f64;
        let sd = (sq[o] / n as f64 - mean * mean).sqrt();
        // 5 standard errors
        assert!(
            (mean - p.mean[o]).abs() < 5.0 * p.std[o] / (n as f64).sqrt(),
            "mean {mean} vs {}",
            p.mean[o]
        );
        assert!(
            (sd / p.std[o] - 1.0).abs() < 0.03,
            "sd {sd} vs {}",
            p.std[o]
        );
    }
}

/// The fast variance path on the benchmark data: the std error against the exact std, over 1000
/// held-out queries and 200 training inputs, stays within the guaranteed bound (1e-3 relative),
/// the fast std is never below the exact one, and the mean is the exact mean.
#[test]
fn fast_variance_error_is_measured_and_bounded() {
    let (x, d, y) = io::read_training_csv(&fixture("bench_train.csv")).unwrap();
    let q = io::read_inputs_csv(&fixture("bench_query.csv"), d).unwrap();
    let n = 800;
    let mut m = GpModel::fit(&x[..n * d], d, &y[..2 * n], &FitOptions::default()).unwrap();
    m.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let fast = m.fast_variance().unwrap();
    assert!(fast.error_bound() <= 1e-3 && fast.rank() < n);
    let mut s = m.scratch();
    let mut worst: f64 = 0.0;
    let mut ranks = 0;
    let queries: Vec<&[f64]> = q
        .chunks_exact(d)
        .chain(x.chunks_exact(d).take(200))
        .collect();
    for row in &queries {
        let e = m.predict_with(row, &mut s).unwrap();
        let f = m.predict_fast_with(row, &mut s).unwrap();
        ranks += s.last_fast_rank();
        assert_eq!(e.mean, f.mean);
        for o in 0..2 {
            let r = f.std[o] / e.std[o] - 1.0;
            assert!(r > -1e-9, "fast std below exact by {r:e}");
            worst = worst.max(r);
        }
    }
    eprintln!(
        "N = {n}: max relative std error {worst:.2e} (bound 1e-3), mean rank {} of {}",
        ranks / queries.len(),
        fast.rank()
    );
    assert!(worst <= 1e-3, "{worst:e}");
}

/// Trials run in parallel with rayon share one model (`Sync`), each with its own scratch and
/// RNG stream; results do not depend on the thread that computed them.
#[test]
fn parallel_trials_share_one_model_and_get_sequential_results() {
    use rayon::prelude::*;
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<GpModel>();
    let (x, d, y) = small();
    let mut m = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    m.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let q = io::read_inputs_csv(&fixture("small_query.csv"), 4).unwrap();
    let trial = |t: u64| -> Vec<u64> {
        let mut s = m.scratch();
        let mut rng = ChaCha8Rng::seed_from_u64(t);
        q.chunks_exact(d)
            .flat_map(|row| m.sample_with(row, &mut s, &mut rng).unwrap())
            .map(f64::to_bits)
            .collect()
    };
    let seq: Vec<_> = (0..16).map(trial).collect();
    let par: Vec<_> = (0..16).into_par_iter().map(trial).collect();
    assert_eq!(seq, par);
}

/// The input dimension is general: a two-input training file fits, saves and loads, and the
/// matrix and row-array entry points give the same model.
#[test]
fn input_dimension_is_general() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("c0,c1,dx,dy\n");
    for i in 0..30 {
        let (a, b) = (i as f64 * 0.1, (i as f64 * 0.37).sin());
        text += &format!("{a},{b},{},{}\n", (a + b).sin(), 0.5 * a - b * b);
    }
    let p = write(dir.path(), "d2.csv", &text);
    let (x, d, y) = io::read_training_csv(&p).unwrap();
    assert_eq!(d, 2);
    let opts = FitOptions {
        ard: true,
        ..FitOptions::default()
    };
    let m = GpModel::fit(&x, d, &y, &opts).unwrap();
    assert_eq!(m.kernel().length_scales.len(), 2);
    let mp = dir.path().join("m.json");
    m.save(&mp).unwrap();
    let l = GpModel::load(&mp).unwrap();
    assert_eq!(l.input_dim(), 2);
    assert_eq!(
        l.predict(&[0.3, 0.1]).unwrap(),
        m.predict(&[0.3, 0.1]).unwrap()
    );
    let xm = faer::Mat::from_fn(30, 2, |i, k| x[i * 2 + k]);
    let ym = faer::Mat::from_fn(30, 2, |i, k| y[i * 2 + k]);
    let mm = GpModel::fit_mat(xm.as_ref(), ym.as_ref(), &opts).unwrap();
    let rows: Vec<[f64; 2]> = x.chunks_exact(2).map(|r| [r[0], r[1]]).collect();
    let outs: Vec<[f64; 2]> = y.chunks_exact(2).map(|r| [r[0], r[1]]).collect();
    let mr = GpModel::fit_rows(&rows, &outs, &opts).unwrap();
    assert_eq!(mm.to_json(), m.to_json());
    assert_eq!(mr.to_json(), m.to_json());
}

/// The fast variance on the shipped model (1500 rows, a 15 mV length scale: most k* entries are
/// tiny, so the projection floor and the f32 storage are both at work): at queries near the
/// training inputs and far from them, the fast std is never below the exact one and at most
/// 1e-3 above it, and the mean is the exact mean.
#[test]
fn fast_variance_of_the_shipped_model_stays_within_its_bound() {
    use rand::RngExt;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut m = GpModel::load(&root.join("robots/moth-gp.json")).unwrap();
    m.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let x = m.train_inputs().to_vec();
    let d = m.input_dim();
    let n = x.len() / d;
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let queries: Vec<Vec<f64>> = (0..300)
        .map(|q| {
            let i = rng.random_range(0..n);
            // near a training input (within a few length scales), or anywhere in 0..1 V
            (0..d)
                .map(|k| {
                    if q % 3 == 2 {
                        rng.random_range(0.0..1.0)
                    } else {
                        x[i * d + k] + rng.random_range(-0.03..0.03)
                    }
                })
                .collect()
        })
        .collect();
    let mut s = m.scratch();
    let (mut worst, mut fast): (f64, usize) = (0.0, 0);
    for q in &queries {
        let e = m.predict_with(q, &mut s).unwrap();
        let f = m.predict_fast_with(q, &mut s).unwrap();
        fast += usize::from(s.last_fast_rank() > 0);
        assert_eq!(e.mean, f.mean);
        for o in 0..2 {
            let r = f.std[o] / e.std[o] - 1.0;
            assert!(r > -1e-12, "fast std below exact by {r:e} at {q:?}");
            worst = worst.max(r);
        }
    }
    assert!(worst <= 1e-3, "{worst:e}");
    // the low-rank path answered (not the exact fallback)
    assert!(fast >= 290, "{fast} of 300 by the fast path");
}
