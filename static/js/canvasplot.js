// Canvas plots for grids and clouds of points: a heat map with a colour bar (continuous
// values) or categories (a legend beside the canvas), and a scatter plot. Axes have nice
// ticks and labels with units; the canvas follows its container's width and the device's
// pixel ratio. No library: uPlot draws lines over one x axis, these are 2-D grids.

export const BACKGROUND = "#ffffff";
/** Cells without a value (a failed case, an unbounded interval). */
export const MISSING = "#868e96";

// Viridis at nine stops (perceptually uniform, readable in grey and by most colour-blind eyes).
const VIRIDIS = ["#440154", "#472d7b", "#3b528b", "#2c728e", "#21918c", "#28ae80", "#5ec962",
                 "#addc30", "#fde725"].map((h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16)));

/** The colour of `t` in [0, 1] on viridis. */
export function viridis(t) {
  const x = Math.min(1, Math.max(0, Number.isFinite(t) ? t : 0)) * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(x)), f = x - i;
  const c = VIRIDIS[i].map((v, k) => Math.round(v + f * (VIRIDIS[i + 1][k] - v)));
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

/** Round tick values covering [lo, hi], about `n` of them. */
export function niceTicks(lo, hi, n) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / Math.max(1, n);
  const mag = 10 ** Math.floor(Math.log10(raw));
  const r = raw / mag;
  const step = (r >= 7.5 ? 10 : r >= 3.5 ? 5 : r >= 1.5 ? 2 : 1) * mag;
  const out = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) {
    out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  }
  return out;
}

function tickText(v) {
  return String(Number(v.toPrecision(6))).replace("-", "−");
}

const axisText = (a) => (a.unit ? `${a.label} [${a.unit}]` : a.label);

/** The extent of evenly spaced cell centres, half a cell beyond each end. */
function cellExtent(values) {
  const n = values.length;
  if (n === 1) {
    const h = Math.abs(values[0]) * 0.1 || 0.5;
    return [values[0] - h, values[0] + h];
  }
  const d = (values[n - 1] - values[0]) / (n - 1);
  const lo = values[0] - d / 2, hi = values[n - 1] + d / 2;
  return lo < hi ? [lo, hi] : [hi, lo];
}

function dataExtent(values) {
  const v = values.filter(Number.isFinite);
  if (!v.length) return [0, 1];
  let lo = Math.min(...v), hi = Math.max(...v);
  if (lo === hi) [lo, hi] = [lo - (Math.abs(lo) * 0.05 || 0.5), hi + (Math.abs(hi) * 0.05 || 0.5)];
  const pad = (hi - lo) * 0.05;
  return [lo - pad, hi + pad];
}

/**
 * A plot on a canvas in `node`. `set(spec)` draws one of
 *   {kind: "heatmap", x: {label, unit, values}, y: {...}, color(i, j) → CSS colour,
 *    bar: {label, unit, min, max, log} | null, marker: {x, y, label} | null}
 *   {kind: "scatter", x: {label, unit}, y: {label, unit}, points: [{x, y, color}],
 *    vline: {x, label} | null}
 *   {kind: "lines", x: {label, unit}, y: {label, unit}, lines: [{x: [...], y: [...], color}]}
 *    (curves in the plane, e.g. an orbit on a phase portrait; null breaks a line)
 * and `pick(px, py)` answers which cell or point is under a canvas position.
 */
export class CanvasPlot {
  constructor(node, { height = 380, label = "plot" } = {}) {
    this.node = node;
    this.height = height;
    this.canvas = document.createElement("canvas");
    this.canvas.setAttribute("role", "img");
    this.canvas.setAttribute("aria-label", label);
    node.append(this.canvas);
    this.spec = null;
    new ResizeObserver(() => this.draw()).observe(node);
  }

  set(spec) {
    this.spec = spec;
    this.draw();
  }

  _layout(width) {
    const bar = this.spec && this.spec.bar ? 78 : 0;
    const left = 62, right = 12 + bar, top = 12, bottom = 46;
    return { left, top, width: Math.max(40, width - left - right), height: this.height - top - bottom,
             barX: width - bar + 14 };
  }

  draw() {
    const width = Math.max(240, Math.floor(this.node.clientWidth || 300));
    const dpr = window.devicePixelRatio || 1;
    const c = this.canvas;
    c.width = Math.round(width * dpr);
    c.height = Math.round(this.height * dpr);
    c.style.width = `${width}px`;
    c.style.height = `${this.height}px`;
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = BACKGROUND;
    ctx.fillRect(0, 0, width, this.height);
    c.dataset.drawn = "";
    if (!this.spec) return;
    const box = (this.box = this._layout(width));
    ctx.font = "12px system-ui, sans-serif";
    if (this.spec.kind === "heatmap") this._heatmap(ctx, box);
    else if (this.spec.kind === "lines") this._lines(ctx, box);
    else this._scatter(ctx, box);
    c.dataset.drawn = this.spec.kind;
  }

  _scales(box, xr, yr) {
    this.sx = (v) => box.left + ((v - xr[0]) / (xr[1] - xr[0])) * box.width;
    this.sy = (v) => box.top + box.height - ((v - yr[0]) / (yr[1] - yr[0])) * box.height;
    this.xr = xr;
    this.yr = yr;
  }

  _heatmap(ctx, box) {
    const { x, y, color, bar, marker } = this.spec;
    this._scales(box, cellExtent(x.values), cellExtent(y.values));
    const nx = x.values.length, ny = y.values.length;
    const cw = box.width / nx, ch = box.height / ny;
    const flipX = x.values[nx - 1] < x.values[0], flipY = y.values[ny - 1] < y.values[0];
    let cells = 0;
    for (let i = 0; i < nx; i++) {
      for (let j = 0; j < ny; j++) {
        const col = flipX ? nx - 1 - i : i, row = flipY ? j : ny - 1 - j;
        ctx.fillStyle = color(i, j);
        // Cells overlap by a fraction of a pixel so that no seams show.
        ctx.fillRect(box.left + col * cw, box.top + row * ch, cw + 0.5, ch + 0.5);
        cells += 1;
      }
    }
    this.canvas.dataset.cells = String(cells);
    this._grid = { nx, ny, cw, ch, flipX, flipY };
    if (marker) {
      const px = this.sx(marker.x), py = this.sy(marker.y);
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 4;
      this._cross(ctx, px, py);
      ctx.strokeStyle = "#d9480f";
      ctx.lineWidth = 2;
      this._cross(ctx, px, py);
    }
    this._axes(ctx, box);
    if (bar) this._colorBar(ctx, box, bar);
  }

  _cross(ctx, px, py) {
    ctx.beginPath();
    ctx.moveTo(px - 7, py);
    ctx.lineTo(px + 7, py);
    ctx.moveTo(px, py - 7);
    ctx.lineTo(px, py + 7);
    ctx.stroke();
  }

  _scatter(ctx, box) {
    const { points, vline } = this.spec;
    this._scales(box, dataExtent(points.map((p) => p.x)), dataExtent(points.map((p) => p.y)));
    this._axes(ctx, box, true);
    if (vline && vline.x > this.xr[0] && vline.x < this.xr[1]) {
      const px = this.sx(vline.x);
      ctx.save();
      ctx.strokeStyle = "#c92a2a";
      ctx.setLineDash([5, 4]);
      ctx.beginPath();
      ctx.moveTo(px, box.top);
      ctx.lineTo(px, box.top + box.height);
      ctx.stroke();
      ctx.restore();
    }
    for (const p of points) {
      ctx.fillStyle = p.color;
      ctx.beginPath();
      ctx.arc(this.sx(p.x), this.sy(p.y), 3, 0, 2 * Math.PI);
      ctx.fill();
    }
    this.canvas.dataset.points = String(points.length);
  }

  _lines(ctx, box) {
    const { lines } = this.spec;
    this._scales(box, dataExtent(lines.flatMap((l) => l.x)), dataExtent(lines.flatMap((l) => l.y)));
    this._axes(ctx, box, true);
    ctx.save();
    ctx.beginPath();
    ctx.rect(box.left, box.top, box.width, box.height);
    ctx.clip();
    ctx.lineWidth = 1.5;
    let samples = 0;
    for (const l of lines) {
      ctx.strokeStyle = l.color;
      ctx.beginPath();
      let pen = false;
      for (let i = 0; i < l.x.length; i++) {
        if (!Number.isFinite(l.x[i]) || !Number.isFinite(l.y[i])) { pen = false; continue; }
        const px = this.sx(l.x[i]), py = this.sy(l.y[i]);
        if (pen) ctx.lineTo(px, py);
        else ctx.moveTo(px, py);
        pen = true;
        samples += 1;
      }
      ctx.stroke();
    }
    ctx.restore();
    this.canvas.dataset.lines = String(lines.length);
    this.canvas.dataset.points = String(samples);
  }

  _axes(ctx, box, grid = false) {
    const { x, y } = this.spec;
    ctx.fillStyle = "#333";
    ctx.strokeStyle = "#333";
    ctx.lineWidth = 1;
    ctx.strokeRect(box.left + 0.5, box.top + 0.5, box.width, box.height);
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const v of niceTicks(this.xr[0], this.xr[1], Math.max(2, Math.floor(box.width / 70)))) {
      const px = Math.round(this.sx(v)) + 0.5;
      if (grid) this._gridLine(ctx, px, box.top, px, box.top + box.height);
      ctx.beginPath();
      ctx.moveTo(px, box.top + box.height);
      ctx.lineTo(px, box.top + box.height + 5);
      ctx.stroke();
      ctx.fillText(tickText(v), px, box.top + box.height + 7);
    }
    ctx.fillText(axisText(x), box.left + box.width / 2, box.top + box.height + 26);
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const v of niceTicks(this.yr[0], this.yr[1], Math.max(2, Math.floor(box.height / 45)))) {
      const py = Math.round(this.sy(v)) + 0.5;
      if (grid) this._gridLine(ctx, box.left, py, box.left + box.width, py);
      ctx.beginPath();
      ctx.moveTo(box.left - 5, py);
      ctx.lineTo(box.left, py);
      ctx.stroke();
      ctx.fillText(tickText(v), box.left - 7, py);
    }
    ctx.save();
    ctx.translate(14, box.top + box.height / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.fillText(axisText(y), 0, 0);
    ctx.restore();
  }

  _gridLine(ctx, x0, y0, x1, y1) {
    ctx.save();
    ctx.strokeStyle = "#e5e5e5";
    ctx.beginPath();
    ctx.moveTo(x0, y0);
    ctx.lineTo(x1, y1);
    ctx.stroke();
    ctx.restore();
  }

  _colorBar(ctx, box, bar) {
    const x0 = box.barX, w = 14, top = box.top, h = box.height;
    for (let k = 0; k < h; k++) {
      ctx.fillStyle = viridis(1 - k / (h - 1));
      ctx.fillRect(x0, top + k, w, 1.5);
    }
    ctx.strokeStyle = "#333";
    ctx.strokeRect(x0 + 0.5, top + 0.5, w, h);
    const lo = bar.min, hi = bar.max > bar.min ? bar.max : bar.min + 1;
    ctx.fillStyle = "#333";
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    for (const v of niceTicks(lo, hi, Math.max(2, Math.floor(h / 50)))) {
      const py = top + h - ((v - lo) / (hi - lo)) * h;
      ctx.fillText(tickText(v), x0 + w + 4, py);
    }
    ctx.save();
    ctx.translate(x0 - 5, top + h / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.textBaseline = "bottom";
    ctx.fillText(axisText(bar), 0, 0);
    ctx.restore();
  }

  /** The heat-map cell {i, j} or the nearest scatter point {index} under canvas CSS pixels. */
  pick(px, py) {
    const b = this.box;
    if (!this.spec || !b || px < b.left || px > b.left + b.width || py < b.top || py > b.top + b.height) return null;
    if (this.spec.kind === "heatmap") {
      const g = this._grid;
      const col = Math.min(g.nx - 1, Math.floor((px - b.left) / g.cw));
      const row = Math.min(g.ny - 1, Math.floor((py - b.top) / g.ch));
      return { i: g.flipX ? g.nx - 1 - col : col, j: g.flipY ? row : g.ny - 1 - row };
    }
    if (!this.spec.points) return null;
    let best = null, dist = 64;
    this.spec.points.forEach((p, index) => {
      const d = (this.sx(p.x) - px) ** 2 + (this.sy(p.y) - py) ** 2;
      if (d < dist) [best, dist] = [{ index }, d];
    });
    return best;
  }
}
