//! Single-query prediction allocates nothing once the caller holds a scratch (the controller
//! calls it hundreds of times per trial in thousands of parallel trials).
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use cpt_arena::gp::{FitOptions, GpModel, io};
use faer::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let before = ALLOCS.load(Ordering::Relaxed);
    let mut acc = 0.0;
    for row in q.chunks_exact(d).take(200) {
        acc += model.predict_with(row, &mut s).unwrap().std[0];
        acc += model.predict_fast_with(row, &mut s).unwrap().std[1];
        acc += model.sample_with(row, &mut s, &mut rng).unwrap()[0];
    }
    let after = ALLOCS.load(Ordering::Relaxed);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "allocations during 600 single-query calls"
    );
}
