// The φ(θ) editor: the constraint q2 = φ(q1) drawn from the server's samples, with the
// Bézier coefficients ϑ_i as draggable handles at their abscissae θ0 + i (θf − θ0)/n
// (the monotone formulation, docs/theory.md §7.2). Mouse/touch: drag a handle up or down.
// Keyboard: Tab to a handle; ↑/↓ move it by 0.01 rad (Shift: 0.1, Alt: 0.001); ←/→ go to
// the neighbouring handle; Home/End to the first/last. The same editor draws one output
// h_d(θ) of a general walker (its labels given to the constructor).

import { svg } from "./plots.js";

const PAD = { left: 56, right: 14, top: 12, bottom: 38 };

const COMPASS_LABELS = {
  x: "θ = q1, stance angle [rad]", y: "q2 = φ(θ) [rad]",
  group: "constraint φ(θ): swing angle q2 against stance angle q1", handle: "Bézier coefficient",
};

export class BezierEditor extends EventTarget {
  /** `labels`: {x, y} axis labels, `group` the editor's and `handle` each handle's name. */
  constructor(node, labels = {}) {
    super();
    this.node = node;
    this.labels = { ...COMPASS_LABELS, ...labels };
    this.constraint = null;
    this.curve = null; // {theta, phi} from POST /api/constraints/evaluate
    this.range = null;
    this.dragging = null;
    this.focusIndex = null;
    this.el = svg("svg", { class: "bezier-editor", role: "group", "aria-label": this.labels.group });
    node.append(this.el);
    new ResizeObserver(() => this.draw()).observe(node);
  }

  /** Show `constraint` ({kind, coefficients?, theta0, thetaf, slope?, offset?}). */
  set(constraint, { keepRange = false } = {}) {
    this.constraint = constraint;
    if (!keepRange || !this.range) this.range = this._autoRange();
    this.draw();
  }

  setCurve(curve) {
    this.curve = curve;
    if (!this.dragging) this.range = this._autoRange();
    this.draw();
  }

  _values() {
    const c = this.constraint;
    if (!c) return [];
    if (c.kind === "bezier") return c.coefficients;
    return [c.slope * c.theta0 + c.offset, c.slope * c.thetaf + c.offset];
  }

  _autoRange() {
    const c = this.constraint;
    if (!c) return null;
    const ys = [...this._values(), ...(this.curve ? this.curve.phi : [])];
    let lo = Math.min(...ys), hi = Math.max(...ys);
    const pad = Math.max(0.1, 0.15 * (hi - lo));
    const span = c.thetaf - c.theta0;
    return { x0: c.theta0 - 0.06 * span, x1: c.thetaf + 0.06 * span, y0: lo - pad, y1: hi + pad };
  }

  _size() {
    const w = Math.max(260, this.node.clientWidth || 400);
    return { w, h: Math.round(Math.min(340, Math.max(220, w * 0.55))) };
  }

  _sx(x) {
    const { w } = this._size(), r = this.range;
    return PAD.left + ((x - r.x0) / (r.x1 - r.x0)) * (w - PAD.left - PAD.right);
  }

  _sy(y) {
    const { h } = this._size(), r = this.range;
    return PAD.top + ((r.y1 - y) / (r.y1 - r.y0)) * (h - PAD.top - PAD.bottom);
  }

  _fromSy(py) {
    const { h } = this._size(), r = this.range;
    return r.y1 - ((py - PAD.top) / (h - PAD.top - PAD.bottom)) * (r.y1 - r.y0);
  }

  _abscissae() {
    const c = this.constraint, n = this._values().length - 1;
    return this._values().map((_, i) => c.theta0 + (i / n) * (c.thetaf - c.theta0));
  }

  draw() {
    const c = this.constraint;
    if (!c || !this.range) return;
    const { w, h } = this._size();
    const r = this.range;
    this.el.setAttribute("viewBox", `0 0 ${w} ${h}`);
    this.el.setAttribute("width", w);
    this.el.setAttribute("height", h);
    const focused = this.el.contains(document.activeElement) ? document.activeElement.dataset.index : null;
    this.el.replaceChildren();
    this._axes(w, h, r);
    if (this.curve) {
      const d = this.curve.theta.map((t, i) => `${i ? "L" : "M"}${this._sx(t).toFixed(1)},${this._sy(this.curve.phi[i]).toFixed(1)}`);
      this.el.append(svg("path", { d: d.join(""), class: "curve" }));
    }
    if (c.kind !== "bezier") return;
    const xs = this._abscissae();
    const poly = xs.map((x, i) => `${this._sx(x).toFixed(1)},${this._sy(c.coefficients[i]).toFixed(1)}`).join(" ");
    this.el.append(svg("polyline", { points: poly, class: "control-polygon" }));
    c.coefficients.forEach((v, i) => {
      const handle = svg("circle", {
        cx: this._sx(xs[i]), cy: this._sy(v), r: 8, class: "handle", tabindex: 0, role: "slider",
        "data-index": i, "aria-label": `${this.labels.handle} ϑ${i} [rad]`,
        "aria-valuenow": v.toFixed(4), "aria-valuetext": `ϑ${i} = ${v.toFixed(4)} rad`,
        "aria-valuemin": r.y0.toFixed(3), "aria-valuemax": r.y1.toFixed(3),
      });
      handle.addEventListener("pointerdown", (e) => this._start(e, i));
      handle.addEventListener("keydown", (e) => this._key(e, i));
      this.el.append(handle);
    });
    if (focused !== null && focused !== undefined) {
      this.el.querySelector(`[data-index="${focused}"]`)?.focus();
    }
  }

  _axes(w, h, r) {
    const g = svg("g", { class: "axes" });
    g.append(svg("rect", { x: PAD.left, y: PAD.top, width: w - PAD.left - PAD.right,
                           height: h - PAD.top - PAD.bottom, class: "frame" }));
    const xt = ticks(r.x0, r.x1, 5);
    const digits = Math.max(2, decimals(xt));
    for (const t of xt) {
      const x = this._sx(t);
      g.append(svg("line", { x1: x, x2: x, y1: PAD.top, y2: h - PAD.bottom, class: "grid" }));
      const label = svg("text", { x, y: h - PAD.bottom + 14, "text-anchor": "middle", class: "tick-x" });
      label.textContent = t.toFixed(digits);
      g.append(label);
    }
    for (const t of ticks(r.y0, r.y1, 5)) {
      const y = this._sy(t);
      g.append(svg("line", { x1: PAD.left, x2: w - PAD.right, y1: y, y2: y, class: "grid" }));
      const label = svg("text", { x: PAD.left - 6, y: y + 4, "text-anchor": "end" });
      label.textContent = t.toFixed(2);
      g.append(label);
    }
    const xl = svg("text", { x: (PAD.left + w - PAD.right) / 2, y: h - 6, "text-anchor": "middle", class: "axis-label" });
    xl.textContent = this.labels.x;
    const yl = svg("text", { x: 12, y: (PAD.top + h - PAD.bottom) / 2, "text-anchor": "middle", class: "axis-label",
                             transform: `rotate(-90 12 ${(PAD.top + h - PAD.bottom) / 2})` });
    yl.textContent = this.labels.y;
    g.append(xl, yl);
    this.el.append(g);
  }

  _start(e, i) {
    // Capture on the <svg>, not the handle: every redraw replaces the handles.
    e.preventDefault();
    e.currentTarget.focus();
    const svgEl = this.el;
    svgEl.setPointerCapture(e.pointerId);
    this.dragging = i;
    const move = (ev) => {
      if (ev.pointerId !== e.pointerId) return;
      const rect = svgEl.getBoundingClientRect();
      const scale = this._size().h / rect.height;
      this._setValue(i, this._fromSy((ev.clientY - rect.top) * scale), "drag");
    };
    const end = (ev) => {
      if (ev.pointerId !== e.pointerId) return;
      this.dragging = null;
      svgEl.removeEventListener("pointermove", move);
      svgEl.removeEventListener("pointerup", end);
      svgEl.removeEventListener("pointercancel", end);
      this.dispatchEvent(new CustomEvent("dragend"));
    };
    svgEl.addEventListener("pointermove", move);
    svgEl.addEventListener("pointerup", end);
    svgEl.addEventListener("pointercancel", end);
  }

  _key(e, i) {
    const step = e.shiftKey ? 0.1 : e.altKey ? 0.001 : 0.01;
    const n = this.constraint.coefficients.length;
    const go = (j) => this.el.querySelector(`[data-index="${j}"]`)?.focus();
    if (e.key === "ArrowUp" || e.key === "ArrowDown") {
      e.preventDefault();
      const v = this.constraint.coefficients[i] + (e.key === "ArrowUp" ? step : -step);
      this._setValue(i, v, "key");
    } else if (e.key === "ArrowLeft" || e.key === "ArrowRight") {
      e.preventDefault();
      go(Math.min(n - 1, Math.max(0, i + (e.key === "ArrowRight" ? 1 : -1))));
    } else if (e.key === "Home" || e.key === "End") {
      e.preventDefault();
      go(e.key === "Home" ? 0 : n - 1);
    }
  }

  _setValue(i, value, how) {
    const coefficients = [...this.constraint.coefficients];
    coefficients[i] = Math.round(value * 1e6) / 1e6;
    this.constraint = { ...this.constraint, coefficients };
    this.draw();
    this.dispatchEvent(new CustomEvent("edit", { detail: { index: i, value: coefficients[i], how, coefficients } }));
  }
}

/** About `n` round tick values covering [a, b]. */
export function ticks(a, b, n) {
  const raw = (b - a) / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  // The "nice" step nearest to the raw one (not the next larger: that can leave two ticks).
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag)
    .reduce((best, s) => (Math.abs(Math.log(s / raw)) < Math.abs(Math.log(best / raw)) ? s : best));
  const out = [];
  for (let t = Math.ceil(a / step) * step; t <= b + 1e-12; t += step) out.push(Math.round(t / step) * step);
  return out;
}

/** Decimals that tell evenly spaced ticks apart (0.025 steps need three). */
function decimals(ts) {
  if (ts.length < 2) return 2;
  const step = Math.abs(ts[1] - ts[0]);
  for (let d = 0; d < 6; d++) if (Math.abs(Math.round(step * 10 ** d) - step * 10 ** d) < 1e-6) return d;
  return 6;
}
