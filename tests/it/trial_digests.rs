//! Golden digests: for every shipped robot arena and every controller, the outcome and a SHA-256
//! of the full trajectory of one fixed-seed trial are pinned in `tests/fixtures/digests.json`,
//! so any change in behaviour is seen. After an intended change, regenerate with
//! `CPT_UPDATE_DIGESTS=1 cargo test --test it -- trial_digests::` and say why in the commit.
//!
//! The wind-tunnel arenas are 0.20 m wide, narrower than the robot (0.22 m with its wheels): the
//! robot is refused there with the wall named, which is pinned too.
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cpt_arena::experiment::{ControllerKind, Setup};
use cpt_arena::util::sha256_hex;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn digest_of(arena: &str, kind: ControllerKind) -> (String, String) {
    let model = root().join("robots/moth-gp.json");
    let setup = Setup::builder(&root().join(format!("arenas/{arena}.toml")))
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(kind)
        .model((kind == ControllerKind::Gp).then_some(model.as_path()))
        .build()
        .unwrap();
    let rec = setup.run(2026, 0, true).unwrap();
    let mut text = String::new();
    for r in &rec.result.trajectory {
        let _ = writeln!(
            text,
            "{:?},{:?},{:?},{:?},{:?},{}",
            r.t_s, r.x_m, r.y_m, r.heading_rad, r.volts, r.state
        );
    }
    let _ = writeln!(text, "{:?}", rec.result.end);
    (
        rec.result.outcome.as_str().to_string(),
        sha256_hex(text.as_bytes()),
    )
}

#[test]
fn every_shipped_robot_arena_and_controller_is_pinned() {
    let path = root().join("tests/fixtures/digests.json");
    let mut got = BTreeMap::new();
    for arena in ["robot-open", "robot-obstacle", "robot-offaxis"] {
        for kind in ControllerKind::ALL {
            let (outcome, digest) = digest_of(arena, kind);
            got.insert(
                format!("{arena}/{}", kind.as_str()),
                serde_json::json!({ "outcome": outcome, "trajectory_sha256": digest }),
            );
        }
    }
    if std::env::var_os("CPT_UPDATE_DIGESTS").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&got).unwrap() + "\n").unwrap();
        return;
    }
    let want: BTreeMap<String, serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (key, value) in &got {
        assert_eq!(
            Some(value),
            want.get(key),
            "{key} changed; if intended, regenerate (see this file's header)"
        );
    }
    assert_eq!(got.len(), want.len());
}

#[test]
fn the_robot_does_not_fit_the_wind_tunnel() {
    for arena in ["tunnel-open", "tunnel-obstacle"] {
        let setup = Setup::builder(&root().join(format!("arenas/{arena}.toml")))
            .robot(Path::new(&root().join("robots/mecanum.urdf")))
            .controller(ControllerKind::Pmoth)
            .build()
            .unwrap();
        let err = setup.run(0, 0, false).unwrap_err().to_string();
        assert!(err.contains("wall"), "{arena}: {err}");
    }
}
