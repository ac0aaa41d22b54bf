//! The GP model file loader: any text is refused with a typed error or gives a model that
//! predicts a finite mean and std (validation promises the controller can trust it).
#![no_main]
use cpt_arena::gp::GpModel;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(model) = GpModel::from_json(text, Path::new("fuzz.json")) {
        let x = vec![0.5; model.input_dim()];
        if let Ok(p) = model.predict(&x) {
            for k in 0..p.mean.len() {
                assert!(p.mean[k].is_finite(), "mean {k} = {}", p.mean[k]);
                assert!(
                    p.std[k].is_finite() && p.std[k] >= 0.0,
                    "std {k} = {}",
                    p.std[k]
                );
            }
        }
    }
});
