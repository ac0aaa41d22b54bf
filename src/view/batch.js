// A batch: every trial's path by outcome, the summary, the time-to-source histogram; a click
// picks the nearest path, and its replay page when it has one. `#trial=I` picks trial I.
(function () {
  const D = DATA;
  const view = makeView(document.getElementById("paths"), D.arena, 900);
  const S = D.summary;
  // Paths: decode the differences once into world metres.
  const paths = D.trials.map(function (tr) {
    const xs = [], ys = [];
    let x = 0, y = 0;
    for (let j = 0; j + 1 < tr.p.length; j += 2) {
      x += tr.p[j]; y += tr.p[j + 1];
      xs.push(x / 1000); ys.push(y / 1000);
    }
    return { xs: xs, ys: ys };
  });
  // Real trajectories (a rehearsal's reference), decoded the same way.
  const real = (D.real || []).map(function (p) {
    const xs = [], ys = [];
    let x = 0, y = 0;
    for (let j = 0; j + 1 < p.length; j += 2) {
      x += p[j]; y += p[j + 1];
      xs.push(x / 1000); ys.push(y / 1000);
    }
    return { xs: xs, ys: ys };
  });
  const shown = {};
  const outcomes = Object.keys(S.outcomes);
  outcomes.forEach(function (o) { shown[o] = true; });
  let picked = -1;

  const summary = document.getElementById("summary");
  const table = el("table");
  function row(k, v) {
    const r = el("tr");
    r.appendChild(el("th", {}, k));
    r.appendChild(el("td", {}, v));
    table.appendChild(r);
  }
  row("success rate", pct(S.rate) + " (" + S.successes + " of " + S.n + "; 95 % interval " +
    pct(S.rate_ci95[0]) + " to " + pct(S.rate_ci95[1]) + ")");
  row("outcomes", outcomes.map(function (o) { return o + " " + S.outcomes[o]; }).join(", "));
  if (S.time_to_source_s) {
    const q = S.time_to_source_s;
    row("time to source", "median " + q.median.toFixed(1) + " s (quartiles " + q.q1.toFixed(1) +
      " to " + q.q3.toFixed(1) + " s)");
  }
  if (S.sinuosity_mean != null) {
    row("sinuosity", S.sinuosity_mean.toFixed(2) + " (sd " +
      (S.sinuosity_sd != null ? S.sinuosity_sd.toFixed(2) : "-") + ")");
  }
  summary.appendChild(table);

  const filters = document.getElementById("filters");
  outcomes.forEach(function (o) {
    const label = el("label");
    const box = el("input", { type: "checkbox" });
    box.checked = true;
    box.onchange = function () { shown[o] = box.checked; draw(); };
    label.appendChild(box);
    label.appendChild(el("span", { class: "swatch", style: "background:" + (OUTCOME_COLOURS[o] || "#000") }));
    label.appendChild(document.createTextNode(o + " (" + S.outcomes[o] + ")"));
    filters.appendChild(label);
  });
  if (real.length) {
    const label = el("label");
    label.appendChild(el("span", { class: "swatch", style: "background:#000" }));
    label.appendChild(document.createTextNode(real.length + " real trajectories, dashed (" +
      D.real_label + ")"));
    label.id = "real-legend";
    filters.appendChild(label);
  }

  function strokePath(c, p) {
    c.beginPath();
    for (let j = 0; j < p.xs.length; j++) {
      const x = view.x(p.xs[j]), y = view.y(p.ys[j]);
      if (j === 0) c.moveTo(x, y); else c.lineTo(x, y);
    }
    c.stroke();
  }
  function draw() {
    drawArena(view, D.arena);
    const c = view.ctx;
    c.lineWidth = 1;
    c.globalAlpha = D.trials.length > 200 ? 0.25 : 0.6;
    D.trials.forEach(function (tr, k) {
      if (!shown[tr.o]) return;
      c.strokeStyle = OUTCOME_COLOURS[tr.o] || "#000";
      strokePath(c, paths[k]);
    });
    c.globalAlpha = 1;
    if (real.length) {
      c.lineWidth = 2;
      c.strokeStyle = "#000";
      c.setLineDash([6, 4]);
      real.forEach(function (p) { strokePath(c, p); });
      c.setLineDash([]);
    }
    if (picked >= 0) {
      c.lineWidth = 3;
      c.strokeStyle = "#000";
      strokePath(c, paths[picked]);
    }
  }

  const pickedEl = document.getElementById("picked");
  function pick(k) {
    picked = k;
    draw();
    pickedEl.textContent = "";
    if (k < 0) return;
    const tr = D.trials[k];
    pickedEl.appendChild(document.createTextNode("trial " + tr.i + ": " + tr.o + " after " +
      tr.t.toFixed(1) + " s. "));
    if (tr.page) {
      pickedEl.appendChild(el("a", { href: tr.page, id: "replay-link" }, "open its replay"));
    } else {
      pickedEl.appendChild(document.createTextNode("No replay page yet; write one with "));
      pickedEl.appendChild(el("code", {}, "cpt-arena view " + D.dir + " --trial " + tr.i));
    }
  }
  document.getElementById("paths").addEventListener("click", function (e) {
    const r = e.target.getBoundingClientRect();
    const mx = e.clientX - r.left, my = e.clientY - r.top;
    let best = -1, bestD = 144; // within 12 px
    D.trials.forEach(function (tr, k) {
      if (!shown[tr.o]) return;
      const p = paths[k];
      for (let j = 0; j < p.xs.length; j++) {
        const dx = view.x(p.xs[j]) - mx, dy = view.y(p.ys[j]) - my;
        const d = dx * dx + dy * dy;
        if (d < bestD) { bestD = d; best = k; }
      }
    });
    pick(best);
  });

  // Histogram of the time to source, 30 bins over the time limit.
  (function () {
    const canvas = document.getElementById("histogram");
    canvas.width = 900; canvas.height = 160;
    const c = canvas.getContext("2d");
    const bins = 30, limit = D.arena.time_limit_s;
    const counts = new Array(bins).fill(0);
    D.trials.forEach(function (tr) {
      if (tr.tts != null) counts[Math.min(bins - 1, Math.floor(tr.tts / limit * bins))]++;
    });
    const top = Math.max(1, Math.max.apply(null, counts));
    const L = 40, B = 20, W = (canvas.width - L - 10) / bins;
    c.fillStyle = "#fff"; c.fillRect(0, 0, canvas.width, canvas.height);
    c.fillStyle = OUTCOME_COLOURS.success;
    counts.forEach(function (k, b) {
      const h = (canvas.height - B - 10) * k / top;
      c.fillRect(L + b * W + 1, canvas.height - B - h, W - 2, h);
    });
    c.fillStyle = "#222";
    c.fillText(String(top), 4, 16);
    c.fillText("0", 4, canvas.height - B);
    c.fillText("0 s", L, canvas.height - 6);
    c.fillText(limit.toFixed(0) + " s", canvas.width - 40, canvas.height - 6);
  })();

  const list = document.getElementById("list");
  D.trials.forEach(function (tr) {
    if (tr.page) list.appendChild(el("a", { href: tr.page }, tr.i + " (" + tr.o + ")"));
  });
  const notes = document.getElementById("notes");
  D.notes.forEach(function (n) { notes.appendChild(el("p", {}, n)); });

  const m = /trial=(\d+)/.exec(location.hash);
  const k = m ? D.trials.findIndex(function (tr) { return tr.i === Number(m[1]); }) : -1;
  if (k >= 0) pick(k); else draw();
  ready("batch " + D.trials.length + " trials");
})();
