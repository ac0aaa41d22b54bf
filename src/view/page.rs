//! The pages: one HTML file each, with its data as inlined JSON and our own script and style
//! (`view.css`, `common.js` and one script per page, compiled into the program).
use super::{BatchData, BatchesData};
use crate::experiment::replay::Replay;
use crate::report::svg::escape;

const CSS: &str = include_str!("view.css");
const COMMON_JS: &str = include_str!("common.js");
const TRIAL_JS: &str = include_str!("trial.js");
const BATCH_JS: &str = include_str!("batch.js");
const BATCHES_JS: &str = include_str!("batches.js");

/// JSON safe inside a `<script>` element: `</` cannot close it.
pub(super) fn inline_json(value: &impl serde::Serialize) -> String {
    serde_json::to_string(value)
        .expect("serialisable")
        .replace("</", "<\\/")
}

fn page(title: &str, body: &str, data: &str, script: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n\
         <pre id=\"status\" hidden>loading</pre>\n{body}\n\
         <script id=\"data\" type=\"application/json\">{data}</script>\n\
         <script>\n{COMMON_JS}\n{script}\n</script>\n</body>\n</html>\n",
        title = escape(title)
    )
}

/// The replay page of one trial; `back` links to its batch's page.
pub(super) fn trial_page(replay: &Replay, back: Option<&str>) -> String {
    let t = &replay.trial;
    let title = format!(
        "{} in {}: trial {} ({}, {:.1} s)",
        t.controller, replay.arena.name, t.index, t.outcome, t.end_time_s
    );
    let back = back.map_or(String::new(), |b| {
        format!("<a href=\"{}\">back to the batch</a> · ", escape(b))
    });
    let body = format!(
        "<h1>{}</h1>\n<p class=\"sub\">{back}master seed {}, environment seed {}</p>\n\
         <div id=\"controls\"><button id=\"play\">play</button> \
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"1\" step=\"0.1\" value=\"0\"> \
         <span id=\"time\"></span> speed <select id=\"speed\"></select></div>\n\
         <canvas id=\"arena\"></canvas>\n<div id=\"legend\"></div>\n\
         <canvas id=\"volts\"></canvas>\n<canvas id=\"commands\"></canvas>\n<canvas id=\"turn\"></canvas>\n",
        escape(&title),
        t.master_seed,
        t.environment_seed
    );
    // One colour per state, the same as in every SVG figure (report::svg::state_colour).
    let colours: std::collections::BTreeMap<&str, &str> = replay
        .states
        .iter()
        .map(|s| (s.as_str(), crate::report::svg::state_colour(s)))
        .collect();
    let script = format!(
        "const STATE_COLOURS = {};\n{TRIAL_JS}",
        inline_json(&colours)
    );
    page(&title, &body, &inline_json(replay), &script)
}

/// The page of a batch.
pub(super) fn batch_page(data: &BatchData<'_>) -> String {
    let body = format!(
        "<h1>{}</h1>\n<p class=\"sub\">{}</p>\n<div id=\"summary\"></div>\n\
         <div id=\"filters\"></div>\n<canvas id=\"paths\"></canvas>\n\
         <div id=\"picked\">click a path to pick its trial</div>\n\
         <h2>time to source</h2>\n<canvas id=\"histogram\"></canvas>\n\
         <h2>trials with a replay page</h2>\n<div id=\"list\"></div>\n<div id=\"notes\"></div>\n",
        escape(&data.title),
        escape(&data.dir)
    );
    page(&data.title, &body, &inline_json(data), BATCH_JS)
}

/// `svg` with a `viewBox` from its outer `width` and `height` when it has none, so that the page
/// can scale it to its width instead of cropping it.
pub(super) fn scalable(svg: &str) -> String {
    let Some(end) = svg.find('>') else {
        return svg.to_string();
    };
    let head = &svg[..end];
    let attr = |name: &str| {
        let key = format!(" {name}=\"");
        let at = head.find(&key)? + key.len();
        head[at..].split('"').next()?.parse::<f64>().ok()
    };
    match (head.contains("viewBox"), attr("width"), attr("height")) {
        (false, Some(w), Some(h)) => format!("{head} viewBox=\"0 0 {w} {h}\"{}", &svg[end..]),
        _ => svg.to_string(),
    }
}

/// The page of a directory of batches, with its own figures (`(file name, SVG)`).
pub(super) fn batches_page(data: &BatchesData, figures: &[(String, String)]) -> String {
    let draws = if data.groups.is_empty() {
        ""
    } else {
        "<h2>over the training draws: one dot per draw (click a dot for its batch), the box from \
         the first to the third quartile, the bar at the median, the line over the range</h2>\n\
         <div id=\"draws\"></div>\n"
    };
    let mut body = format!(
        "<h1>{}</h1>\n{draws}<h2>success rate, 95 % Wilson interval (click a batch for its view)</h2>\n\
         <div id=\"rates\"></div>\n<div id=\"notes\"></div>\n",
        escape(&data.title)
    );
    for (name, svg) in figures {
        // The figure as the command drew it; its XML declaration has no place inside HTML.
        let svg = svg.trim_start_matches(|c| c != '<');
        let svg = match svg.strip_prefix("<?xml") {
            Some(rest) => rest.split_once("?>").map_or(rest, |(_, r)| r),
            None => svg,
        };
        body.push_str(&format!(
            "<h2>{}</h2>\n<div class=\"figure\">{}</div>\n",
            escape(name),
            scalable(svg)
        ));
    }
    page(&data.title, &body, &inline_json(data), BATCHES_JS)
}
