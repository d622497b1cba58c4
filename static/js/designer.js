// The gait designer: a virtual constraint q2 = φ(q1) (Bézier or linear, docs/theory.md §7) and,
// after every edit, what the server computes from it (docs/theory.md §8–10): α, β, γ; the phase
// portrait Z = θ̇² = Γ Z0 + Ψ for several entry speeds with the unreachable region
// shaded; the admissible entry-speed interval and which limits bind; δ and the restricted
// return map Z⁺ ↦ δ²(Γ Z⁺ + Ψ) with its fixed point and stability.
//
// Endpoints: POST /api/constraints/evaluate (φ samples), POST /api/zero-dynamics, and
// GET /api/gaits for the named HZD gaits when the server has it.
//
// "Design for" switches to the walker picked in the Walkers tab (RABBIT, the three-link
// walker, a URDF): one editor per motor (output_editors.js) for its outputs
// y = H₀ q − h_d(θ), and the same portrait, interval, δ, Z* and return map, from the
// general walker's answers of the same endpoints (docs/theory.md §13). `loadOutputs` puts
// a found gait (POST /api/gaits/optimize's `constraint`) into the editors.

import * as api from "./api.js";
import { BezierEditor } from "./bezier_editor.js";
import { el, field, fmt, setStatus, showFieldErrors } from "./dom.js";
import { OutputEditors } from "./output_editors.js";
import { linePlot } from "./plots.js";

const HALF_PI = Math.PI / 2;
/** The walker presets that are the compass gait (the left panel's walker). */
const COMPASS_PRESETS = new Set(["seed", "goswami", "heavy_hip"]);
/** A quintic on the course notes' flat-ground line q2 = −2 q1 (gaitcore's default Bézier). */
function defaultBezier() {
  const theta0 = HALF_PI - 0.25, thetaf = HALF_PI + 0.25;
  const coefficients = [0, 1, 2, 3, 4, 5].map((i) => -2 * (theta0 + (i / 5) * (thetaf - theta0)));
  return { kind: "bezier", coefficients, theta0, thetaf };
}

function defaultLinear() {
  return { kind: "linear", slope: -2, offset: 0, theta0: HALF_PI - 0.25, thetaf: HALF_PI + 0.25 };
}

/** Degree elevation (exact: the same curve with one more coefficient). */
function elevate(c) {
  const n = c.length - 1;
  return Array.from({ length: n + 2 }, (_, i) =>
    i === 0 ? c[0] : i === n + 1 ? c[n] : (i / (n + 1)) * c[i - 1] + (1 - i / (n + 1)) * c[i]);
}

/** de Casteljau at t ∈ [0, 1] (only to reseat handles when the degree is lowered). */
function bezierAt(c, t) {
  let b = [...c];
  for (let k = b.length - 1; k > 0; k--) for (let i = 0; i < k; i++) b[i] = (1 - t) * b[i] + t * b[i + 1];
  return b[0];
}

function withDegree(constraint, degree) {
  let c = [...constraint.coefficients];
  if (degree === c.length - 1) return constraint;
  if (degree > c.length - 1) {
    while (c.length - 1 < degree) c = elevate(c);
  } else {
    c = Array.from({ length: degree + 1 }, (_, i) => bezierAt(c, i / degree));
  }
  return { ...constraint, coefficients: c };
}

const slopes = (c) => {
  const n = c.coefficients.length - 1, span = c.thetaf - c.theta0;
  return [n * (c.coefficients[1] - c.coefficients[0]) / span, n * (c.coefficients[n] - c.coefficients[n - 1]) / span];
};

/** The named HZD gaits the server knows: the `name` enum of its GaitSpec schema. */
function gaitNames() {
  const p = api.loadedSchemas().GaitSpec?.properties?.name;
  if (!p) return [];
  return p.enum || (p.const !== undefined ? [p.const] : []);
}

const LIMIT_TEXT = {
  none: "nothing", positive_speed: "θ̇² > 0 (the walker gets over)", torque: "the hip-torque limit",
  normal_force: "the normal-force limit", friction: "the friction cone",
};

/** A binding limit's name as the API gives it ("torque:left_knee" for a general walker). */
function limitText(name) {
  if (name in LIMIT_TEXT) return LIMIT_TEXT[name];
  const joint = /^torque:(.+)$/.exec(name || "");
  return joint ? `the torque limit of ${joint[1]}` : name;
}

export class Designer extends EventTarget {
  constructor(root, store, model) {
    super();
    this.root = root;
    this.store = store;
    this.model = model;
    this.gaits = [];
    this.seq = 0;
    this.controllers = [];
    this.result = null;
    this.mode = "compass";
    this.walkers = null;
  }

  async init() {
    this._build();
    const hasZD = api.has("/api/zero-dynamics", "post");
    const hasEval = api.has("/api/constraints/evaluate", "post");
    const missing = [];
    if (!hasZD) missing.push(api.notAvailable("Zero dynamics, interval and δ", "POST /api/zero-dynamics"));
    if (!hasEval) missing.push(api.notAvailable("The φ(θ) curve", "POST /api/constraints/evaluate"));
    this.available = { zd: hasZD, evaluate: hasEval };
    if (missing.length) setStatus(this.availability, missing.join(" "), "warn");
    this.gaits = gaitNames();
    this._fillSources();
    await this.start();
    this.model.addEventListener("model", () => this.refresh());
  }

  /** Load the scenario's gait; a scenario without one starts from the first named gait. */
  async start() {
    const g = this.store.s.gait;
    if (!g.constraint) {
      const name = this.gaits.includes(g.source) ? g.source : this.gaits[0];
      let constraint = null;
      if (name && this.available.evaluate) {
        try {
          constraint = await this._resolveGait(name);
        } catch (err) {
          setStatus(this.status, `gait "${name}": ${err.message}`, "error");
        }
      }
      this.store.update((s) => {
        s.gait = constraint ? { source: name, constraint } : { source: "custom", constraint: defaultBezier() };
        if (constraint && this.gaitDesign) s.design.slope = this.gaitDesign.slope;
      });
    }
    // A scenario with outputs designs the page's walker: shown once the Walkers tab has it
    // (restoreOutputs).
    if (this.store.s.outputs === null || this.store.s.outputs === undefined) this.load();
  }

  /** Show the scenario's outputs for the Walkers tab's walker (after start-up, a link, an
   * import); a scenario without them keeps the compass gait's designer. */
  async restoreOutputs() {
    const outputs = this.store.s.outputs;
    if (outputs === null || outputs === undefined) return;
    if (!this.walkers || !this.walkers.description) {
      this.store.update((s) => { s.outputs = null; }, { source: "designer" });
      this.load();
      return;
    }
    await this.loadOutputs(outputs, null, { record: false });
  }

  _build() {
    const r = this.root;
    this.availability = el("p", { class: "status", hidden: true });
    this.status = el("p", { class: "status", role: "status", "aria-live": "polite", hidden: true });
    this.f = {
      source: field({ id: "gait-source", label: "Start from", options: [], onChange: (v) => this.chooseSource(v) }),
      kind: field({ id: "gait-kind", label: "Constraint", options: [["bezier", "Bézier"], ["linear", "linear q2 = a q1 + b"]],
                    onChange: (v) => this.setKind(v) }),
      degree: field({ id: "gait-degree", label: "Degree n", min: 3, max: 9, step: 1,
                      hint: "3 … 9; raising it keeps the curve", onChange: (v) => this.setDegree(v) }),
      theta0: field({ id: "gait-theta0", name: "theta0", label: "θ0, start", unit: "rad", step: 0.01, onChange: () => this.setRange() }),
      thetaf: field({ id: "gait-thetaf", name: "thetaf", label: "θf, end", unit: "rad", step: 0.01, onChange: () => this.setRange() }),
      slope_start: field({ id: "gait-slope-start", label: "φ′(θ0), start slope", step: 0.05, onChange: () => this.setSlopes() }),
      slope_end: field({ id: "gait-slope-end", label: "φ′(θf), end slope", step: 0.05, onChange: () => this.setSlopes() }),
      line_slope: field({ id: "gait-slope", name: "slope", label: "a, slope", step: 0.05, onChange: () => this.setLine() }),
      offset: field({ id: "gait-offset", name: "offset", label: "b, offset", unit: "rad", step: 0.01, onChange: () => this.setLine() }),
      ground: field({ id: "design-slope", name: "slope", label: "Ground slope", unit: "rad", step: 0.005,
                      hint: "0 is flat; > 0 descends; the contact forces are resolved on it", onChange: () => this.setLimits() }),
      u_max: field({ id: "design-umax", name: "u_max", label: "Torque limit |u| ≤", unit: "N·m", optional: true, min: 0,
                     hint: "empty: no limit", onChange: () => this.setLimits() }),
      mu: field({ id: "design-mu", name: "mu", label: "Friction μ", optional: true, min: 0, hint: "empty: no limit",
                  onChange: () => this.setLimits() }),
      min_normal_force: field({ id: "design-fn", name: "min_normal_force", label: "Normal force F_n ≥", unit: "N",
                                optional: true, hint: "empty: no limit", onChange: () => this.setLimits() }),
    };
    this.f.family = field({ id: "design-family", label: "Design for", value: "compass",
                            options: [["compass", "the compass gait (left panel)"]],
                            onChange: (v) => this.useFamily(v) });
    this.f.step_length = field({ id: "outputs-step", name: "step_length", label: "Initial design's step", unit: "m",
                                 value: 0.3, min: 0, max: 5, step: 0.05,
                                 hint: "feet apart at the strike; straight-line outputs" });
    this.restartButton = el("button", { type: "button", class: "secondary", id: "outputs-restart",
                                        text: "Start from the initial design", onclick: () => this._startWalker() });
    // The outputs as the HZD controller holds them (its constraint has no kind): walked in
    // Simulate, as the compass gait's VHC walks the compass designer's curve.
    this.simulateButton = el("button", { type: "button", class: "secondary", id: "outputs-simulate",
                                         text: "Simulate these outputs", onclick: () => {
        const { kind: _, ...gait } = this.store.s.outputs ?? {};
        if (this.store.s.outputs) this.dispatchEvent(new CustomEvent("simulate-outputs", { detail: gait }));
      } });
    const f = this.f;
    this.outputs = new OutputEditors();
    this.outputs.addEventListener("edit", () => this._outputsEdited());
    this.outputs.addEventListener("dragend", () => this._dragEnded());
    this.editorNode = el("div", { class: "plot editor-host" });
    this.editor = new BezierEditor(this.editorNode);
    this.editor.addEventListener("edit", (e) => this._coefficientsEdited(e.detail.coefficients));
    this.editor.addEventListener("dragend", () => this._dragEnded());
    this.coeffList = el("p", { class: "coefficients mono", id: "gait-coefficients" });
    this.history = { undo: [], redo: [], at: 0, dragging: false };
    this.undoButton = el("button", { type: "button", class: "secondary", id: "gait-undo", text: "↶ Undo", disabled: true,
                                     title: "Undo the last change of the gait (Ctrl+Z)", onclick: () => this.undo() });
    this.redoButton = el("button", { type: "button", class: "secondary", id: "gait-redo", text: "↷ Redo", disabled: true,
                                     title: "Redo (Ctrl+Shift+Z or Ctrl+Y)", onclick: () => this.redo() });
    r.addEventListener("keydown", (e) => {
      if (!(e.ctrlKey || e.metaKey) || e.target.matches("input[type=text], input[type=number]")) return;
      const key = e.key.toLowerCase();
      if (key === "z" && !e.shiftKey) this.undo();
      else if (key === "y" || (key === "z" && e.shiftKey)) this.redo();
      else return;
      e.preventDefault();
    });

    this.bezierFields = el("div", { class: "field-grid" }, f.degree.root, f.slope_start.root, f.slope_end.root);
    this.lineFields = el("div", { class: "field-grid" }, f.line_slope.root, f.offset.root);
    this.compassFields = el("div", { class: "field-grid" }, f.source.root, f.kind.root, f.theta0.root, f.thetaf.root);
    this.walkerFields = el("div", { class: "field-grid", hidden: true }, f.step_length.root,
                           el("div", { class: "actions" }, this.restartButton, this.simulateButton));
    const controls = el("div", { class: "designer-controls" },
      el("div", { class: "field-grid" }, f.family.root),
      this.compassFields, this.walkerFields, this.bezierFields, this.lineFields,
      el("details", { class: "limits", open: true }, el("summary", { text: "Limits and ground" }),
        el("div", { class: "field-grid" }, f.ground.root, f.u_max.root, f.mu.root, f.min_normal_force.root)));

    this.readout = el("dl", { class: "readout", id: "design-readout" });
    this.plots = {
      abg: el("div", { class: "plot", id: "plot-abg" }),
      portrait: el("div", { class: "plot", id: "plot-portrait" }),
      map: el("div", { class: "plot", id: "plot-return-map" }),
    };
    // Undo and redo step through the compass gait's and the outputs' edits alike; the row
    // sits under the editor shown (_showFamily).
    this.historyRow = el("div", { class: "actions", id: "design-history" }, this.undoButton, this.redoButton);
    this.compassEditor = el("figure", { class: "card" }, el("figcaption", { text: "Constraint φ(θ): drag a handle, or focus it and use ↑/↓ (Shift ×10, Alt ×0.1), ←/→ for the next" }),
      this.editorNode, this.coeffList, this.historyRow);
    r.append(
      el("h2", { text: "Gait designer" }), this.availability, controls, this.compassEditor, this.outputs.root,
      this.status,
      el("section", { class: "card", "aria-labelledby": "readout-h" }, el("h3", { id: "readout-h", text: "Entry speeds, impact and fixed point" }), this.readout),
      el("div", { class: "plot-grid" },
        el("figure", { class: "card" }, el("figcaption", { text: "Phase portrait: θ̇² along the step for several entry speeds; shaded: reached from no admissible entry speed" }), this.plots.portrait,
          this.orbitNote = el("p", { class: "hint", id: "portrait-orbit" })),
        el("figure", { class: "card" }, el("figcaption", { text: "Restricted return map Z⁺ₖ ↦ Z⁺ₖ₊₁ = δ²(Γ Z⁺ₖ + Ψ); shaded: outside the admissible interval" }), this.plots.map),
        el("figure", { class: "card" }, el("figcaption", { text: "Zero dynamics α θ̈ + β θ̇² + γ = 0: coefficients along the step" }), this.plots.abg)));

    this.abgPlot = linePlot(this.plots.abg, {
      x: { label: "θ", unit: "rad" }, y: { label: "α, β [kg·m²], γ", unit: "N·m" },
      series: [{ label: "α" }, { label: "β" }, { label: "γ" }],
    });
    this.portraitShade = [];
    this.portraitPlot = linePlot(this.plots.portrait, {
      x: { label: "θ", unit: "rad" }, y: { label: "θ̇²", unit: "rad²/s²" }, series: [], height: 260,
      shade: () => this.portraitShade,
    });
    this.mapShade = [];
    this.mapPlot = linePlot(this.plots.map, {
      x: { label: "Z⁺ₖ", unit: "rad²/s²" }, y: { label: "Z⁺ₖ₊₁", unit: "rad²/s²" },
      series: [{ label: "δ²(ΓZ + Ψ)", width: 2 }, { label: "identity", stroke: "#888", dash: [4, 4] },
               { label: "fixed point Z*", stroke: "#c92a2a", width: 0, points: { show: true, size: 10, fill: "#c92a2a" } }],
      shade: () => this.mapShade,
    });
  }

  _fillSources() {
    const opts = [...this.gaits.map((g) => [g, `HZD gait "${g}"`]), ["linear", "seed line q2 = −2 q1"],
                  ["custom", "custom"]];
    this.f.source.input.replaceChildren(...opts.map(([v, t]) => el("option", { value: v, text: t })));
    const help = this.gaits.length ? "named gaits are designed for the goswami walker"
      : `named HZD gaits: ${api.NOT_AVAILABLE}`;
    this.f.source.root.querySelector(".hint").textContent = help;
  }

  /** A named gait's curve as an editable Bézier (the server resolves {kind: "gait"}). */
  async _resolveGait(name) {
    const out = await api.post("/api/constraints/evaluate", { model: this.model.spec(), constraint: { kind: "gait", name }, num: 2 });
    const c = out.constraint;
    this.gaitDesign = out.gait || null;
    return c.kind === "bezier" ? { kind: "bezier", coefficients: c.coefficients, theta0: c.theta0, thetaf: c.thetaf }
      : { kind: "linear", slope: c.slope, offset: c.offset, theta0: c.theta0, thetaf: c.thetaf };
  }

  /** Put the scenario's gait into the controls and recompute. */
  load() {
    if (this.mode !== "compass") this._showFamily("compass");
    const { gait, design } = this.store.s;
    const c = gait.constraint, f = this.f;
    f.source.input.value = gait.source;
    f.kind.input.value = c.kind;
    f.theta0.input.value = Number(c.theta0.toFixed(6));
    f.thetaf.input.value = Number(c.thetaf.toFixed(6));
    this.bezierFields.hidden = c.kind !== "bezier";
    this.lineFields.hidden = c.kind !== "linear";
    if (c.kind === "bezier") {
      f.degree.input.value = c.coefficients.length - 1;
      this._showSlopes(c);
    } else {
      f.line_slope.input.value = c.slope;
      f.offset.input.value = c.offset;
    }
    f.ground.input.value = design.slope ?? 0;
    for (const k of ["u_max", "mu", "min_normal_force"]) f[k].input.value = design[k] ?? "";
    this.editor.set(c);
    this._showCoefficients(c);
    this.refresh();
  }

  _showSlopes(c) {
    const [s0, s1] = slopes(c);
    this.f.slope_start.input.value = s0.toFixed(4);
    this.f.slope_end.input.value = s1.toFixed(4);
  }

  _showCoefficients(c) {
    this.coeffList.textContent = c.kind === "bezier"
      ? `ϑ = [${c.coefficients.map((v) => v.toFixed(4)).join(", ")}] rad on θ ∈ [${c.theta0.toFixed(4)}, ${c.thetaf.toFixed(4)}]`
      : `q2 = ${c.slope} q1 + ${c.offset} on θ ∈ [${c.theta0}, ${c.thetaf}]`;
  }

  /** What undo restores: the compass gait and the outputs (null: the compass designer). */
  _snapshot() {
    return { gait: structuredClone(this.store.s.gait), outputs: structuredClone(this.store.s.outputs ?? null) };
  }

  /** Keep the design as it is before a change (one drag, however slow, or a burst of
   * edits is one step); `before`: a snapshot taken earlier (a change that waited for the
   * server). A change `alone` (a loaded gait, another source, kind or family: anything but
   * a drag or a typed edit) is a step of its own: it joins no burst before it, and the
   * next edit, however soon, starts another step. */
  _remember(before = null, { alone = before !== null } = {}) {
    const now = performance.now();
    const dragging = before === null && (this.mode === "walker" ? this.outputs.dragging : this.editor.dragging !== null);
    if (alone) this.history.at = -Infinity;
    const sameDrag = dragging && this.history.dragging;
    if (!sameDrag && (now - this.history.at > 400 || !this.history.undo.length)) {
      this.history.undo.push(before ?? this._snapshot());
      if (this.history.undo.length > 100) this.history.undo.shift();
    }
    this.history.dragging = dragging;
    this.history.at = alone ? -Infinity : now;
    this.history.redo = [];
    this._historyButtons();
  }

  _historyButtons() {
    this.undoButton.disabled = !this.history.undo.length;
    this.redoButton.disabled = !this.history.redo.length;
  }

  undo() { this._travel(this.history.undo, this.history.redo); }

  redo() { this._travel(this.history.redo, this.history.undo); }

  _travel(from, to) {
    if (!from.length) return;
    to.push(this._snapshot());
    const { gait, outputs } = from.pop();
    this.history.at = -Infinity;
    this.store.update((s) => { s.gait = gait; s.outputs = outputs; }, { source: "designer" });
    this._historyButtons();
    if (outputs !== null) {
      this.loadOutputs(outputs, null, { record: false });
      return;
    }
    this.load();
    this.dispatchEvent(new CustomEvent("gait"));
  }

  /** An output's handle moved (the editors hold the new constraint): the scenario follows. */
  _outputsEdited() {
    this._remember();
    this.store.update((s) => { s.outputs = structuredClone(this.outputs.constraint); }, { source: "designer" });
    this.refresh();
  }

  /** Load a constraint spec from elsewhere (a shape-sweep cell), with the design limits
   * it was analysed under; one step to undo. */
  loadConstraint(constraint, design = {}) {
    if (this.mode !== "compass") this._showFamily("compass");
    this._remember(null, { alone: true });
    this.store.update((s) => {
      s.gait = { source: "custom", constraint: structuredClone(constraint) };
      s.outputs = null;
      Object.assign(s.design, design);
    });
    this.load();
    this.dispatchEvent(new CustomEvent("gait"));
  }

  _set(constraint, source = "custom") {
    this._remember();
    this.store.update((s) => { s.gait = { source, constraint }; }, { source: "designer" });
    this.f.source.input.value = source;
    this._showCoefficients(constraint);
    this.refresh();
    this.dispatchEvent(new CustomEvent("gait"));
  }

  constraint() {
    return this.store.s.gait.constraint;
  }

  async chooseSource(name) {
    if (this.gaits.includes(name)) {
      let constraint;
      try {
        constraint = await this._resolveGait(name);
      } catch (err) {
        setStatus(this.status, `gait "${name}": ${err.message}`, "error");
        return;
      }
      // A named gait walks the ground it was designed for: the designer analyses it there.
      this._remember(null, { alone: true });
      this.store.update((s) => {
        s.gait = { source: name, constraint };
        if (this.gaitDesign) s.design.slope = this.gaitDesign.slope;
      });
    } else if (name === "linear") {
      this._remember(null, { alone: true });
      this.store.update((s) => { s.gait = { source: "linear", constraint: defaultLinear() }; });
    } else {
      return;
    }
    this.load();
    this.dispatchEvent(new CustomEvent("gait"));
  }

  setKind(kind) {
    const c = this.constraint();
    if (kind === c.kind) return;
    const next = kind === "linear"
      ? { kind, slope: slopes(c)[0] || -2, offset: c.coefficients[0] - (slopes(c)[0] || -2) * c.theta0,
          theta0: c.theta0, thetaf: c.thetaf }
      : { kind, theta0: c.theta0, thetaf: c.thetaf,
          coefficients: [0, 1, 2, 3, 4, 5].map((i) => c.slope * (c.theta0 + (i / 5) * (c.thetaf - c.theta0)) + c.offset) };
    this._remember(null, { alone: true });
    this.store.update((s) => { s.gait = { source: "custom", constraint: next }; });
    this.load();
  }

  setDegree(n) {
    const c = this.constraint();
    if (!Number.isInteger(n) || n < 3 || n > 9) return this.f.degree.setError("the degree must be an integer from 3 to 9");
    this.f.degree.setError(null);
    const next = withDegree(c, n);
    this.editor.set(next);
    this._showSlopes(next);
    this._set(next);
  }

  setRange() {
    const theta0 = this.f.theta0.value(), thetaf = this.f.thetaf.value();
    if (!Number.isFinite(theta0) || !Number.isFinite(thetaf)) return;
    const next = { ...this.constraint(), theta0, thetaf };
    this.editor.set(next);
    if (next.kind === "bezier") this._showSlopes(next);
    this._set(next);
  }

  setSlopes() {
    const c = this.constraint(), s0 = this.f.slope_start.value(), s1 = this.f.slope_end.value();
    if (!Number.isFinite(s0) || !Number.isFinite(s1)) return;
    const n = c.coefficients.length - 1, h = (c.thetaf - c.theta0) / n;
    const coefficients = [...c.coefficients];
    coefficients[1] = coefficients[0] + s0 * h;
    coefficients[n - 1] = coefficients[n] - s1 * h;
    const next = { ...c, coefficients };
    this.editor.set(next, { keepRange: true });
    this._set(next);
  }

  setLine() {
    const slope = this.f.line_slope.value(), offset = this.f.offset.value();
    if (!Number.isFinite(slope) || !Number.isFinite(offset)) return;
    const next = { ...this.constraint(), slope, offset };
    this.editor.set(next);
    this._set(next);
  }

  _coefficientsEdited(coefficients) {
    const next = { ...this.constraint(), coefficients };
    this._showSlopes(next);
    this._set(next);
  }

  setLimits() {
    const f = this.f;
    this.store.update((s) => {
      for (const k of ["u_max", "mu", "min_normal_force"]) s.design[k] = f[k].value();
      s.design.slope = f.ground.value();
    }, { source: "designer" });
    this.refresh();
  }

  /** The body of POST /api/zero-dynamics for the current scenario. */
  zeroDynamicsRequest(portrait = []) {
    const d = this.store.s.design;
    const walker = this.mode === "walker";
    const body = { model: walker ? this.walkerSpec : this.model.spec(),
                   constraint: walker ? this.outputs.constraint : this.constraint(), num: 501, max_points: 251,
                   portrait_z0: portrait };
    for (const k of ["u_max", "mu", "min_normal_force"]) if (d[k] !== null && d[k] !== undefined && d[k] !== "") body[k] = d[k];
    if (d.slope) body.slope = d.slope;
    return body;
  }

  /** Recompute everything from the server (latest edit wins; older answers are dropped). */
  refresh() {
    // One analysis in flight at most, plus the latest edit: an edit made while one runs
    // is asked for when it returns (edits in between are skipped, not queued).
    this._pending = true;
    if (!this._inFlight) this._next();
  }

  async _next() {
    this._inFlight = true;
    try {
      while (this._pending) {
        this._pending = false;
        await this._fetch();
      }
    } finally {
      this._inFlight = false;
    }
  }

  /**
   * One analysis: φ's samples (POST /api/constraints/evaluate) and the zero dynamics
   * (POST /api/zero-dynamics), both for the same edit, drawn as soon as they answer. The
   * portrait's entry speeds come from the last answer; when this answer moves the
   * interval or Z* and no newer edit waits, the portrait is asked for once more with speeds
   * from it (a second, later redraw; during a drag, once it ends), so an edit is drawn
   * after one round trip.
   */
  async _fetch() {
    const walker = this.mode === "walker";
    if (walker && !this.outputs.constraint) return;
    if (!walker && !this.model.valid) {
      setStatus(this.status, "Fix the walker's parameters first: the numbers and plots below are for the last "
        + "valid walker.", "warn");
      this.root.dataset.stale = "true";
      return;
    }
    const seq = ++this.seq;
    const ctrl = new AbortController();
    this.controllers = [ctrl];
    const constraint = walker ? this.outputs.constraint : this.constraint();
    const model = walker ? this.walkerSpec : this.model.spec();
    this.root.dataset.busy = "true";
    const opts = { signal: ctrl.signal };
    try {
      const curve = this.available.evaluate
        ? api.post("/api/constraints/evaluate", { model, constraint, num: 201 }, opts) : null;
      const speeds = this.result ? this._entrySpeeds(this.result) : [];
      const analysis = this.available.zd ? api.post("/api/zero-dynamics", this.zeroDynamicsRequest(speeds), opts) : null;
      const [sampled, zd] = await Promise.all([curve, analysis]);
      if (seq !== this.seq) return;
      if (sampled) {
        if (walker) this.outputs.setCurves(sampled);
        else this.editor.setCurve(sampled);
      }
      if (zd) this._show(zd);
      delete this.root.dataset.stale;
      this._clearErrors();
      setStatus(this.status, "");
      const dragging = walker ? this.outputs.dragging : this.editor.dragging !== null;
      if (zd && !this._pending && !dragging) await this._refine(seq, speeds, opts);
      this.root.dataset.seq = String(seq);
      this.root.dataset.state = zd ? "ok" : "curve-only";
    } catch (err) {
      if (err.name === "AbortError" || seq !== this.seq) return;
      if (err instanceof api.ApiError && err.status === 422) this._showErrors(err);
      else setStatus(this.status, err.message, "error");
      this.root.dataset.state = "error";
      this.root.dataset.stale = "true";
    } finally {
      if (seq === this.seq) delete this.root.dataset.busy;
    }
  }

  /** The portrait once more with entry speeds from the last answer, if they moved. */
  async _refine(seq, speeds, opts) {
    const fresh = this._entrySpeeds(this.result);
    if (sameSpeeds(speeds, fresh)) return;
    const again = await api.post("/api/zero-dynamics", this.zeroDynamicsRequest(fresh), opts);
    if (seq === this.seq) this._show(again);
  }

  /** A drag ended: its last answer's portrait gets the speeds it asks for. */
  async _dragEnded() {
    this.history.dragging = false; // the next drag is a step of its own
    if (this._inFlight || !this.result || !this.available.zd) return; // that analysis refines
    const seq = this.seq, speeds = this.result.portrait.map((c) => c.z0);
    this.root.dataset.busy = "true";
    try {
      await this._refine(seq, speeds, {});
    } catch (err) {
      if (seq === this.seq) setStatus(this.status, err.message, "error");
    } finally {
      if (seq === this.seq) delete this.root.dataset.busy;
    }
  }

  // -- a general walker's outputs ---------------------------------------------------------
  /** Offer the walker picked in the Walkers tab (walker.js's WalkerPanel) as "Design for". */
  attachWalkers(walkers) {
    this.walkers = walkers;
    const option = el("option", { value: "walker" });
    this.f.family.input.append(option);
    const label = () => {
      const d = walkers.description;
      option.textContent = d ? `${d.preset || d.name} (Walkers tab)` : "the Walkers tab's walker";
      option.disabled = !d || !d.actuated.length || !d.can_walk;
    };
    label();
    walkers.addEventListener("change", () => {
      label();
      if (this.mode !== "walker" || this._outputsFor === JSON.stringify(walkers.spec())) return;
      // Another walker: outputs designed for the last one can neither stand nor be undone to.
      const fits = (e) => e.outputs === null;
      this.history.undo = this.history.undo.filter(fits);
      this.history.redo = this.history.redo.filter(fits);
      this._historyButtons();
      this.store.update((s) => { s.outputs = null; }, { source: "designer" });
      this._startWalker();
    });
    // A pick the page adopts as its walker (walker.js) is designed for at once.
    walkers.addEventListener("adopted", () => {
      const spec = walkers.spec();
      const compass = typeof spec === "string" ? COMPASS_PRESETS.has(spec) : (spec.kind ?? "compass") === "compass";
      if (compass && this.mode !== "compass") this.useFamily("compass");
      else if (!compass && this.mode !== "walker") this.useFamily("walker");
    });
  }

  /** Design for the compass gait of the left panel, or for the Walkers tab's walker. */
  useFamily(family) {
    if (family === "walker") {
      this._startWalker();
      return;
    }
    if (this.store.s.outputs !== null && this.store.s.outputs !== undefined) {
      this._remember(null, { alone: true });
      this.store.update((s) => { s.outputs = null; }, { source: "designer" });
    }
    this.load();
  }

  _showFamily(family) {
    this.mode = family;
    const walker = family === "walker";
    this.f.family.input.value = family;
    this.root.dataset.family = family;
    for (const node of [this.compassFields, this.compassEditor]) node.hidden = walker;
    this.walkerFields.hidden = !walker;
    this.outputs.root.hidden = !walker;
    (walker ? this.outputs.root : this.compassEditor).append(this.historyRow);
    if (walker) {
      this.bezierFields.hidden = true;
      this.lineFields.hidden = true;
    }
    this.result = null;
  }

  /** The Walkers tab's walker from the gait optimiser's initial design (its outputs). */
  _startWalker() {
    const step = this.f.step_length.value();
    return this.loadOutputs({ kind: "initial", step_length: Number.isFinite(step) && step > 0 ? step : 0.3 });
  }

  /**
   * Edit a general walker's outputs: `constraint` is an 'outputs' spec or the `constraint` of a
   * POST /api/gaits/optimize result (H0, c, theta_plus, theta_minus, degree, coefficients), or
   * {kind: "initial", step_length}; `spec` the walker (default the Walkers tab's pick). The
   * server's resolved outputs become the scenario's (`outputs`, so a link keeps them); one
   * step to undo unless `record` is false (a restored link, an undo).
   */
  async loadOutputs(constraint, spec = null, { record = true } = {}) {
    if (!this.walkers && !spec) return;
    const model = spec ?? this.walkers.spec();
    const before = this._snapshot();
    const name = this.walkers?.description ? (this.walkers.description.preset || this.walkers.description.name) : "walker";
    this._showFamily("walker");
    this.walkerSpec = model;
    this.outputs.constraint = null;
    const body = { model, constraint: constraint.kind ? constraint : { kind: "outputs", ...constraint }, num: 201 };
    const seq = ++this.seq;
    this.root.dataset.busy = "true";
    setStatus(this.status, constraint.kind === "initial" ? "Designing a first gait for the walker…" : "", "info");
    try {
      const out = await api.post("/api/constraints/evaluate", body);
      if (seq !== this.seq || this.mode !== "walker") return;
      if (record) this._remember(before);
      this.store.update((s) => { s.outputs = structuredClone(out.constraint); }, { source: "designer" });
      this._outputsFor = JSON.stringify(model);
      this.outputs.set(out.constraint, out.outputs.map((o) => o.name), out.walker || name);
      this.outputs.setCurves(out);
      setStatus(this.status, "");
      this.refresh();
    } catch (err) {
      if (seq !== this.seq) return;
      if (err instanceof api.ApiError && err.status === 422) this._showErrors(err);
      else setStatus(this.status, err.message, "error");
      this.root.dataset.state = "error";
    } finally {
      if (seq === this.seq) delete this.root.dataset.busy;
    }
  }

  _clearErrors() {
    for (const f of Object.values(this.f)) f.setError(null);
  }

  /** A 422 beside the field it names: constraint fields, the limits, or the status line. */
  _showErrors(err) {
    this._clearErrors();
    const constraintKeys = { theta0: "theta0", thetaf: "thetaf", slope: "line_slope", offset: "offset" };
    const topKeys = { slope: "ground", u_max: "u_max", mu: "mu", min_normal_force: "min_normal_force" };
    const rest = [];
    for (const item of err.items.length ? err.items : [{ loc: [], msg: err.message }]) {
      const loc = (item.loc || []).map(String);
      const inConstraint = loc.includes("constraint");
      const keys = inConstraint ? constraintKeys : topKeys;
      let key = [...loc].reverse().find((p) => p in keys);
      if (!key && (inConstraint || loc.length <= 1)) {
        key = Object.keys(constraintKeys).find((k) => new RegExp(`^${k}\\b`).test(item.msg));
        if (key) key = constraintKeys[key] ? key : null;
        if (key) {
          this.f[constraintKeys[key]].setError(item.msg);
          continue;
        }
      }
      if (key) this.f[keys[key]].setError(item.msg);
      else rest.push(explain(loc.length > 1 ? `${loc.slice(1).join(".")}: ${item.msg}` : item.msg));
    }
    setStatus(this.status, rest.join("; "), rest.length ? "error" : "info");
    this.result = null;
    this.readout.replaceChildren(el("dt", { text: "Not computed" }), el("dd", { id: "design-error", text: explain(err.message) }));
  }

  _show(zd) {
    this.result = zd;
    this.abgPlot.setData(zd.theta, [zd.alpha, zd.beta, zd.gamma]);
    this._portrait(zd);
    this._returnMap(zd);
    this._readout(zd);
    this.dispatchEvent(new CustomEvent("analysed", { detail: zd }));
  }

  /** Entry speeds for the portrait: around the interval's ends and the fixed point. */
  _entrySpeeds(zd) {
    const iv = zd.admissible, fp = zd.fixed_point;
    const lo = iv.feasible && iv.z_lo !== null ? iv.z_lo : zd.min_entry_speed || 0;
    const top = iv.feasible && iv.z_hi !== null ? iv.z_hi : null;
    const star = fp.z_star !== null && fp.z_star > 0 ? fp.z_star : null;
    const ref = Math.max(lo, star || 0, 0.05);
    const hi = top !== null ? Math.min(top * 1.1, Math.max(8 * ref, 1.5 * lo)) : 2 * ref;
    const base = lo > 0 ? lo : 0.05 * ref;
    const out = [0.7 * base, base * 1.001, base + (hi - base) / 3, base + (2 * (hi - base)) / 3, hi]
      .map((v) => Number(v.toPrecision(6)));
    // Z* goes as the API gave it, unrounded, so its curve is the fixed point's own.
    if (star) out.push(star);
    return [...new Set(out)].filter((v) => v > 0 && v <= 1e4).sort((a, b) => a - b);
  }

  _portrait(zd) {
    const iv = zd.admissible, star = zd.fixed_point.z_star;
    const admissible = (z) => iv.feasible && z > iv.z_lo && (iv.z_hi === null || z < iv.z_hi);
    const curves = zd.portrait.map((c) => c.Z.map((z) => (z === null || z <= 0 ? null : z)));
    const series = zd.portrait.map(({ z0, completes }) => ({
      label: `${z0 === star ? "Z* " : ""}Z0 = ${fmt(z0, 4)}${admissible(z0) ? "" : completes ? " (violates a limit)" : " (stalls)"}`,
      dash: admissible(z0) ? undefined : [5, 4], width: z0 === star ? 2.5 : 1.5,
      stroke: z0 === star ? "#c92a2a" : undefined,
    }));
    // The speeds allowed at each θ under the limits, as the API gives them (feasible_band,
    // the compass gait's and any walker's; z_hi null: nothing bounds Z above there).
    const band = zd.feasible_band;
    const big = 1e9;
    this.portraitShade = band ? [
      { x: zd.theta, lo: zd.theta.map(() => -big), hi: band.z_lo.map((v) => v ?? 0), fill: "rgba(201, 42, 42, 0.14)" },
      { x: zd.theta, lo: band.z_hi.map((v) => v ?? big), hi: zd.theta.map(() => big), fill: "rgba(201, 42, 42, 0.14)" },
    ] : [];
    this.portraitPlot.plot.destroy();
    this.plots.portrait.replaceChildren();
    this.portraitPlot = linePlot(this.plots.portrait, {
      x: { label: "θ", unit: "rad" }, y: { label: "θ̇²", unit: "rad²/s²" }, series, height: 260,
      shade: () => this.portraitShade, overlay: () => (this.orbit && this.mode === "compass" ? [this.orbit] : []),
    });
    this.portraitPlot.setData(zd.theta, curves);
    this.plots.portrait.dataset.band = String(band ? band.z_lo.length : 0);
    this.plots.portrait.dataset.entrySpeeds = JSON.stringify(zd.portrait.map((c) => c.z0));
    this.plots.portrait.dataset.curves = JSON.stringify(zd.portrait.map((c) => c.Z[c.Z.length - 1]));
  }

  /**
   * The last simulated walk's orbit on the portrait: θ = q1 against θ̇² = q̇1² over its
   * last two steps (the samples the API returned), drawn as a thick grey line.
   */
  showOrbit(result) {
    const tr = result.trajectory, steps = tr.step;
    if (!steps.length) return;
    const last = steps[steps.length - 1];
    const keep = steps.map((k) => k >= last - 1);
    const x = tr.q.filter((_, i) => keep[i]).map((q) => q[0]);
    const y = tr.dq.filter((_, i) => keep[i]).map((d) => d[0] * d[0]);
    this.orbit = { x, y, stroke: "rgba(33, 37, 41, 0.55)", width: 3, dash: [2, 3] };
    this.plots.portrait.dataset.orbitPoints = String(x.length);
    this.orbitNote.textContent = `Dotted grey: the last simulated walk's θ̇² over its last two steps (${result.status}).`;
    this.portraitPlot.plot.redraw();
  }

  /** The restricted return map Z⁺ₖ ↦ Z⁺ₖ₊₁ as the API evaluates it (return_map), with Z*
   * marked at the point where the API reports it, and the inadmissible speeds shaded. */
  _returnMap(zd) {
    const rm = zd.return_map;
    if (!rm || !rm.z.length || zd.Gamma_f === null) return this.mapPlot.setData([], [[], [], []]);
    const iv = zd.admissible, star = zd.fixed_point.z_star;
    const xs = rm.z, top = xs[xs.length - 1];
    const point = xs.map((z) => (z === star ? z : null));
    const lo = iv.feasible ? iv.z_lo : top, hi = iv.feasible && iv.z_hi !== null ? iv.z_hi : Infinity;
    this.mapShade = [
      { x: [0, lo], lo: [-1e9, -1e9], hi: [1e9, 1e9], fill: "rgba(201, 42, 42, 0.14)" },
      ...(Number.isFinite(hi) && hi < top ? [{ x: [hi, top], lo: [-1e9, -1e9], hi: [1e9, 1e9], fill: "rgba(201, 42, 42, 0.14)" }] : []),
    ];
    this.mapPlot.setData(xs, [rm.z_next, xs, point]);
  }

  _readout(zd) {
    const iv = zd.admissible, fp = zd.fixed_point, imp = zd.impact;
    const item = (id, term, value, text, extra = "") => [
      el("dt", { text: term }),
      el("dd", { id, "data-value": value === null || value === undefined ? "" : String(value) }, text,
         extra ? el("span", { class: "hint" }, ` ${extra}`) : null)];
    const sq = (z) => (z === null ? null : Math.sqrt(Math.max(z, 0)));
    const at = (th) => (th === null ? "" : `at θ = ${fmt(th, 5)} rad`);
    const rows = [
      item("interval-lo", "Z0 lower bound", iv.z_lo, `${fmt(iv.z_lo, 6)} rad²/s²`, iv.z_lo === null ? "" : `θ̇0 > ${fmt(sq(iv.z_lo), 5)} rad/s`),
      item("interval-lower-limit", "binds below", iv.lower_limit, limitText(iv.lower_limit), at(iv.theta_lo)),
      item("interval-hi", "Z0 upper bound", iv.z_hi, iv.z_hi === null ? "none (∞)" : `${fmt(iv.z_hi, 6)} rad²/s²`,
           iv.z_hi === null ? "" : `θ̇0 < ${fmt(sq(iv.z_hi), 5)} rad/s`),
      item("interval-upper-limit", "binds above", iv.upper_limit, limitText(iv.upper_limit), at(iv.theta_hi)),
      item("interval-message", "interval", iv.feasible, iv.message),
      item("impact-delta", "δ (θ̇⁺ = δ θ̇⁻)", imp.delta, fmt(imp.delta, 6), `invariance defect ${fmt(imp.invariance_defect, 3)}`),
      item("step-gain", "Γ(θf), Ψ(θf)", zd.Gamma_f, `${fmt(zd.Gamma_f, 6)}, ${fmt(zd.Psi_f, 6)} rad²/s²`),
      item("fixed-point", "Z* = δ²Ψ/(1 − δ²Γ)", fp.z_star, `${fmt(fp.z_star, 6)} rad²/s²`,
           fp.period === null ? "" : `step time ${fmt(fp.period, 5)} s`),
      iv.feasible
        ? item("fixed-point-status", "stability", fp.status, `${fp.status} (δ²Γ = ${fmt(fp.multiplier, 5)})`, fp.message)
        : item("fixed-point-status", "stability", "no_gait", "no gait: no entry speed is admissible (the interval is empty), "
               + "so there is no step to repeat"),
    ];
    this.readout.replaceChildren(...rows.flat());
  }
}

/** The server's sentence for a singular constraint, said for a user. */
function explain(message) {
  if (!/singular constraint/.test(message || "")) return message;
  const detail = message.replace(/^.*?singular constraint: /, "")
    .replace(/so \([\d.]+\) cannot be solved for θ̈ there/, "so the zero dynamics leave θ̈ undefined there");
  return `This constraint cannot be walked: ${detail}.`.replace(/\.\.$/, ".");
}

function sameSpeeds(a, b) {
  return a.length === b.length && a.every((v, i) => v === b[i]);
}
