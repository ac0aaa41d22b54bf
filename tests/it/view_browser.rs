//! `cpt-arena view` in a real browser (issue 17): a run's and a batch's pages opened in headless
//! Chromium, their status read from the DOM (the pages write every script error into it), and
//! screenshots at `#t=0`, half-way and `#t=end` decoded to check that the robot (drawn in a
//! colour nothing else uses) moved and that the slider's time changes the frame.
//!
//! Without Chromium the test says so and passes, unless `CPT_ARENA_REQUIRE_BROWSER` is set (as
//! `.ci/run` sets it after installing Chromium), so CI always runs it.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpt-arena"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Chromium: `$CHROMIUM`, or the first of the usual names on `PATH`.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for name in [
        "chromium",
        "chromium-browser",
        "chromium-headless-shell",
        "google-chrome",
    ] {
        for dir in std::env::split_paths(&path) {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    None
}

struct Browser {
    exe: PathBuf,
    profile: tempfile::TempDir,
}

impl Browser {
    fn command(&self) -> Command {
        let mut c = Command::new(&self.exe);
        c.args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
            "--window-size=1000,1100",
        ])
        .arg(format!("--user-data-dir={}", self.profile.path().display()));
        c
    }

    fn url(page: &Path, fragment: &str) -> String {
        format!(
            "file://{}{fragment}",
            page.canonicalize().unwrap().display()
        )
    }

    /// The page's status element once it has loaded: "ok ..." or "error: ...".
    fn status(&self, page: &Path, fragment: &str) -> String {
        let o = self
            .command()
            .arg("--dump-dom")
            .arg(Self::url(page, fragment))
            .output()
            .unwrap();
        let dom = String::from_utf8_lossy(&o.stdout);
        let start = dom
            .find("<pre id=\"status\"")
            .unwrap_or_else(|| panic!("no status element in {}: {dom:.300}", page.display()));
        let text = &dom[start..];
        let text = &text[text.find('>').unwrap() + 1..text.find("</pre>").unwrap()];
        text.to_string()
    }

    /// The replay's time (the status element's `data-t`) after `budget_ms` of virtual time.
    fn time_after(&self, page: &Path, fragment: &str, budget_ms: u32) -> f64 {
        let o = self
            .command()
            .arg(format!("--virtual-time-budget={budget_ms}"))
            .arg("--dump-dom")
            .arg(Self::url(page, fragment))
            .output()
            .unwrap();
        let dom = String::from_utf8_lossy(&o.stdout);
        let at = dom.find("data-t=\"").expect("the replay's time") + "data-t=\"".len();
        dom[at..].split('"').next().unwrap().parse().unwrap()
    }

    /// A screenshot of the page at `fragment`, decoded to RGBA rows.
    fn screenshot(&self, page: &Path, fragment: &str, png: &Path) -> Image {
        let o = self
            .command()
            .arg(format!("--screenshot={}", png.display()))
            .arg(Self::url(page, fragment))
            .output()
            .unwrap();
        assert!(png.is_file(), "{}", String::from_utf8_lossy(&o.stderr));
        Image::read(png)
    }
}

struct Image {
    width: usize,
    rgba: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        let channels = info.color_type.samples();
        let rgba = buf
            .chunks(channels)
            .flat_map(|p| match channels {
                4 => [p[0], p[1], p[2], p[3]],
                3 => [p[0], p[1], p[2], 255],
                _ => [p[0], p[0], p[0], 255],
            })
            .collect();
        Image {
            width: info.width as usize,
            rgba,
        }
    }

    /// Pixels of `colour` (exact), and their centroid.
    fn find(&self, colour: [u8; 3]) -> (usize, [f64; 2]) {
        let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
        for (k, p) in self.rgba.chunks(4).enumerate() {
            if p[0] == colour[0] && p[1] == colour[1] && p[2] == colour[2] {
                n += 1;
                sx += (k % self.width) as f64;
                sy += (k / self.width) as f64;
            }
        }
        let centroid = if n > 0 {
            [sx / n as f64, sy / n as f64]
        } else {
            [f64::NAN; 2]
        };
        (n, centroid)
    }

    fn differing_pixels(&self, other: &Image) -> usize {
        self.rgba
            .chunks(4)
            .zip(other.rgba.chunks(4))
            .filter(|(a, b)| a != b)
            .count()
    }
}

const ROBOT: [u8; 3] = [255, 0, 255];

fn assert_ok(status: &str, what: &str) {
    assert!(
        status.starts_with("ok ") && !status.contains("error"),
        "{what}: {status}"
    );
}

#[test]
fn a_run_and_a_batch_view_load_without_errors_and_replay_in_headless_chromium() {
    let Some(exe) = chromium() else {
        assert!(
            std::env::var_os("CPT_ARENA_REQUIRE_BROWSER").is_none(),
            "CPT_ARENA_REQUIRE_BROWSER is set but no Chromium was found"
        );
        eprintln!("skipped: no Chromium on PATH (apt-get install chromium; .ci/run does)");
        return;
    };
    let browser = Browser {
        exe,
        profile: tempfile::tempdir().unwrap(),
    };
    let tmp = tempfile::tempdir().unwrap();
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-browser");
    std::fs::create_dir_all(&shots).unwrap();

    // A run: P-Moth on seed 6 reaches the source in about 18 s, 1.25 m upwind of its start.
    let run_dir = tmp.path().join("run");
    let r = run_dir.to_str().unwrap();
    ok(&run(&[
        "run",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--seed",
        "6",
        "--out",
        r,
    ]));
    ok(&run(&["view", r]));
    let page = run_dir.join("view.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Without its replay.json (a run of an earlier version) the trial is re-simulated: the same.
    std::fs::remove_file(run_dir.join("replay.json")).unwrap();
    let o = run(&["view", r]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 trials re-simulated"));
    assert!(std::fs::read_to_string(&page).unwrap() == html);
    // Nothing is fetched: no address, no external script or style.
    assert!(!html.contains("http://") && !html.contains("https://"));
    assert!(!html.contains("<script src") && !html.contains("<link"));
    assert_ok(&browser.status(&page, "#t=0"), "run page");
    let start = browser.screenshot(&page, "#t=0", &shots.join("trial-start.png"));
    let half = browser.screenshot(&page, "#t=9", &shots.join("trial-half.png"));
    let end = browser.screenshot(&page, "#t=end", &shots.join("trial-end.png"));
    // headless Chromium on a loaded machine may run few animation frames in a short budget:
    // allow a longer one before calling it stuck
    let played = [3000, 8000, 20000]
        .into_iter()
        .map(|budget| browser.time_after(&page, "#t=0&play", budget))
        .find(|&t| t > 0.0)
        .unwrap_or(0.0);
    assert!(played > 0.0, "play advances the replay: t = {played}");
    let (n0, c0) = start.find(ROBOT);
    let (n1, c1) = end.find(ROBOT);
    assert!(
        n0 > 500 && n1 > 500,
        "the robot is drawn: {n0} and {n1} pixels"
    );
    let moved = (c1[0] - c0[0]).hypot(c1[1] - c0[1]);
    assert!(
        moved > 200.0,
        "the robot moved {moved:.0} px: {c0:?} -> {c1:?}"
    );
    assert!(
        half.differing_pixels(&start) > 1000 && half.differing_pixels(&end) > 1000,
        "the slider's time changes the frame"
    );

    // A batch, with its replay pages.
    let batch_dir = tmp.path().join("batch");
    let b = batch_dir.to_str().unwrap();
    ok(&run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--trials",
        "6",
        "--seed",
        "1",
        "--out",
        b,
    ]));
    ok(&run(&["view", b, "--replays", "1", "--trial", "4"]));
    let page = batch_dir.join("view.html");
    let status = browser.status(&page, "");
    assert_ok(&status, "batch page");
    assert!(status.contains("batch 6 trials"), "{status}");
    let shot = browser.screenshot(&page, "#trial=4", &shots.join("batch.png"));
    let (green, _) = shot.find([0x1a, 0x98, 0x50]);
    assert!(green > 100, "successful paths in green: {green} pixels");
    let replay = batch_dir.join("view-trials/trial-000004.html");
    assert!(html_links(&page).contains(&"view-trials/trial-000004.html".to_string()));
    assert_ok(&browser.status(&replay, "#t=end"), "a batch's replay page");
}

/// The replay pages a batch page links to.
fn html_links(page: &Path) -> Vec<String> {
    let html = std::fs::read_to_string(page).unwrap();
    html.match_indices("view-trials/trial-")
        .map(|(k, _)| html[k..k + "view-trials/trial-000000.html".len()].to_string())
        .collect()
}

#[test]
fn batch_record_keeps_the_replays_that_view_then_need_not_re_simulate() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("batch");
    let d = dir.to_str().unwrap();
    let args = [
        "batch",
        "--arena",
        "arenas/robot-obstacle.toml",
        "--controller",
        "casting",
        "--trials",
        "3",
        "--seed",
        "2",
        "--out",
        d,
    ];
    ok(&run(&[&args[..], &["--record"]].concat()));
    for i in 0..3 {
        let replay = dir.join(format!("replays/trial-{i:06}.json"));
        let text = std::fs::read_to_string(&replay).unwrap();
        assert!(
            text.starts_with("{\"format\":\"cpt-arena-replay\""),
            "{text:.60}"
        );
    }
    let o = run(&["view", d, "--replays", "3"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("0 trials re-simulated"), "{err}");
    let recorded = std::fs::read(dir.join("view-trials/trial-000001.html")).unwrap();

    // The same batch without --record: its pages come from re-simulations, and are the same.
    let again = tmp.path().join("again");
    let a = again.to_str().unwrap();
    let mut plain = args.to_vec();
    *plain.last_mut().unwrap() = a;
    ok(&run(&plain));
    assert!(!again.join("replays").exists());
    let o = run(&["view", a, "--replays", "3"]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("3 trials re-simulated"));
    let resimulated = std::fs::read(again.join("view-trials/trial-000001.html")).unwrap();
    assert!(
        recorded == resimulated,
        "a replay is a pure function of inputs and seeds"
    );
}

#[test]
fn view_refuses_a_directory_it_cannot_show() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&["view", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not a run (trial.json), a batch"), "{err}");
}

/// An output never eats an input: `view --out` pointed at a batch's own rows or experiment is
/// refused and leaves the file as it was, a page written before is replaced, and `--trial`
/// past the last trial, or for a run, is an error (exit 2), not a page without it.
#[test]
fn view_refuses_to_replace_an_input_and_a_trial_it_does_not_have() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("b");
    let d = dir.to_str().unwrap();
    ok(&run(&[
        "batch",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "random",
        "--trials",
        "2",
        "--out",
        d,
    ]));
    for input in ["trials.jsonl", "experiment.json"] {
        let path = dir.join(input);
        let before = std::fs::read(&path).unwrap();
        let o = run(&["view", d, "--out", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{input}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("not a page written by `view`"), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), before, "{input} untouched");
    }
    let page = tmp.path().join("page.html");
    ok(&run(&["view", d, "--out", page.to_str().unwrap()]));
    ok(&run(&["view", d, "--out", page.to_str().unwrap()]));
    let o = run(&["view", d, "--trial", "7"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--trial 7") && err.contains("0 to 1"), "{err}");
    // a replay whose columns disagree is refused, naming the file and the column
    let r = tmp.path().join("run");
    ok(&run(&[
        "run",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "random",
        "--out",
        r.to_str().unwrap(),
    ]));
    // a run holds one trial: --trial is refused, not ignored
    let o = run(&["view", r.to_str().unwrap(), "--trial", "5"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--trial 5") && err.contains("is a run"),
        "{err}"
    );
    let path = r.join("replay.json");
    let mut replay: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    replay["samples"]["x_mm"].as_array_mut().unwrap().pop();
    std::fs::write(&path, replay.to_string()).unwrap();
    let o = run(&["view", r.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("replay.json") && err.contains("samples.x_mm"),
        "{err}"
    );
}

#[test]
fn a_sweep_view_links_each_point_to_its_batch_page() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sweep");
    let d = dir.to_str().unwrap();
    ok(&run(&[
        "sweep",
        "--arena",
        "arenas/robot-open.toml",
        "--controller",
        "pmoth",
        "--scale",
        "15,30",
        "--trials",
        "2",
        "--out",
        d,
    ]));
    let o = run(&["view", d, "--replays", "0"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("view (batches)") && err.contains("3 pages"),
        "{err}"
    );
    let html = std::fs::read_to_string(dir.join("view.html")).unwrap();
    for point in ["points/p000/view.html", "points/p001/view.html"] {
        assert!(html.contains(point), "{point} linked");
        assert!(dir.join(point).is_file(), "{point} written");
    }
    assert!(
        html.contains("<h2>sweep.svg</h2>"),
        "the sweep's own figure"
    );
    if let Some(exe) = chromium() {
        let browser = Browser {
            exe,
            profile: tempfile::tempdir().unwrap(),
        };
        let status = browser.status(&dir.join("view.html"), "");
        assert_ok(&status, "sweep page");
        assert!(status.contains("batches 2"), "{status}");
        assert_ok(
            &browser.status(&dir.join("points/p001/view.html"), ""),
            "point page",
        );
    }
}

#[test]
fn a_tunnel_view_re_simulates_trials_that_sensed_the_recorded_odour() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("tunnel");
    let d = dir.to_str().unwrap();
    ok(&run(&[
        "tunnel", "--env", "open", "--trials", "1", "--seed", "3", "--out", d,
    ]));
    let o = run(&["view", d, "--replays", "1"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    // Nine cells (three starts, three controllers), one trial each, each matching its row.
    assert!(
        err.contains("9 trials re-simulated") && !err.contains("note:"),
        "{err}"
    );
    let html = std::fs::read_to_string(dir.join("view.html")).unwrap();
    assert!(html.contains("open/start2/gp/view.html") && html.contains("<h2>tunnel.svg</h2>"));
    assert!(
        dir.join("open/start2/gp/view-trials/trial-000000.html")
            .is_file()
    );
}

#[test]
fn a_turned_field_is_drawn_as_its_outline_in_headless_chromium() {
    // Issue 19: the viewer draws a turned field's outline (its replay carries polygon_m); the
    // page loads without script errors and differs from the same trial drawn in its box.
    let Some(exe) = chromium() else {
        assert!(
            std::env::var_os("CPT_ARENA_REQUIRE_BROWSER").is_none(),
            "CPT_ARENA_REQUIRE_BROWSER is set but no Chromium was found"
        );
        eprintln!("skipped: no Chromium on PATH (apt-get install chromium; .ci/run does)");
        return;
    };
    let browser = Browser {
        exe,
        profile: tempfile::tempdir().unwrap(),
    };
    let tmp = tempfile::tempdir().unwrap();
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("view-browser");
    std::fs::create_dir_all(&shots).unwrap();
    let dir = tmp.path().join("turned");
    let d = dir.to_str().unwrap();
    ok(&run(&[
        "run",
        "--arena",
        "arenas/robot-open-turned30.toml",
        "--controller",
        "random",
        "--seed",
        "1",
        "--out",
        d,
    ]));
    ok(&run(&["view", d]));
    let page = dir.join("view.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        html.contains("\"polygon_m\""),
        "the page's data has no outline"
    );
    assert_ok(&browser.status(&page, "#t=0"), "turned page");
    let with_outline = browser.screenshot(&page, "#t=0", &shots.join("turned-start.png"));
    // The same page with the outline taken out of its data draws the box instead.
    let boxed = dir.join("boxed.html");
    let start = html.find("\"polygon_m\"").unwrap();
    let end = start + html[start..].find("]],").unwrap() + 3;
    std::fs::write(&boxed, format!("{}{}", &html[..start], &html[end..])).unwrap();
    assert_ok(&browser.status(&boxed, "#t=0"), "boxed page");
    let without = browser.screenshot(&boxed, "#t=0", &shots.join("turned-boxed.png"));
    assert!(
        with_outline.differing_pixels(&without) > 500,
        "the outline is not drawn: {} pixels differ",
        with_outline.differing_pixels(&without)
    );
}

/// A run over training draws (here `tunnel --models DIR` with two models) is viewed as its cells
/// over the draws: every cell one row, one dot per draw linking to that draw's batch page (the
/// model's cells a dot per model, P-Moth's and Casting's the one batch they ran).
#[test]
fn a_view_of_training_draws_draws_one_dot_per_draw_on_every_cell() {
    let tmp = tempfile::tempdir().unwrap();
    let models = tmp.path().join("models");
    std::fs::create_dir_all(&models).unwrap();
    for n in [200, 300] {
        crate::support::gp::shipped_model_cut(n, &models);
    }
    let dir = tmp.path().join("draws");
    let d = dir.to_str().unwrap();
    let m = models.to_str().unwrap();
    ok(&run(&[
        "tunnel", "--env", "open", "--trials", "1", "--seed", "2", "--models", m, "--out", d,
    ]));
    ok(&run(&["view", d, "--replays", "0"]));
    let html = std::fs::read_to_string(dir.join("view.html")).unwrap();
    assert!(html.contains("over the training draws"), "no draws section");
    let data = {
        let start = html
            .find("<script id=\"data\" type=\"application/json\">")
            .unwrap();
        let rest = &html[start..];
        let json = &rest[rest.find('>').unwrap() + 1..rest.find("</script>").unwrap()];
        serde_json::from_str::<serde_json::Value>(&json.replace("<\\/", "</")).unwrap()
    };
    let groups = data["groups"].as_array().unwrap();
    // three starts, three controllers
    assert_eq!(groups.len(), 9, "{groups:?}");
    let mut dots = 0;
    for g in groups {
        let draws = g["draws"].as_array().unwrap();
        let want = if g["controller"] == "gp" { 2 } else { 1 };
        assert_eq!(draws.len(), want, "{g}");
        for (k, dot) in draws.iter().enumerate() {
            let page = dot["page"].as_str().unwrap();
            let cell = g["cell"].as_str().unwrap();
            assert!(
                page.starts_with(&format!("draws/draw{k}/tunnel/{cell}/")),
                "{page} is not draw {k}'s {cell}"
            );
            assert!(dir.join(page).is_file(), "{page} written");
        }
        dots += draws.len();
        // the paper's figure belongs to environment A's start (0.50, 0) only
        let start0 = g["cell"].as_str().unwrap().starts_with("open/start0");
        assert_eq!(g["paper"].is_array(), start0, "{g}");
    }
    if let Some(exe) = chromium() {
        let browser = Browser {
            exe,
            profile: tempfile::tempdir().unwrap(),
        };
        let status = browser.status(&dir.join("view.html"), "");
        assert_ok(&status, "draws page");
        assert!(
            status.contains(&format!("over draws: 9 cells, {dots} dots")),
            "{status}"
        );
    }
}
