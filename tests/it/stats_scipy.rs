//! The success-rate statistics against SciPy 1.14.1 (fixtures made by
//! `tests/fixtures/stats/make_fixtures.py`).
use cpt_arena::stats::{
    RateTable, Z_95, fisher_exact_two_sided, fisher_exact_worse, mcnemar_exact_worse,
    student_t_test, wilson_interval,
};
use serde_json::Value;

fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/stats/scipy_reference.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300) || (a - b).abs() < 1e-15
}

#[test]
fn fisher_one_sided_matches_scipy() {
    for case in reference()["fisher_greater"].as_array().unwrap() {
        let g = |k: &str| case[k].as_u64().unwrap();
        let t = RateTable {
            base_successes: g("base_successes"),
            base_n: g("base_n"),
            cand_successes: g("cand_successes"),
            cand_n: g("cand_n"),
        };
        let p = fisher_exact_worse(t);
        let want = case["p"].as_f64().unwrap();
        assert!(close(p, want, 1e-9), "{t:?}: {p} vs SciPy {want}");
    }
}

#[test]
fn mcnemar_exact_matches_scipy() {
    for case in reference()["mcnemar_greater"].as_array().unwrap() {
        let (b, c) = (
            case["base_only"].as_u64().unwrap(),
            case["cand_only"].as_u64().unwrap(),
        );
        let p = mcnemar_exact_worse(b, c);
        let want = case["p"].as_f64().unwrap();
        assert!(close(p, want, 1e-9), "({b}, {c}): {p} vs SciPy {want}");
    }
}

#[test]
fn wilson_matches_scipy() {
    for case in reference()["wilson95"].as_array().unwrap() {
        let (k, n) = (case["k"].as_u64().unwrap(), case["n"].as_u64().unwrap());
        let (lo, hi) = wilson_interval(k, n, Z_95);
        let (wl, wh) = (
            case["low"].as_f64().unwrap(),
            case["high"].as_f64().unwrap(),
        );
        assert!(
            close(lo, wl, 1e-9) && close(hi, wh, 1e-9),
            "{k}/{n}: ({lo}, {hi}) vs ({wl}, {wh})"
        );
    }
}

#[test]
fn fisher_two_sided_matches_scipy() {
    for case in reference()["fisher_two_sided"].as_array().unwrap() {
        let g = |k: &str| case[k].as_u64().unwrap();
        let t = RateTable {
            base_successes: g("a_successes"),
            base_n: g("a_n"),
            cand_successes: g("b_successes"),
            cand_n: g("b_n"),
        };
        let p = fisher_exact_two_sided(t);
        let want = case["p"].as_f64().unwrap();
        assert!(close(p, want, 1e-9), "{t:?}: {p} vs SciPy {want}");
    }
}

#[test]
fn student_t_test_matches_scipy() {
    for case in reference()["ttest_ind"].as_array().unwrap() {
        let v = |k: &str| -> Vec<f64> {
            case[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let (a, b) = (v("a"), v("b"));
        let want_t = case["t"].as_f64();
        match student_t_test(&a, &b) {
            Some((t, p)) => {
                let (wt, wp) = (want_t.unwrap(), case["p"].as_f64().unwrap());
                assert!(close(t, wt, 1e-9), "{a:?} {b:?}: t {t} vs {wt}");
                assert!(close(p, wp, 1e-7), "{a:?} {b:?}: p {p} vs {wp}");
            }
            None => assert!(want_t.is_none_or(f64::is_nan), "{a:?} {b:?}"),
        }
    }
}
