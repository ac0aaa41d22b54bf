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
