//! Unit tests of the maths: the analytic gradient against central differences, the kernel
//! parameter mapping, and the low-rank bound.
use faer::Par;
use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

fn data(n: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..n * d).map(|_| rng.random_range(0.0..3.0)).collect();
    let y: Vec<f64> = x
        .chunks_exact(d)
        .flat_map(|r| {
            let s: f64 = r.iter().sum();
            [
                s.sin() + 0.1 * rng.random_range(-1.0..1.0),
                (0.5 * r[0]).cos(),
            ]
        })
        .collect();
    (x, y)
}

fn fixed(x: &[f64], d: usize, y: &[f64], k: Kernel) -> GpModel {
    let opts = FitOptions {
        optimize: false,
        initial: Some(k),
        ..FitOptions::default()
    };
    GpModel::fit(x, d, y, &opts).unwrap()
}

#[test]
fn theta_round_trips_through_kernel() {
    let t = vec![0.3, -0.2, 1.0, -4.0];
    let k = Kernel::from_theta(&t).unwrap();
    assert_eq!(k.length_scales.len(), 2);
    for (a, b) in k.theta().iter().zip(&t) {
        assert!((a - b).abs() < 1e-15);
    }
}

#[test]
fn analytic_gradient_matches_central_differences() {
    let d = 3;
    let (x, y) = data(40, d, 3);
    for theta in [vec![0.2, -0.3, -2.0], vec![-0.5, 0.1, 0.4, -0.6, -3.0]] {
        let model = fixed(&x, d, &y, Kernel::from_theta(&theta).unwrap());
        let (_, g) = model.log_marginal_likelihood_at(&theta, Par::Seq).unwrap();
        for p in 0..theta.len() {
            let h = 1e-5;
            let mut tp = theta.clone();
            tp[p] += h;
            let mut tm = theta.clone();
            tm[p] -= h;
            let fp = model.log_marginal_likelihood_at(&tp, Par::Seq).unwrap().0;
            let fm = model.log_marginal_likelihood_at(&tm, Par::Seq).unwrap().0;
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - g[p]).abs() <= 1e-6 * g[p].abs().max(1.0),
                "theta {theta:?} p {p}: analytic {} vs finite difference {fd}",
                g[p]
            );
        }
    }
}

#[test]
fn low_rank_variance_respects_its_bound() {
    let d = 4;
    let (x, y) = data(300, d, 5);
    let mut model = fixed(&x, d, &y, Kernel::from_theta(&[0.5, 0.8, -2.5]).unwrap());
    model.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let fast = model.fast_variance().unwrap();
    assert!(fast.rank() < 300, "rank {}", fast.rank());
    assert!(fast.error_bound() <= 1e-3);
    let (q, _) = data(200, d, 6);
    let mut s = model.scratch();
    let mut worst: f64 = 0.0;
    for row in q.chunks_exact(d).chain(x.chunks_exact(d).take(50)) {
        let exact = model.predict_with(row, &mut s).unwrap();
        let approx = model.predict_fast_with(row, &mut s).unwrap();
        for o in 0..N_OUTPUTS {
            assert_eq!(exact.mean[o], approx.mean[o]);
            let e = approx.std[o] / exact.std[o] - 1.0;
            // never below the exact std (up to rounding), never beyond the bound
            assert!(e > -1e-9, "fast std below exact: {e:e}");
            worst = worst.max(e.abs());
        }
    }
    assert!(
        worst <= fast.error_bound() + 1e-9,
        "{worst:e} > {:e}",
        fast.error_bound()
    );
}

#[test]
fn leave_one_out_r2_matches_refitting_without_each_row() {
    let (x, y) = data(30, 2, 11);
    let k = Kernel {
        constant: 1.0,
        length_scales: vec![0.8],
        noise_level: 0.05,
    };
    let model = fixed(&x, 2, &y, k.clone());
    let loo = model.loo_r2().unwrap();
    // brute force: refit without row i at the same hyperparameters (and the same
    // normalisation, so that the held-out prediction is comparable)
    let (ym, ys) = model.normalisation();
    let mut res = [0.0; 2];
    let mut tot = [0.0; 2];
    for i in 0..30 {
        let keep: Vec<usize> = (0..30).filter(|&j| j != i).collect();
        let xi: Vec<f64> = keep
            .iter()
            .flat_map(|&j| x[2 * j..2 * j + 2].to_vec())
            .collect();
        let yi: Vec<f64> = keep
            .iter()
            .flat_map(|&j| y[2 * j..2 * j + 2].to_vec())
            .collect();
        let yn: Vec<f64> = yi
            .chunks_exact(2)
            .flat_map(|r| [(r[0] - ym[0]) / ys[0], (r[1] - ym[1]) / ys[1]])
            .collect();
        let opts = FitOptions {
            optimize: false,
            initial: Some(k.clone()),
            normalize_y: false,
            ..FitOptions::default()
        };
        let m = GpModel::fit(&xi, 2, &yn, &opts).unwrap();
        let p = m.predict(&x[2 * i..2 * i + 2]).unwrap();
        for o in 0..2 {
            let r = y[2 * i + o] - (ys[o] * p.mean[o] + ym[o]);
            res[o] += r * r;
        }
    }
    for o in 0..2 {
        let mean = (0..30).map(|i| y[2 * i + o]).sum::<f64>() / 30.0;
        tot[o] = (0..30).map(|i| (y[2 * i + o] - mean).powi(2)).sum();
        let want = 1.0 - res[o] / tot[o];
        assert!(
            (loo.outputs[o] - want).abs() < 1e-8,
            "output {o}: closed form {} against refits {want}",
            loo.outputs[o]
        );
    }
    // the first output is a smooth function of the inputs: well explained
    assert!(loo.outputs[0] > 0.5, "{loo:?}");
}

/// Leaving out pairs: each row of a training set followed by its mirror image (second output
/// negated) is scored with its twin left out too, as refits without each pair score it; a plain
/// leave-one-out, whose twin stays in with the same inputs, claims far more for the first output.
#[test]
fn leave_pairs_out_r2_matches_refitting_without_each_pair() {
    let (x0, y0) = data(15, 2, 12);
    let x: Vec<f64> = x0
        .chunks_exact(2)
        .flat_map(|r| [r[0], r[1], r[0], r[1]])
        .collect();
    let y: Vec<f64> = y0
        .chunks_exact(2)
        .flat_map(|r| [r[0], r[1], r[0], -r[1]])
        .collect();
    let k = Kernel {
        constant: 1.0,
        length_scales: vec![0.8],
        noise_level: 0.05,
    };
    let model = fixed(&x, 2, &y, k.clone());
    let pairs = model.loo_r2_blocks(2).unwrap();
    let (ym, ys) = model.normalisation();
    let mut res = [0.0; 2];
    for p in 0..15 {
        let keep: Vec<usize> = (0..30).filter(|&j| j / 2 != p).collect();
        let xi: Vec<f64> = keep
            .iter()
            .flat_map(|&j| [x[2 * j], x[2 * j + 1]])
            .collect();
        let yn: Vec<f64> = keep
            .iter()
            .flat_map(|&j| [(y[2 * j] - ym[0]) / ys[0], (y[2 * j + 1] - ym[1]) / ys[1]])
            .collect();
        let opts = FitOptions {
            optimize: false,
            initial: Some(k.clone()),
            normalize_y: false,
            ..FitOptions::default()
        };
        let m = GpModel::fit(&xi, 2, &yn, &opts).unwrap();
        for i in [2 * p, 2 * p + 1] {
            let pr = m.predict(&x[2 * i..2 * i + 2]).unwrap();
            for o in 0..2 {
                let r = y[2 * i + o] - (ys[o] * pr.mean[o] + ym[o]);
                res[o] += r * r;
            }
        }
    }
    for o in 0..2 {
        let mean = (0..30).map(|i| y[2 * i + o]).sum::<f64>() / 30.0;
        let tot: f64 = (0..30).map(|i| (y[2 * i + o] - mean).powi(2)).sum();
        let want = 1.0 - res[o] / tot;
        assert!(
            (pairs.outputs[o] - want).abs() < 1e-8,
            "output {o}: closed form {} against refits {want}",
            pairs.outputs[o]
        );
    }
    // the mirrored output has no mean to learn: nothing explained out of sample
    assert!(pairs.outputs[1] < 0.05, "{pairs:?}");
    let single = model.loo_r2().unwrap();
    assert!(
        single.outputs[0] > pairs.outputs[0] + 0.05,
        "{single:?} {pairs:?}"
    );
    assert!(model.loo_r2_blocks(4).is_err() && model.loo_r2_blocks(0).is_err());
}

#[test]
fn exp_neg_is_within_two_ulp_of_std_exp() {
    use crate::gp::kernel::exp_neg;
    let mut worst = 0.0_f64;
    for i in 0..=700_000 {
        // a grid with an irrational step, so every fraction of ln 2 is met
        let h = i as f64 * 0.001 * std::f64::consts::SQRT_2 / 1.414;
        if h > 700.0 {
            break;
        }
        let (ours, std) = (exp_neg(h), (-h).exp());
        let ulp = f64::from_bits(std.to_bits() + 1) - std;
        worst = worst.max((ours - std).abs() / ulp);
    }
    for h in [0.0, 1e-300, 1e-10, 0.5 * std::f64::consts::LN_2, 40.0] {
        let ulp = f64::from_bits((-h).exp().to_bits() + 1) - (-h).exp();
        worst = worst.max((exp_neg(h) - (-h).exp()).abs() / ulp);
    }
    assert!(worst <= 2.0, "{worst} ulp");
    assert_eq!(exp_neg(0.0), 1.0);
}

/// Rows with replicated inputs: each of 30 rows with its mirror image (dy -> -dy), and every
/// fifth row a third time with its own outputs, as training sets hold them.
fn replicated(d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (x, y) = data(30, d, seed);
    let (mut xr, mut yr) = (Vec::new(), Vec::new());
    for (i, (xi, yi)) in x.chunks_exact(d).zip(y.chunks_exact(2)).enumerate() {
        xr.extend_from_slice(xi);
        yr.extend_from_slice(yi);
        xr.extend_from_slice(xi);
        yr.extend_from_slice(&[yi[0], -yi[1]]);
        if i % 5 == 0 {
            xr.extend_from_slice(xi);
            yr.extend_from_slice(&[yi[0] + 0.3, 0.2 * yi[1]]);
        }
    }
    (xr, yr)
}

#[test]
fn replicated_inputs_give_the_lml_and_gradient_of_all_rows() {
    let d = 3;
    let (x, y) = replicated(d, 5);
    let ts = fit::TrainSet::new(x, d, y, true).unwrap();
    let rep = fit::Replicates::of(&ts).expect("the inputs repeat");
    assert_eq!((ts.n, rep.n), (66, 30));
    for theta in [
        vec![0.2, -0.3, -2.0],
        vec![-1.0, 0.8, 0.5],
        vec![-0.5, 0.1, 0.4, -0.6, -3.0],
    ] {
        let kernel = Kernel::from_theta(&theta).unwrap();
        let eval = |r: Option<&fit::Replicates>| {
            let mut ws = fit::Workspace::new(fit::fit_dim(&ts, r), Par::Seq);
            let mut g = vec![0.0; theta.len()];
            let (lml, _) =
                fit::log_marginal_likelihood(&ts, r, &kernel, &mut ws, Par::Seq, Some(&mut g))
                    .unwrap();
            (lml, g)
        };
        let (direct, gd) = eval(None);
        let (distinct, gr) = eval(Some(&rep));
        assert!(
            (direct - distinct).abs() <= 1e-11 * direct.abs(),
            "theta {theta:?}: LML {direct} on all rows, {distinct} on the distinct inputs"
        );
        for (p, (a, b)) in gd.iter().zip(&gr).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "theta {theta:?} p {p}: gradient {a} on all rows, {b} on the distinct inputs"
            );
        }
    }
    // distinct inputs take the direct path
    let (x, y) = data(20, d, 6);
    let ts = fit::TrainSet::new(x, d, y, true).unwrap();
    assert!(fit::Replicates::of(&ts).is_none());
}

#[test]
fn a_fit_on_replicated_inputs_reaches_the_likelihood_of_all_rows() {
    let d = 2;
    let (x, y) = replicated(d, 7);
    let model = GpModel::fit(&x, d, &y, &FitOptions::default()).unwrap();
    let best = model.fit_report().unwrap().starts[0]
        .log_marginal_likelihood
        .unwrap();
    // the model's own LML comes from its N x N factor
    let own = model.log_marginal_likelihood();
    assert!((own - best).abs() <= 1e-10 * own.abs(), "{own} {best}");
    // and the optimum is one: the gradient vanishes there (within L-BFGS-B's tolerance)
    let theta = model.kernel().theta();
    let (_, g) = model.log_marginal_likelihood_at(&theta, Par::Seq).unwrap();
    assert!(g.iter().all(|g| g.abs() < 1e-3), "{g:?}");
}

/// A model on rows with repeated inputs predicts what the N x N form gives: the same rows with
/// each repeat moved by 1e-12 V (all inputs distinct, so the N x N path) predict the same mean
/// and std to 1e-7; its fast variance keeps its bound against its own exact one; its LML and
/// leave-pair-out R^2 are those of the N rows.
#[test]
fn replicated_inputs_predict_as_all_rows_do() {
    let d = 3;
    let (x, y) = replicated(d, 9);
    let kernel = Kernel::from_theta(&[0.1, 0.2, -1.5]).unwrap();
    let mut model = fixed(&x, d, &y, kernel.clone());
    assert!(model.rep.is_some());
    let mut moved = x.clone();
    for (i, v) in moved.iter_mut().enumerate() {
        *v += 1e-12 * (i % 7) as f64;
    }
    let distinct = fixed(&moved, d, &y, kernel);
    assert!(distinct.rep.is_none());
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-3);
    assert!(
        rel(
            model.log_marginal_likelihood(),
            distinct.log_marginal_likelihood()
        ) < 1e-8,
        "{} {}",
        model.log_marginal_likelihood(),
        distinct.log_marginal_likelihood()
    );
    let (q, _) = data(100, d, 10);
    let queries: Vec<&[f64]> = q
        .chunks_exact(d)
        .chain(x.chunks_exact(d).take(20))
        .collect();
    let mut s = model.scratch();
    for row in &queries {
        let (a, b) = (model.predict(row).unwrap(), distinct.predict(row).unwrap());
        for o in 0..N_OUTPUTS {
            assert!(rel(a.mean[o], b.mean[o]) < 1e-7, "{a:?} {b:?}");
            assert!(rel(a.std[o], b.std[o]) < 1e-7, "{a:?} {b:?}");
        }
    }
    let batch = model.predict_batch(&q, Par::Seq).unwrap();
    for (row, p) in q.chunks_exact(d).zip(&batch) {
        let one = model.predict_with(row, &mut s).unwrap();
        for o in 0..N_OUTPUTS {
            assert!(rel(p.mean[o], one.mean[o]) < 1e-12 && rel(p.std[o], one.std[o]) < 1e-12);
        }
    }
    // the fast std: never below the exact one, at most the tolerance above it
    model.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let bound = 1e-3;
    for row in &queries {
        let exact = model.predict_with(row, &mut s).unwrap();
        let fast = model.predict_fast_with(row, &mut s).unwrap();
        for o in 0..N_OUTPUTS {
            assert_eq!(exact.mean[o], fast.mean[o]);
            let e = fast.std[o] / exact.std[o] - 1.0;
            assert!(e > -1e-9 && e <= bound + 1e-9, "{e:e} (bound {bound:e})");
        }
    }
    let (a, b) = (
        model.loo_r2_blocks(2).unwrap_or_else(|e| panic!("{e}")),
        distinct.loo_r2_blocks(2).unwrap(),
    );
    assert!(rel(a.total, b.total) < 1e-6, "{a:?} {b:?}");
}
