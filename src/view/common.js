// Shared by every page: the status element a headless browser reads, the data, the arena.
"use strict";
const statusEl = document.getElementById("status");
const errors = [];
function reportError(text) {
  errors.push(text);
  statusEl.textContent = "error: " + errors.join("\nerror: ");
}
window.onerror = function (message, source, line) {
  reportError(message + " (line " + line + ")");
};
window.addEventListener("unhandledrejection", function (e) { reportError(String(e.reason)); });
// Called when the page is drawn: "ok", what it shows, and the milliseconds since navigation.
function ready(detail) {
  if (errors.length === 0) {
    statusEl.textContent = "ok " + (detail || "") + " ready_ms " + performance.now().toFixed(0);
  }
}
const DATA = JSON.parse(document.getElementById("data").textContent);

// World metres to canvas pixels, the field fitted into `widthPx` with a margin; y up.
function makeView(canvas, arena, widthPx) {
  const f = arena.field_m;
  const margin = 16;
  const scale = (widthPx - 2 * margin) / (f[1] - f[0]);
  const heightPx = Math.round((f[3] - f[2]) * scale + 2 * margin);
  canvas.width = widthPx;
  canvas.height = heightPx;
  return {
    ctx: canvas.getContext("2d"),
    scale: scale,
    x: function (xm) { return margin + (xm - f[0]) * scale; },
    y: function (ym) { return heightPx - margin - (ym - f[2]) * scale; },
    w: widthPx,
    h: heightPx,
  };
}

function drawArena(v, arena) {
  const c = v.ctx;
  const f = arena.field_m;
  c.fillStyle = "#fff";
  c.fillRect(0, 0, v.w, v.h);
  c.strokeStyle = "#333";
  c.lineWidth = arena.boundary === "walls" ? 3 : 1;
  c.setLineDash(arena.boundary === "walls" ? [] : [6, 4]);
  if (arena.polygon_m) {
    // A turned or polygon field: its outline inside the frame of its bounding box.
    c.beginPath();
    arena.polygon_m.forEach(function (p, i) {
      if (i === 0) c.moveTo(v.x(p[0]), v.y(p[1])); else c.lineTo(v.x(p[0]), v.y(p[1]));
    });
    c.closePath();
    c.stroke();
  } else {
    c.strokeRect(v.x(f[0]), v.y(f[3]), (f[1] - f[0]) * v.scale, (f[3] - f[2]) * v.scale);
  }
  c.setLineDash([]);
  c.fillStyle = "#999";
  for (const o of arena.obstacles) {
    if (o.shape === "circle") {
      c.beginPath();
      c.arc(v.x(o.x_m), v.y(o.y_m), o.radius_m * v.scale, 0, 2 * Math.PI);
      c.fill();
    } else {
      c.save();
      c.translate(v.x(o.x_m), v.y(o.y_m));
      c.rotate(-(o.angle_rad || 0));
      c.fillRect(-o.size_x_m * v.scale / 2, -o.size_y_m * v.scale / 2,
        o.size_x_m * v.scale, o.size_y_m * v.scale);
      c.restore();
    }
  }
  const sx = v.x(arena.source_m[0]), sy = v.y(arena.source_m[1]);
  c.strokeStyle = "#2a2";
  c.setLineDash([4, 4]);
  c.beginPath();
  c.arc(sx, sy, arena.success_radius_m * v.scale, 0, 2 * Math.PI);
  c.stroke();
  c.setLineDash([]);
  c.fillStyle = "#d00";
  c.beginPath();
  c.arc(sx, sy, 4, 0, 2 * Math.PI);
  c.fill();
  // The fan's direction, top left.
  const a = arena.wind_direction_rad;
  c.strokeStyle = "#06c";
  c.lineWidth = 2;
  c.beginPath();
  c.moveTo(30 - 14 * Math.cos(a), 26 + 14 * Math.sin(a));
  c.lineTo(30 + 14 * Math.cos(a), 26 - 14 * Math.sin(a));
  c.stroke();
  c.fillStyle = "#06c";
  c.fillText("wind", 50, 30);
}

const OUTCOME_COLOURS = {
  success: "#1a9850", left_field: "#f46d43", timeout: "#4575b4", numerical_error: "#d73027",
};
const PALETTE = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d",
  "#666666", "#1f78b4", "#b2df8a"];

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
  if (text !== undefined) e.textContent = text;
  return e;
}
function pct(x) { return (100 * x).toFixed(1) + " %"; }
