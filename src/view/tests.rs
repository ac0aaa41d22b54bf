use std::path::Path;

use super::*;
use crate::experiment::replay::tests::stand_still_setup;
use crate::experiment::{ControllerKind, Setup};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn a_300_s_robot_trial_page_is_under_2_mb() {
    let setup = stand_still_setup("arenas/robot-obstacle.toml");
    let (_, replay) = record_trial(&setup, 1, 0).unwrap();
    let page = page::trial_page(&replay, None);
    assert!(page.len() < 2_000_000, "{} bytes", page.len());
    assert!(page.contains("<pre id=\"status\" hidden>"));
}

#[test]
fn a_replay_of_another_format_or_a_newer_version_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("replay.json");
    let setup = Setup::builder(&root().join("arenas/robot-open.toml"))
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(ControllerKind::Random)
        .build()
        .unwrap();
    let (_, mut replay) = record_trial(&setup, 1, 0).unwrap();
    replay.version = REPLAY_VERSION + 1;
    std::fs::write(&path, replay_json(&replay)).unwrap();
    let err = read_replay(&path).unwrap_err().to_string();
    assert!(err.contains("up to version"), "{err}");
    std::fs::write(&path, "{\"format\": 3}").unwrap();
    assert!(read_replay(&path).is_err());
}

#[test]
fn inline_json_cannot_close_its_script_element() {
    let text = page::inline_json(&"</script><script>alert(1)</script>");
    assert!(!text.contains("</"), "{text}");
}

#[test]
fn paths_are_a_start_and_differences_every_fifth_sample_and_the_last() {
    let xs: Vec<i32> = (0..12).map(|k| 10 * k).collect();
    let ys: Vec<i32> = (0..12).map(|k| -k).collect();
    // Samples 0, 5, 10 and 11.
    assert_eq!(path_deltas(&xs, &ys), vec![0, 0, 50, -5, 50, -5, 10, -1]);
    assert!(path_deltas(&[], &[]).is_empty());
}

#[test]
fn a_figure_without_a_view_box_gets_one_so_the_page_can_scale_it() {
    let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="1290" height="580"><svg width="4"/></svg>"#;
    assert_eq!(
        page::scalable(svg),
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="1290" height="580" viewBox="0 0 1290 580"><svg width="4"/></svg>"#
    );
    let boxed = r#"<svg viewBox="0 0 2 2" width="2" height="2"></svg>"#;
    assert_eq!(page::scalable(boxed), boxed);
}

#[test]
fn a_rehearsal_or_tunnel_page_marks_the_papers_figure_and_a_sweep_none() {
    let tmp = tempfile::tempdir().unwrap();
    let (reh, tun, sweep) = (
        tmp.path().join("reh"),
        tmp.path().join("tun"),
        tmp.path().join("sw"),
    );
    for (d, figure) in [
        (&reh, "rehearsal.svg"),
        (&tun, "tunnel.svg"),
        (&sweep, "sweep.svg"),
    ] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join(figure), "<svg/>").unwrap();
    }
    let gp = super::paper_figure(&reh, "gp", "gp").unwrap();
    assert!((gp.1 - 0.6).abs() < 1e-12, "{gp:?}");
    assert!(super::paper_figure(&reh, "casting", "casting").is_none());
    // The GP without odour is a control, not the paper's GP.
    assert!(super::paper_figure(&reh, "gp-no-odour", "gp").is_none());
    // A rehearsal held against no reference marks nothing; one held against a lab's, the lab's.
    let file = reh.join(crate::experiment::rehearse::REFERENCE_FILE);
    std::fs::write(&file, "null\n").unwrap();
    assert!(super::paper_figure(&reh, "gp", "gp").is_none());
    let lab = crate::experiment::reference::Reference {
        name: "our lab".into(),
        controllers: vec![crate::experiment::reference::ReferenceEntry {
            name: "pmoth".into(),
            successes: 3,
            trials: 10,
            times_to_source_s: vec![],
            trajectories: None,
            paths_m: vec![],
        }],
    };
    std::fs::write(&file, serde_json::to_string(&Some(lab)).unwrap()).unwrap();
    let p = super::paper_figure(&reh, "pmoth", "pmoth").unwrap();
    assert_eq!(p, ("our lab 3/10".to_string(), 0.3));
    std::fs::remove_file(&file).unwrap();
    let t = super::paper_figure(&tun, "open/start0/pmoth", "pmoth").unwrap();
    assert!((t.1 - 0.78).abs() < 1e-12, "{t:?}");
    assert!(super::paper_figure(&tun, "open/start1/pmoth", "pmoth").is_none());
    assert!(super::paper_figure(&tun, "obstacle/start0/gp", "gp").is_none());
    assert!(super::paper_figure(&sweep, "points/p000", "gp").is_none());
}

/// A state has one colour in every figure and page: the replay page carries the same colour
/// for each of its states as the SVG figures draw.
#[test]
fn a_replay_page_colours_each_state_as_the_figures_do() {
    use crate::report::svg::state_colour;
    // Each built-in state has a colour of its own.
    let built_in = [
        "gp", "surge", "zigzag", "loop", "search", "upwind", "cross", "random",
    ];
    let mut colours: Vec<&str> = built_in.iter().map(|s| state_colour(s)).collect();
    colours.sort();
    colours.dedup();
    assert_eq!(colours.len(), built_in.len());
    // An external program's own label gets one of the palette's colours, from its name.
    assert!(crate::report::svg::PALETTE.contains(&state_colour("my-state")));
    // A P-Moth trial: its states in the order it met them.
    let setup = Setup::builder(&root().join("arenas/robot-open.toml"))
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(ControllerKind::Pmoth)
        .build()
        .unwrap();
    let (_, replay) = record_trial(&setup, 1, 0).unwrap();
    assert!(replay.states.len() >= 2, "{:?}", replay.states);
    let page = super::page::trial_page(&replay, None);
    let mut sorted = replay.states.clone();
    sorted.sort();
    let colours = format!(
        "const STATE_COLOURS = {{{}}};",
        sorted
            .iter()
            .map(|s| format!("\"{s}\":\"{}\"", state_colour(s)))
            .collect::<Vec<_>>()
            .join(",")
    );
    assert!(page.contains(&colours), "{}", &page[..page.len().min(2000)]);
}
