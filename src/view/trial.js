// The replay of one trial: arena, plume snapshot, path by state, the robot; the sensor and the
// commands below, all at the slider's time. `#t=SECONDS` or `#t=end` in the address sets it;
// `#t=0&play` plays from there.
(function () {
  const R = DATA;
  const S = R.samples;
  const n = S.t_ms.length;
  const endS = Math.max(R.trial.end_time_s, n ? S.t_ms[n - 1] / 1000 : 0);
  const view = makeView(document.getElementById("arena"), R.arena, 900);
  const stateColour = R.states.map(function (s, k) {
    return STATE_COLOURS[s] || PALETTE[k % PALETTE.length];
  });
  const ROBOT = "#ff00ff"; // a colour nothing else uses, so a test can find the robot

  const legend = document.getElementById("legend");
  R.states.forEach(function (s, k) {
    const item = el("span");
    item.appendChild(el("span", { class: "swatch", style: "background:" + stateColour[k] }));
    item.appendChild(document.createTextNode(s));
    legend.appendChild(item);
  });
  legend.appendChild(el("span", {}, "outcome: " + R.trial.outcome +
    (R.trial.time_to_source_s != null ? " at " + R.trial.time_to_source_s.toFixed(1) + " s" : "")));

  // Index of the last entry of sorted `times` (ms) at or before t (s); -1 before the first.
  function at(times, tS) {
    const t = tS * 1000 + 1e-6;
    let lo = 0, hi = times.length - 1, found = -1;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1;
      if (times[mid] <= t) { found = mid; lo = mid + 1; } else hi = mid - 1;
    }
    return found;
  }

  const FIL_NORM = Math.pow(2 * Math.PI, 1.5);
  function drawPlume(tS) {
    const k = at(R.plume.t_ms, tS);
    if (k < 0) return;
    const c = view.ctx;
    const fr = R.plume.frames[k];
    for (let j = 0; j + 2 < fr.length; j += 3) {
      const sigma = fr[j + 2] / 1000;
      const peak = R.plume.amount_ppm_m3 / (FIL_NORM * sigma * sigma * sigma);
      const alpha = Math.min(0.6, 0.05 + peak / 200);
      c.fillStyle = "rgba(40,110,230," + alpha.toFixed(3) + ")";
      c.beginPath();
      c.arc(view.x(fr[j] / 1000), view.y(fr[j + 1] / 1000), Math.max(1.5, 2 * sigma * view.scale),
        0, 2 * Math.PI);
      c.fill();
    }
  }

  function drawPath(k) {
    const c = view.ctx;
    c.lineWidth = 1;
    c.strokeStyle = "#ccc";
    c.beginPath();
    for (let i = 0; i < n; i++) {
      const x = view.x(S.x_mm[i] / 1000), y = view.y(S.y_mm[i] / 1000);
      if (i === 0) c.moveTo(x, y); else c.lineTo(x, y);
    }
    c.stroke();
    c.lineWidth = 2.5;
    for (let i = 1; i <= k; i++) {
      c.strokeStyle = stateColour[S.state[i]];
      c.beginPath();
      c.moveTo(view.x(S.x_mm[i - 1] / 1000), view.y(S.y_mm[i - 1] / 1000));
      c.lineTo(view.x(S.x_mm[i] / 1000), view.y(S.y_mm[i] / 1000));
      c.stroke();
    }
  }

  function drawBody(k) {
    if (k < 0) return;
    const c = view.ctx;
    const h = S.heading_mrad[k] / 1000;
    c.save();
    c.translate(view.x(S.x_mm[k] / 1000), view.y(S.y_mm[k] / 1000));
    c.rotate(-h);
    c.scale(view.scale / 1000, -view.scale / 1000); // body millimetres, y left
    c.fillStyle = ROBOT;
    c.beginPath();
    if (R.body.footprint_mm.length > 2) {
      R.body.footprint_mm.forEach(function (p, i) {
        if (i === 0) c.moveTo(p[0], p[1]); else c.lineTo(p[0], p[1]);
      });
      c.closePath();
    } else {
      c.arc(0, 0, Math.max(R.body.radius_mm, 6000 / view.scale), 0, 2 * Math.PI);
    }
    c.fill();
    c.strokeStyle = "#000";
    c.lineWidth = 2000 / view.scale;
    c.beginPath();
    c.moveTo(0, 0);
    c.lineTo(Math.max(R.body.sensor_mm[0], 1) * 1.4 + 20, 0);
    c.stroke();
    c.fillStyle = "#0a0";
    c.beginPath();
    c.arc(R.body.sensor_mm[0], R.body.sensor_mm[1], 4000 / view.scale, 0, 2 * Math.PI);
    c.fill();
    c.restore();
  }

  let tNow = 0, playing = false, lastWall = 0;
  const playButton = document.getElementById("play");

  // A chart of series over the trial's time, with a cursor.
  function makeChart(id, title, series, unit) {
    const canvas = document.getElementById(id);
    canvas.width = 900;
    canvas.height = 150;
    let lo = Infinity, hi = -Infinity;
    for (const s of series) for (const v of s.y) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { hi = lo + 1; }
    const L = 56, Rm = 10, T = 18, B = 20;
    const px = function (t) { return L + (t / endS) * (canvas.width - L - Rm); };
    const py = function (v) { return T + (1 - (v - lo) / (hi - lo)) * (canvas.height - T - B); };
    const c = canvas.getContext("2d");
    // A click on a chart moves the replay to that time.
    canvas.addEventListener("click", function (e) {
      const x = e.clientX - canvas.getBoundingClientRect().left;
      playing = false;
      playButton.textContent = "play";
      frame(((x - L) / (canvas.width - L - Rm)) * endS);
    });
    return function (tS) {
      c.fillStyle = "#fff";
      c.fillRect(0, 0, canvas.width, canvas.height);
      c.fillStyle = "#222";
      c.fillText(title + " (" + unit + ")", L, 12);
      c.fillText(hi.toPrecision(3), 2, T + 4);
      c.fillText(lo.toPrecision(3), 2, canvas.height - B);
      c.fillText("0 s", L, canvas.height - 6);
      c.fillText(endS.toFixed(0) + " s", canvas.width - 40, canvas.height - 6);
      series.forEach(function (s, j) {
        c.strokeStyle = s.colour;
        c.lineWidth = 1;
        c.beginPath();
        for (let i = 0; i < s.t.length; i++) {
          const x = px(s.t[i] / 1000), y = py(s.y[i]);
          if (i === 0) c.moveTo(x, y); else c.lineTo(x, y);
        }
        c.stroke();
        c.fillStyle = s.colour;
        c.fillText(s.name, L + 240 + 90 * j, 12);
      });
      c.strokeStyle = "#000";
      c.beginPath();
      c.moveTo(px(tS), T);
      c.lineTo(px(tS), canvas.height - B);
      c.stroke();
    };
  }
  const C = R.commands;
  const drawVolts = makeChart("volts", "sensor", [
    { name: "volts", t: S.t_ms, y: S.mv.map(function (v) { return v / 1000; }), colour: "#c60" },
  ], "V");
  const drawCommands = makeChart("commands", "commanded velocity, body frame", [
    { name: "vx forward", t: C.t_ms, y: C.vx_mmps, colour: "#1b9e77" },
    { name: "vy left", t: C.t_ms, y: C.vy_mmps, colour: "#d95f02" },
  ], "mm/s");
  const drawTurn = makeChart("turn", "commanded turn rate", [
    { name: "wz", t: C.t_ms, y: C.wz_mradps.map(function (w) { return w / 1000; }), colour: "#7570b3" },
  ], "rad/s");

  const slider = document.getElementById("slider");
  slider.max = endS.toFixed(1);
  const timeLabel = document.getElementById("time");
  const speedSel = document.getElementById("speed");
  [1, 2, 4, 8, 16, 32].forEach(function (s) {
    speedSel.appendChild(el("option", { value: String(s) }, s + "x"));
  });
  speedSel.value = "8";

  function frame(tS) {
    tNow = Math.max(0, Math.min(endS, tS));
    const k = at(S.t_ms, tNow);
    drawArena(view, R.arena);
    drawPlume(tNow);
    drawPath(k);
    drawBody(Math.max(k, 0));
    drawVolts(tNow);
    drawCommands(tNow);
    drawTurn(tNow);
    slider.value = tNow.toFixed(1);
    const state = k >= 0 ? R.states[S.state[k]] : "";
    const volts = k >= 0 ? (S.mv[k] / 1000).toFixed(3) + " V" : "";
    timeLabel.textContent = tNow.toFixed(1) + " s / " + endS.toFixed(1) + " s  " + state + "  " + volts;
    statusEl.dataset.t = tNow.toFixed(2);
  }
  function tick(wall) {
    if (!playing) return;
    const dt = lastWall ? (wall - lastWall) / 1000 : 0;
    lastWall = wall;
    frame(tNow + dt * Number(speedSel.value));
    if (tNow >= endS) { playing = false; playButton.textContent = "play"; return; }
    requestAnimationFrame(tick);
  }
  playButton.onclick = function () {
    playing = !playing;
    playButton.textContent = playing ? "pause" : "play";
    if (playing) {
      if (tNow >= endS) tNow = 0;
      lastWall = 0;
      requestAnimationFrame(tick);
    }
  };
  slider.oninput = function () { playing = false; playButton.textContent = "play"; frame(Number(slider.value)); };
  function fromHash() {
    const m = /t=([^&]+)/.exec(location.hash);
    if (!m) return 0;
    if (m[1] === "end") return endS;
    const v = Number(m[1]);
    return isFinite(v) ? v : 0;
  }
  window.addEventListener("hashchange", function () { frame(fromHash()); });
  frame(fromHash());
  if (/(^#|&)play\b/.test(location.hash)) playButton.onclick();
  ready("trial " + R.trial.index + " samples " + n + " snapshots " + R.plume.t_ms.length);
})();
