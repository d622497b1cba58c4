// Analysis: the passive gait's bifurcation diagram over slopes, the basin of attraction of
// a limit cycle over post-impact rates, and admissible-interval widths over Bézier shapes.
// Each runs as a job (POST /api/analysis/...) with progress and cancel; the result is
// drawn on a canvas (a scatter, or a heat map with its colour bar or legend) and downloads
// as JSON or CSV. The server's 422 sentences go beside the fields they name.

import * as api from "./api.js";
import { CanvasPlot, MISSING, viridis } from "./canvasplot.js";
import { CompassOnly } from "./compass_only.js";
import { el, field, fmt, setStatus } from "./dom.js";
import { JobProgress } from "./jobs.js";

const DRAKE = "[θ_st, θ_sw, θ̇_st, θ̇_sw]";
const NO_INTERVAL = "#dee2e6";
const OUTCOME = { converged: "#1f5fbf", walked: "#fcc419", failed: NO_INTERVAL };
const BRANCH = ["#1f5fbf", "#d9480f", "#862e9c"];

/** Each analysis: its endpoint, request schema and fields (a body path each). */
const KINDS = {
  basin: {
    title: "Basin of attraction", path: "/api/analysis/basin", schema: "BasinRequest",
    about: "Finds the limit cycle from the guess on the slope, then walks every post-impact state (q1*, q̇1* + a, "
         + "q̇2* + b) of the grid; a state converges if it walks every step and ends within tol of the fixed point.",
    fields: [
      ["slope", { label: "Slope", unit: "rad" }],
      ["guess", { label: `Cycle guess ${DRAKE}`, type: "text", wide: true }],
      ["dq1.start", { label: "q̇1 offsets from", unit: "rad/s" }],
      ["dq1.stop", { label: "q̇1 offsets to", unit: "rad/s" }],
      ["dq1.num", { label: "q̇1 points", step: 1 }],
      ["dq2.start", { label: "q̇2 offsets from", unit: "rad/s" }],
      ["dq2.stop", { label: "q̇2 offsets to", unit: "rad/s" }],
      ["dq2.num", { label: "q̇2 points", step: 1 }],
      ["steps", { label: "Steps", step: 1 }],
      ["tol", { label: "Convergence tolerance", unit: "rad, rad/s" }],
    ],
    views: [["outcome", "converged or not"], ["distance", "distance to z* (log₁₀)"], ["steps", "steps walked"]],
  },
  bifurcation: {
    title: "Bifurcation diagram", path: "/api/analysis/bifurcation", schema: "BifurcationRequest",
    about: "Walks the passive walker down each slope in turn from the previous slope's final state, discards the "
         + "transient and plots the distinct values of the recorded steps: period 1 → 2 → … → chaos.",
    fields: [
      ["slopes.start", { label: "First slope", unit: "rad" }],
      ["slopes.stop", { label: "Last slope", unit: "rad" }],
      ["slopes.num", { label: "Slopes", step: 1 }],
      ["transient", { label: "Transient steps", step: 1 }],
      ["record", { label: "Recorded steps", step: 1 }],
      ["tol", { label: "Branch tolerance", unit: "s, rad" }],
      ["start", { label: `Start ${DRAKE}`, type: "text", wide: true }],
      ["settle", { label: "Start from the limit cycle on the first slope", type: "checkbox" }],
    ],
    views: [["period", "step period"], ["angle", "inter-leg angle at impact"]],
  },
  shape: {
    title: "Shape sweep", path: "/api/analysis/shape-sweep", schema: "ShapeSweepRequest",
    about: "The admissible entry-speed interval [Z_lo, Z_hi] of the periodic primitive of one foot configuration, "
         + "for every pair of offsets of the two inner Bézier coefficients; the walker is the one on the left.",
    fields: [
      ["offset1.start", { label: "Offset 1 from", unit: "rad" }],
      ["offset1.stop", { label: "Offset 1 to", unit: "rad" }],
      ["offset1.num", { label: "Offset 1 points", step: 1 }],
      ["offset2.start", { label: "Offset 2 from", unit: "rad" }],
      ["offset2.stop", { label: "Offset 2 to", unit: "rad" }],
      ["offset2.num", { label: "Offset 2 points", step: 1 }],
      ["step_length", { label: "Step length", unit: "m" }],
      ["height_change", { label: "Height change", unit: "m" }],
      ["slope_end", { label: "φ′(θf)" }],
      ["u_max", { label: "Torque limit", unit: "N·m", optional: true }],
      ["mu", { label: "Friction coefficient", optional: true }],
    ],
    views: [],
  },
};
const STATE_FIELDS = new Set(["guess", "start"]);

function setPath(obj, path, value) {
  const keys = path.split(".");
  let o = obj;
  for (const k of keys.slice(0, -1)) o = o[k] ||= {};
  o[keys[keys.length - 1]] = value;
}

/** The description of a request field in the server's OpenAPI schema (its bound and cap). */
function schemaHint(schemaName, path) {
  const schemas = api.loadedSchemas();
  let s = schemas[schemaName];
  let prop = null;
  for (const k of path.split(".")) {
    prop = s?.properties?.[k];
    const ref = prop?.$ref || prop?.allOf?.[0]?.$ref;
    s = ref ? schemas[ref.split("/").pop()] : prop;
  }
  return prop?.description || "";
}

const rates = (text) => String(text).split(/[\s,]+/).filter(Boolean).map(Number);

export class Analysis {
  constructor(root, store, model) {
    Object.assign(this, { root, store, model });
    this.result = null;
  }

  available() {
    return api.has("/api/analysis/basin", "post");
  }

  init() {
    const r = this.root;
    r.append(el("h2", { text: "Analysis" }));
    this.status = el("p", { class: "status", id: "analysis-status", role: "status", "aria-live": "polite", hidden: true });
    if (!this.available()) {
      setStatus(this.status, api.notAvailable("Analysis", "POST /api/analysis/basin"), "warn");
      r.dataset.state = "unavailable";
      r.append(this.status);
      return;
    }
    const s = this.store.s.analysis;
    this.kindField = field({ id: "analysis-kind", label: "Analysis", value: s.kind,
                             options: Object.entries(KINDS).map(([k, d]) => [k, d.title]), onChange: () => this._kind() });
    this.about = el("p", { class: "hint", id: "analysis-about" });
    this.fields = {};
    this.grids = {};
    for (const [kind, def] of Object.entries(KINDS)) {
      this.fields[kind] = {};
      const grid = el("div", { class: "field-grid" });
      for (const [path, opts] of def.fields) {
        const value = s[kind][path];
        const f = field({ id: `analysis-${kind}-${path.replace(/[._]/g, "-")}`, name: path, ...opts,
                          value: STATE_FIELDS.has(path) ? value.join(", ") : value ?? "",
                          hint: opts.type === "checkbox" ? "" : schemaHint(def.schema, path) || (opts.optional ? "empty: none" : ""),
                          onChange: () => this._read(kind) });
        if (opts.wide) f.root.classList.add("wide");
        this.fields[kind][path] = f;
        grid.append(f.root);
      }
      this.grids[kind] = grid;
    }
    this.viewField = field({ id: "analysis-view", label: "Plot", options: [], onChange: () => this._view() });
    this.runButton = el("button", { type: "button", id: "analysis-run", text: "Run", onclick: () => this.run() });
    this.downloads = el("div", { class: "actions", id: "analysis-downloads", hidden: true });
    this.job = new JobProgress("analysis");
    this.compassOnly = new CompassOnly(this.store, "analysis-compass-only",
                                       "The basin, bifurcation and shape analyses");
    this.caption = el("figcaption", { id: "analysis-caption" });
    this.plotHost = el("div", { class: "plot analysis-plot", id: "analysis-plot" });
    this.legend = el("ul", { class: "legend", id: "analysis-legend" });
    this.readout = el("p", { class: "hint readout-line", id: "analysis-readout", "aria-live": "polite" });
    r.append(this.compassOnly.root,
      el("div", { class: "card" }, el("div", { class: "field-grid" }, this.kindField.root), this.about,
        ...Object.values(this.grids),
        el("div", { class: "actions" }, this.runButton, this.downloads), this.job.root, this.status),
      el("figure", { class: "card" }, this.caption, el("div", { class: "field-grid" }, this.viewField.root),
        this.plotHost, this.legend, this.readout));
    this.plot = new CanvasPlot(this.plotHost, { label: "analysis result" });
    this.plot.canvas.id = "analysis-canvas";
    this.plot.canvas.addEventListener("pointermove", (e) => this._hover(e));
    this.plot.canvas.addEventListener("click", (e) => this._open(e));
    this._kind(false);
    this.compassOnly.guard(this.runButton);
  }

  load() {
    if (!this.fields) return;
    const s = this.store.s.analysis;
    this.kindField.input.value = s.kind;
    for (const [kind, fields] of Object.entries(this.fields)) {
      for (const [path, f] of Object.entries(fields)) {
        const v = s[kind][path];
        if (f.input.type === "checkbox") f.input.checked = Boolean(v);
        else f.input.value = STATE_FIELDS.has(path) ? v.join(", ") : v ?? "";
      }
    }
    this._kind(false);
  }

  kind() {
    return this.kindField.input.value;
  }

  _kind(write = true) {
    const kind = this.kind();
    for (const [k, grid] of Object.entries(this.grids)) grid.hidden = k !== kind;
    this.about.textContent = KINDS[kind].about;
    const views = KINDS[kind].views;
    this.viewField.input.replaceChildren(...views.map(([v, t]) => el("option", { value: v, text: t })));
    this.viewField.root.hidden = !views.length;
    if (views.length) this.viewField.input.value = this.store.s.analysis.view[kind] || views[0][0];
    this.runButton.textContent = `Run: ${KINDS[kind].title.toLowerCase()}`;
    if (write) this.store.update((sc) => { sc.analysis.kind = kind; });
    this._draw();
  }

  _view() {
    const kind = this.kind();
    this.store.update((sc) => { sc.analysis.view[kind] = this.viewField.input.value; });
    this._draw();
  }

  _read(kind) {
    this.store.update((sc) => {
      for (const [path, f] of Object.entries(this.fields[kind])) {
        sc.analysis[kind][path] = STATE_FIELDS.has(path) ? rates(f.value()) : f.value();
      }
    });
  }

  /** The POST body of an analysis: the scenario's values at their paths, and the walker. */
  request(kind) {
    const s = this.store.s.analysis[kind];
    const body = { model: this.model.spec() };
    for (const [path] of KINDS[kind].fields) {
      setPath(body, path, STATE_FIELDS.has(path) ? { convention: "drake", x: s[path] } : s[path]);
    }
    return body;
  }

  async run() {
    if (this.compassOnly.blocked) return;
    const kind = this.kind(), def = KINDS[kind];
    for (const f of Object.values(this.fields[kind])) f.setError(null);
    setStatus(this.status, `Submitting the ${def.title.toLowerCase()}…`);
    this.runButton.disabled = true;
    this.root.dataset.state = "running";
    // The last run's exports are not this run's: hidden until this one has its own.
    this.downloads.replaceChildren();
    this.downloads.hidden = true;
    try {
      const { job, result, partial } = await this.job.run(def.path, this.request(kind), {
        onAccepted: () => setStatus(this.status, `${def.title}: running on the server; the bar shows its progress.`) });
      if (!result) {
        setStatus(this.status, `${def.title} ${job.status}: ${job.message}`, job.status === "cancelled" ? "warn" : "error");
        if (kind === "basin" && /from the guess/.test(job.message)) this.fields.basin.guess.setError(job.message);
        this.root.dataset.state = job.status;
        return;
      }
      this.result = { kind, data: result };
      if (partial) setStatus(this.status, `${def.title} cancelled — ${result.message}.`, "warn");
      else setStatus(this.status, `${def.title}: ${result.message}.`, "ok");
      this.downloads.replaceChildren(
        el("a", { class: "button secondary", id: "analysis-json", href: api.resultUrl(result.result_id, "json"), download: "",
                  text: `Export (JSON${partial ? ", partial" : ""})` }),
        el("a", { class: "button secondary", id: "analysis-csv", href: api.resultUrl(result.result_id, "csv"), download: "",
                  text: `Export (CSV${partial ? ", partial" : ""})` }));
      this.downloads.hidden = false;
      this._draw();
      this.root.dataset.state = partial ? "partial" : "succeeded";
    } catch (err) {
      this.root.dataset.state = "error";
      if (err instanceof api.ApiError && err.status === 422) this._placeErrors(err, kind);
      else setStatus(this.status, err.message, "error");
    } finally {
      this.runButton.disabled = this.compassOnly.blocked;
    }
  }

  /** Each 422 item beside the field its `loc` names: the longest path of it that is a
   * field (`dq2.num`), a grid's whole range on its point count (`dq2` → `dq2.num`). */
  _placeErrors(err, kind) {
    const fields = this.fields[kind];
    const leftovers = [];
    for (const item of err.items.length ? err.items : [{ loc: [], msg: err.message }]) {
      let path = (item.loc || []).slice(1).map(String);
      let target = null;
      if (path[0] === "model") {
        leftovers.push(`${path.join(".")}: ${item.msg} (see the walker's parameters)`);
        continue;
      }
      for (; path.length && !target; path = path.slice(0, -1)) {
        const key = path.join(".");
        target = fields[key] || fields[`${key}.num`];
      }
      if (target) target.setError(item.msg);
      else leftovers.push(item.loc && item.loc.length > 1 ? `${item.loc.join(".")}: ${item.msg}` : item.msg);
    }
    setStatus(this.status, leftovers.length ? leftovers.join("; ") : "Fix the fields marked in red.", "error");
  }

  _draw() {
    const r = this.result;
    this.legend.replaceChildren();
    this.readout.textContent = "";
    if (!r || r.kind !== this.kind()) {
      this.caption.textContent = `${KINDS[this.kind()].title}: run it to see the result.`;
      this.plot.set(null);
      return;
    }
    const view = this.viewField.input.value;
    if (r.kind === "bifurcation") this._bifurcation(r.data, view);
    else if (r.kind === "basin") this._basin(r.data, view);
    else this._shape(r.data);
    this.plot.canvas.setAttribute("aria-label", `${KINDS[r.kind].title}: ${r.data.message}`);
  }

  _legend(items) {
    this.legend.replaceChildren(...items.map(([color, text, shape]) => el("li", {},
      el("span", { class: `swatch${shape ? ` ${shape}` : ""}`, style: `background:${color}` }), text)));
  }

  _bifurcation(d, view) {
    const values = view === "angle" ? d.angles : d.periods;
    const points = [];
    d.slopes.forEach((x, i) => values[i].forEach((y) => points.push({ x, y, i,
      color: BRANCH[Math.min(d.branches[i], 3) - 1] })));
    this.caption.textContent = `Bifurcation diagram: distinct ${view === "angle" ? "inter-leg angles" : "step periods"} `
      + `of the last ${d.record} steps after ${d.transient} at each slope`;
    this.plot.set({ kind: "scatter", points,
                    x: { label: "slope γ", unit: "rad" },
                    y: view === "angle" ? { label: "inter-leg angle at impact", unit: "rad" } : { label: "step period", unit: "s" },
                    vline: d.doubling ? { x: d.doubling.slope } : null });
    const failed = d.branches.filter((b) => b === 0).length;
    this._legend([[BRANCH[0], "one value (period 1)", "dot"], [BRANCH[1], "two (period 2)", "dot"],
                  [BRANCH[2], "more (period ≥ 3 or chaos)", "dot"],
                  ...(d.doubling ? [["#c92a2a", `first period doubling ≈ ${fmt(d.doubling.slope, 5)} rad`, "dash"]] : []),
                  ...(failed ? [["#fff", `the walker failed at ${failed} slope${failed > 1 ? "s" : ""} (no point)`, ""]] : [])]);
    this._points = points;
  }

  _basin(d, view) {
    const n = d.converged.flat().length;
    const count = { converged: 0, walked: 0, failed: 0, not_walked: 0 };
    const outcome = (i, j) => (d.converged[i][j] ? "converged" : d.walk_status[i][j] === "steps_done" ? "walked"
      : d.walk_status[i][j] === "not_walked" ? "not_walked" : "failed");
    d.converged.forEach((row, i) => row.forEach((_, j) => { count[outcome(i, j)] += 1; }));
    let color, bar = null;
    if (view === "distance") {
      const logs = d.distance.flat().filter((v) => v !== null && v > 0).map(Math.log10);
      const lo = Math.min(...logs), hi = Math.max(...logs);
      bar = { label: "log₁₀ |z − z*|", min: logs.length ? lo : 0, max: logs.length ? hi : 1 };
      color = (i, j) => {
        const v = d.distance[i][j];
        return v === null ? MISSING : viridis(hi > lo ? (Math.log10(Math.max(v, 10 ** lo)) - lo) / (hi - lo) : 0.5);
      };
    } else if (view === "steps") {
      bar = { label: "steps walked", min: 0, max: d.steps };
      color = (i, j) => (outcome(i, j) === "not_walked" ? MISSING : viridis(d.steps_taken[i][j] / d.steps));
    } else {
      color = (i, j) => (outcome(i, j) === "not_walked" ? MISSING : OUTCOME[outcome(i, j)]);
    }
    this.caption.textContent = `${d.partial ? "Partial (cancelled) basin" : "Basin"} of attraction on the ${fmt(d.slope, 4)} rad slope: `
      + `post-impact rates at q1 = q1*, ${d.steps} steps walked from each`;
    this.plot.set({ kind: "heatmap", color, bar,
                    x: { label: "q̇1 (stance) after impact", unit: "rad/s", values: d.dq1 },
                    y: { label: "q̇2 (swing) after impact", unit: "rad/s", values: d.dq2 },
                    marker: { x: d.cycle.dq[0], y: d.cycle.dq[1] } });
    const walked = n - count.not_walked;
    const pct = (k) => `${count[k]} (${fmt((100 * count[k]) / walked, 3)} %${d.partial ? " of those walked" : ""})`;
    this._legend([
      ...(view === "outcome" ? [[OUTCOME.converged, `converged to the cycle: ${pct("converged")}`],
                                [OUTCOME.walked, `walked every step, not within tol: ${pct("walked")}`],
                                [OUTCOME.failed, `fell or failed: ${pct("failed")}`]]
        : view === "distance" ? [[MISSING, `fell or failed: ${pct("failed")}`]] : []),
      ...(count.not_walked ? [[MISSING, `not walked: the run was cancelled (${count.not_walked} of ${n})`]] : []),
      ["#d9480f", "the cycle's fixed point z*", "cross"]]);
  }

  _shape(d) {
    const widths = [];
    d.width.forEach((row, i) => row.forEach((w, j) => { if (d.feasible[i][j] && w !== null) widths.push(w); }));
    const lo = widths.length ? Math.min(...widths) : 0, hi = widths.length ? Math.max(...widths) : 1;
    const color = (i, j) => {
      const w = d.width[i][j];
      if (!d.ok[i][j] || (d.feasible[i][j] && w === null)) return MISSING;
      if (!d.feasible[i][j]) return NO_INTERVAL;
      return viridis(hi > lo ? (w - lo) / (hi - lo) : 0.5);
    };
    this.caption.textContent = `Width of the admissible entry-speed interval of the ${fmt(d.step_length, 3)} m, `
      + `${fmt(d.height_change, 3)} m periodic step over the two Bézier shape offsets`;
    this.plot.set({ kind: "heatmap", color, bar: { label: "width Z_hi − Z_lo", unit: "rad²/s²", min: lo, max: hi },
                    x: { label: "shape offset 1", unit: "rad", values: d.offset1 },
                    y: { label: "shape offset 2", unit: "rad", values: d.offset2 },
                    marker: d.widest ? { x: d.widest[0], y: d.widest[1] } : null });
    const unrun = d.status === "cancelled" ? d.errors.flat().filter((e) => e === "cancelled").length : 0;
    if (unrun) this.caption.textContent = `Partial (cancelled): ${this.caption.textContent}`;
    const infeasible = d.feasible.flat().filter((f) => !f).length - unrun;
    this._legend([[NO_INTERVAL, `infeasible: no admissible speed (${infeasible})`],
                  [MISSING, unrun ? `no value: failed, unbounded above, or not analysed: the run was cancelled (${unrun})`
                    : "no value: failed, or unbounded above"],
                  ...(d.widest ? [["#d9480f", "the widest interval", "cross"]] : [])]);
  }

  /** A clicked cell: a basin's walks in Simulate, a shape sweep's loads into Design. */
  _open(e) {
    const r = this.result;
    if (!r || r.kind !== this.kind()) return;
    const rect = this.plot.canvas.getBoundingClientRect();
    const hit = this.plot.pick(e.clientX - rect.left, e.clientY - rect.top);
    if (!hit) return;
    if (r.kind === "basin" && this.simulate) this._walkBasinCell(r.data, hit);
    else if (r.kind === "shape") this._designShapeCell(r.data, hit);
  }

  /** A basin cell walks in Simulate: its post-impact state, put in Drake's convention by
   * the server (POST /api/dynamics reports a state's drake_state), on the basin's slope. */
  async _walkBasinCell(d, { i, j }) {
    try {
      const state = { convention: "seed", q: d.cycle.q, dq: [d.dq1[i], d.dq2[j]] };
      const dyn = await api.post("/api/dynamics", { model: this.model.spec(), state });
      this.store.update((s) => {
        s.simulate.terrain = { generator: "slope", angle: d.slope, ground_height: 0.0 };
        s.simulate.controller = { ...s.simulate.controller, kind: "passive" };
        s.simulate.start = { ...s.simulate.start, drake: dyn.drake_state };
        s.simulate.steps = d.steps;
      });
      this.simulate.load();
      document.querySelector("#tab-simulate").click();
      this.simulate.run();
    } catch (err) {
      setStatus(this.status, err.message, "error");
    }
  }

  /** A shape-sweep cell in Design: the Bézier curve the server says that cell analysed,
   * on level ground and under the sweep's limits (so Design shows the cell's interval). */
  _designShapeCell(d, { i, j }) {
    const designer = this.designer ?? this.simulate?.designer;
    const constraint = d.constraints?.[i]?.[j];
    if (!designer) return;
    if (!constraint) {
      setStatus(this.status, `offsets (${fmt(d.offset1[i], 4)}, ${fmt(d.offset2[j], 4)}) rad: no curve to load `
        + "(the shape could not be designed, or was not analysed)", "warn");
      return;
    }
    designer.loadConstraint(constraint, { slope: 0, u_max: d.u_max, mu: d.mu });
    document.querySelector("#tab-design").click();
  }

  _hover(e) {
    const r = this.result;
    if (!r || r.kind !== this.kind()) return;
    const rect = this.plot.canvas.getBoundingClientRect();
    const hit = this.plot.pick(e.clientX - rect.left, e.clientY - rect.top);
    if (!hit) return;
    const d = r.data;
    if (r.kind === "bifurcation") {
      const p = this._points[hit.index];
      this.readout.textContent = `slope ${fmt(p.x, 5)} rad: ${fmt(p.y, 7)} (${d.branches[p.i]} distinct, walk ${d.walk_status[p.i]})`;
    } else if (r.kind === "basin") {
      const { i, j } = hit;
      if (d.walk_status[i][j] === "not_walked") {
        this.readout.textContent = `q̇1 = ${fmt(d.dq1[i], 5)}, q̇2 = ${fmt(d.dq2[j], 5)} rad/s: not walked (the run was cancelled)`;
        return;
      }
      this.readout.textContent = `q̇1 = ${fmt(d.dq1[i], 5)}, q̇2 = ${fmt(d.dq2[j], 5)} rad/s: `
        + `${d.converged[i][j] ? "converged" : d.walk_status[i][j]}, ${d.steps_taken[i][j]} steps, `
        + `|z − z*| = ${fmt(d.distance[i][j], 3)} (click to walk it in Simulate)`;
    } else {
      const { i, j } = hit;
      this.readout.textContent = `offsets (${fmt(d.offset1[i], 4)}, ${fmt(d.offset2[j], 4)}) rad: `
        + (d.feasible[i][j] ? `Z in [${fmt(d.z_lo[i][j], 5)}, ${fmt(d.z_hi[i][j], 5)}], width ${fmt(d.width[i][j], 5)} rad²/s²`
          : d.ok[i][j] ? "infeasible" : `failed: ${d.errors[i][j]}`)
        + (d.constraints?.[i]?.[j] ? " (click to load it into Design)" : "");
    }
  }
}
