// A directory of batches (sweep, rehearsal, tunnel): each batch's rate with its 95 % interval,
// linking to the batch's own page.
(function () {
  const D = DATA;
  const NS = "http://www.w3.org/2000/svg";
  const rowH = 26, L = 300, W = 520, T = 24;
  const svg = document.createElementNS(NS, "svg");
  svg.setAttribute("width", L + W + 300);
  svg.setAttribute("height", T + rowH * D.batches.length + 10);
  function add(parent, tag, attrs, text) {
    const e = document.createElementNS(NS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    parent.appendChild(e);
    return e;
  }
  for (let p = 0; p <= 100; p += 20) {
    const x = L + W * p / 100;
    add(svg, "line", { x1: x, x2: x, y1: T - 6, y2: T + rowH * D.batches.length, stroke: "#ddd" });
    add(svg, "text", { x: x - 10, y: T - 10, "font-size": 11 }, p + " %");
  }
  D.batches.forEach(function (b, k) {
    const y = T + rowH * k + rowH / 2;
    const a = add(svg, "a", { href: b.page });
    add(a, "text", { x: 4, y: y + 4, "font-size": 12, fill: "#06c" },
      b.dir + " (" + b.controller + ", scale " + b.scale + ")");
    add(a, "line", { x1: L + W * b.ci[0], x2: L + W * b.ci[1], y1: y, y2: y, stroke: "#333",
      "stroke-width": 2 });
    add(a, "circle", { cx: L + W * b.rate, cy: y, r: 5, fill: "#1a9850" });
    let label = b.successes + "/" + b.n + " = " + pct(b.rate);
    if (b.paper) {
      // the paper's figure: a red diamond, and whether it lies inside the interval
      const px = L + W * b.paper[1];
      add(svg, "path", { d: "M" + px + " " + (y - 6) + " l5 6 l-5 6 l-5 -6 z", fill: "#d73027" },
        undefined);
      const inside = b.paper[1] >= b.ci[0] && b.paper[1] <= b.ci[1];
      label += "; " + b.paper[0] + (inside ? " (inside)" : " (outside)");
    }
    add(svg, "text", { x: L + W + 8, y: y + 4, "font-size": 12 }, label);
  });
  document.getElementById("rates").appendChild(svg);

  // A run over training draws: per cell, one dot per draw on the spread over the draws.
  const groups = D.groups || [];
  let dots = 0;
  if (groups.length > 0) {
    const gH = 38;
    const g = document.createElementNS(NS, "svg");
    g.setAttribute("width", L + W + 380);
    g.setAttribute("height", T + gH * groups.length + 10);
    for (let p = 0; p <= 100; p += 20) {
      const x = L + W * p / 100;
      add(g, "line", { x1: x, x2: x, y1: T - 6, y2: T + gH * groups.length, stroke: "#ddd" });
      add(g, "text", { x: x - 10, y: T - 10, "font-size": 11 }, p + " %");
    }
    groups.forEach(function (c, k) {
      const y = T + gH * k + gH / 2;
      const s = c.spread;
      const X = function (r) { return L + W * r; };
      add(g, "text", { x: 4, y: y + 4, "font-size": 12 },
        c.cell === c.controller ? c.cell : c.cell + " (" + c.controller + ")");
      add(g, "line", { x1: X(s.rate_min), x2: X(s.rate_max), y1: y, y2: y, stroke: "#999" });
      add(g, "rect", { x: X(s.rate_q1), y: y - 7, width: Math.max(1, X(s.rate_q3) - X(s.rate_q1)),
        height: 14, fill: "#cfe2f3", stroke: "#4575b4" });
      add(g, "line", { x1: X(s.rate_median), x2: X(s.rate_median), y1: y - 9, y2: y + 9,
        stroke: "#000", "stroke-width": 2 });
      c.draws.forEach(function (d, j) {
        // spread the dots of equal rates apart vertically, so every draw stays visible
        const dy = (j - (c.draws.length - 1) / 2) * Math.min(3, 12 / Math.max(1, c.draws.length));
        const a = add(g, "a", { href: d.page });
        add(a, "circle", { class: "draw-dot", cx: X(d.rate), cy: y + dy, r: 4, fill: "#1a9850",
          "fill-opacity": 0.8, stroke: "#fff" });
        add(a, "title", {}, "draw " + d.draw + ": " + d.successes + "/" + d.n + " = " + pct(d.rate));
        dots += 1;
      });
      const nd = c.draws.length;
      const first = nd === 1 ? "1 draw: " + pct(s.rate_median) : nd + " draws: median " +
        pct(s.rate_median) + " (range " + pct(s.rate_min) + " to " + pct(s.rate_max) + ")";
      let second = "pooled " + pct(s.pooled_rate) + " (" + pct(s.pooled_ci95[0]) + " to " +
        pct(s.pooled_ci95[1]) + ")";
      if (c.paper) {
        const px = X(c.paper[1]);
        add(g, "path", { d: "M" + px + " " + (y - 6) + " l5 6 l-5 6 l-5 -6 z", fill: "#d73027" },
          undefined);
        const inside = c.paper[1] >= s.rate_min && c.paper[1] <= s.rate_max;
        second += "; " + c.paper[0] + (inside ? ", inside the range" : ", outside the range");
      }
      add(g, "text", { x: L + W + 8, y: y - 2, "font-size": 12 }, first);
      add(g, "text", { x: L + W + 8, y: y + 12, "font-size": 11, fill: "#555" }, second);
    });
    document.getElementById("draws").appendChild(g);
  }
  const notes = document.getElementById("notes");
  D.notes.forEach(function (n) { notes.appendChild(el("p", {}, n)); });
  ready("batches " + D.batches.length +
    (groups.length > 0 ? "; over draws: " + groups.length + " cells, " + dots + " dots" : ""));
})();
