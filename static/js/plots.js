// Plots: uPlot line charts that follow their container's width, a shading hook for
// regions between two curves, and an SVG unit-circle plot for eigenvalues.

import uPlot from "../vendor/uplot/uPlot.esm.js";

export const COLORS = ["#1f5fbf", "#d9480f", "#2b8a3e", "#862e9c", "#c2255c", "#0b7285", "#5f3dc4",
                       "#e67700"];

function sizeOf(node, height) {
  return { width: Math.max(200, Math.floor(node.clientWidth || 300)), height };
}

/**
 * A line chart in `node`.
 *   series: [{label, stroke?, dash?, width?, points?}] (one per y array)
 *   x: {label, unit}, y: {label, unit}; shade: (u) => [{x, lo, hi, fill}] regions to fill.
 * Returns {setData(x, ys), plot, destroy()}.
 */
export function linePlot(node, { title = "", x, y, series, height = 220, shade = null, overlay = null, xTime = false }) {
  const opts = {
    title,
    ...sizeOf(node, height),
    scales: { x: { time: xTime } },
    axes: [
      { label: x.unit ? `${x.label} [${x.unit}]` : x.label, stroke: "#333", grid: { stroke: "#e5e5e5" } },
      { label: y.unit ? `${y.label} [${y.unit}]` : y.label, stroke: "#333", grid: { stroke: "#e5e5e5" },
        size: 60 },
    ],
    series: [{ label: x.label }, ...series.map((s, i) => ({
      label: s.label,
      stroke: s.stroke || COLORS[i % COLORS.length],
      width: s.width ?? 1.5,
      dash: s.dash,
      points: s.points || { show: false },
      spanGaps: false,
    }))],
    legend: { live: true },
    cursor: { drag: { x: true, y: false } },
    hooks: {
      ...(shade ? { drawClear: [(u) => drawShade(u, shade(u))] } : {}),
      ...(overlay ? { draw: [(u) => drawOverlay(u, overlay(u))] } : {}),
    },
  };
  const plot = new uPlot(opts, [[], ...series.map(() => [])], node);
  const ro = new ResizeObserver(() => {
    const s = sizeOf(node, height);
    if (s.width !== plot.width) plot.setSize(s);
  });
  ro.observe(node);
  return {
    plot,
    setData(xs, ys) {
      plot.setData([xs, ...ys]);
    },
    destroy() {
      ro.disconnect();
      plot.destroy();
    },
  };
}

/**
 * A line chart whose series follow the data: `setData(x, ys, labels, y)` draws one series
 * per label (a walker's joints or motors), rebuilding the chart when the labels or the y
 * axis ({label, unit}, default the one given here) change. Same options as `linePlot`
 * without `series`; `points`: draw each sample as a point.
 */
export function seriesPlot(node, { points = null, ...opts }) {
  let current = null, key = null;
  return {
    get plot() { return current?.plot ?? null; },
    setData(xs, ys, labels, y = opts.y) {
      const k = JSON.stringify([labels, y]);
      if (k !== key) {
        current?.destroy();
        node.replaceChildren();
        current = linePlot(node, { ...opts, y, series: labels.map((label) => ({ label, points: points ?? undefined })) });
        key = k;
      }
      current.setData(xs, ys);
      node.dataset.series = String(labels.length);
      node.dataset.labels = labels.join("|");
    },
  };
}

/** Polylines on their own x samples (data coordinates), over the plot's series. */
function drawOverlay(u, lines) {
  const ctx = u.ctx;
  ctx.save();
  ctx.beginPath();
  ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
  ctx.clip();
  for (const { x, y, stroke, width = 2, dash = [] } of lines || []) {
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < x.length; i++) {
      if (y[i] === null || !Number.isFinite(y[i])) { pen = false; continue; }
      const px = u.valToPos(x[i], "x", true), py = u.valToPos(y[i], "y", true);
      if (pen) ctx.lineTo(px, py);
      else ctx.moveTo(px, py);
      pen = true;
    }
    ctx.strokeStyle = stroke;
    ctx.lineWidth = width * (window.devicePixelRatio || 1);
    ctx.setLineDash(dash);
    ctx.stroke();
  }
  ctx.restore();
}

/** Fill between `lo[i]` and `hi[i]` over `x[i]` (data coordinates; ±Infinity clipped). */
function drawShade(u, regions) {
  const ctx = u.ctx;
  ctx.save();
  ctx.beginPath();
  ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
  ctx.clip();
  for (const { x, lo, hi, fill } of regions || []) {
    if (!x || x.length < 2) continue;
    const yMin = u.scales.y.min, yMax = u.scales.y.max;
    const clip = (v) => Math.min(Math.max(v, yMin - (yMax - yMin)), yMax + (yMax - yMin));
    ctx.beginPath();
    for (let i = 0; i < x.length; i++) {
      const px = u.valToPos(x[i], "x", true), py = u.valToPos(clip(hi[i]), "y", true);
      if (i === 0) ctx.moveTo(px, py);
      else ctx.lineTo(px, py);
    }
    for (let i = x.length - 1; i >= 0; i--) {
      ctx.lineTo(u.valToPos(x[i], "x", true), u.valToPos(clip(lo[i]), "y", true));
    }
    ctx.closePath();
    ctx.fillStyle = fill;
    ctx.fill();
  }
  ctx.restore();
}

const SVG = "http://www.w3.org/2000/svg";
export function svg(tag, attrs = {}) {
  const n = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) n.setAttribute(k, v);
  return n;
}

/** Eigenvalues ([re, im] pairs) against the unit circle, in an SVG inside `node`. */
export function unitCircle(node, eigenvalues) {
  node.replaceChildren();
  const r = Math.max(1.2, ...eigenvalues.map(([re, im]) => Math.hypot(re, im) * 1.1));
  const s = svg("svg", { viewBox: `${-r} ${-r} ${2 * r} ${2 * r}`, role: "img", class: "unit-circle",
                         "aria-label": "eigenvalues of the return map and the unit circle" });
  const w = r / 120;
  s.append(svg("line", { x1: -r, y1: 0, x2: r, y2: 0, stroke: "#aaa", "stroke-width": w }));
  s.append(svg("line", { x1: 0, y1: -r, x2: 0, y2: r, stroke: "#aaa", "stroke-width": w }));
  s.append(svg("circle", { cx: 0, cy: 0, r: 1, fill: "none", stroke: "#555", "stroke-width": 2 * w }));
  eigenvalues.forEach(([re, im], i) => {
    const inside = Math.hypot(re, im) < 1;
    const c = svg("circle", { cx: re, cy: -im, r: 5 * w, fill: inside ? "#2b8a3e" : "#c92a2a",
                              class: "eigenvalue" });
    const t = svg("title");
    t.textContent = `λ${i + 1} = ${re.toFixed(6)} ${im < 0 ? "−" : "+"} ${Math.abs(im).toFixed(6)}i`;
    c.append(t);
    s.append(c);
  });
  node.append(s);
}
