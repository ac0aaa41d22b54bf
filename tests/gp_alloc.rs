//! Single-query prediction allocates nothing once the caller holds a scratch (the controller
//! calls it hundreds of times per trial in thousands of parallel trials).
use std::path::Path;

use cpt_arena::gp::{FitOptions, GpModel, io};
use faer::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[test]
fn single_query_prediction_and_sampling_do_not_allocate() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/gp");
    let (x, d, y) = io::read_training_csv(&dir.join("bench_train.csv")).unwrap();
    let q = io::read_inputs_csv(&dir.join("bench_query.csv"), d).unwrap();
    let n = 400;
    let mut model = GpModel::fit(&x[..n * d], d, &y[..2 * n], &FitOptions::default()).unwrap();
    model.prepare_fast_variance(1e-3, Par::Seq).unwrap();
    let mut s = model.scratch();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    // warm up once (faer may size thread-local state lazily)
    model.predict_with(&q[..d], &mut s).unwrap();
    model.predict_fast_with(&q[..d], &mut s).unwrap();
    let before = allocations();
    let mut acc = 0.0;
    for row in q.chunks_exact(d).take(200) {
        acc += model.predict_with(row, &mut s).unwrap().std[0];
        acc += model.predict_fast_with(row, &mut s).unwrap().std[1];
        acc += model.sample_with(row, &mut s, &mut rng).unwrap()[0];
    }
    let after = allocations();
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "allocations during 600 single-query calls"
    );
}
