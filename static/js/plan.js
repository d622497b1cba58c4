// Plan: a terrain, a primitive library, planners and a cost → footstep plans drawn on the
// terrain profile with footholds and per-step speed bands; planners compared side by side
// (time, nodes, success); receding-horizon execution played in the 3D view. The walker is
// the one picked in the Walkers tab (walker.js): every library is listed with the walker it
// was made for, a library is built for the picked walker, and plans and executions send it
// as `model`, so a library of another walker is refused by the server (a 422 naming it).
//
// Endpoints: GET /api/libraries, POST /api/libraries (a job), GET /api/plan/planners,
// POST /api/plan (once per planner compared), POST /api/plan/execute (a job whose stored
// result plays in the 3D view). On a server without them the panel says so.

import * as api from "./api.js";
import { el, field, fmt, setStatus, showFieldErrors } from "./dom.js";
import { JobProgress } from "./jobs.js";
import { GENTLE_TERRAINS } from "./state.js";
import { ProfileView, TerrainForm, generate } from "./terrain.js";

// Labels of the server's planners (GET /api/plan/planners gives their descriptions).
const PLANNERS = [
  ["greedy", "greedy depth-first [MU13]"],
  ["best_first", "best-first, no heuristic"],
  ["best_first_energy", "best-first + energy heuristic"],
  ["best_first_viability", "best-first + viability heuristic"],
];
const COSTS = [["steps", "steps"], ["time", "time"], ["effort", "effort ∫u² dt"]];

/** A small library for a general walker: one optimal gait (about a minute). */
const SMALL_WALKER_SPEC = { step_lengths: [0.3], height_changes: [-0.05, 0.0, 0.05], shapes: [1.0, 1.5], grid: 201 };

/** JSON with sorted keys: two walker forms are the same walker when these are equal. */
function canonical(v) {
  if (Array.isArray(v)) return `[${v.map(canonical).join(",")}]`;
  if (v && typeof v === "object") return `{${Object.keys(v).sort().map((k) => `${JSON.stringify(k)}:${canonical(v[k])}`).join(",")}}`;
  return JSON.stringify(v);
}

export class Planner {
  constructor(root, store, model, viz) {
    Object.assign(this, { root, store, model, viz });
    this.plans = [];
    this.walkers = null;
  }

  /** Plan for the walker picked in the Walkers tab (a WalkerPanel). */
  useWalkers(walkers) {
    this.walkers = walkers;
    walkers.addEventListener("change", () => this._onWalker());
    if (this.f) this._onWalker();
  }

  /** The picked walker's description (GET /api/walkers, POST /api/walkers/describe). */
  _picked() {
    return this.walkers && this.walkers.description;
  }

  /** The picked walker's name: its preset's, or its own. */
  _pickedName() {
    const d = this._picked();
    return d ? (d.preset || d.name) : "the picked walker";
  }

  /** Whether a library (LibraryInfo) was made for the picked walker. */
  _matches(lib) {
    const d = this._picked();
    return Boolean(d && lib && lib.walker && canonical(lib.walker.form) === canonical(d.form));
  }

  /** The picked walker is a compass gait (its preset): its library takes `spec`. */
  _pickedIsCompass() {
    const d = this._picked();
    return Boolean(d && d.name === "compass" && typeof this.walkers.spec() === "string");
  }

  _onWalker() {
    if (!this.f || !this.libraries) return;
    const lib = this._selected();
    if (!this._matches(lib)) {
      const mine = this.libraries.filter((l) => this._matches(l));
      if (mine.length) {
        this.f.library.input.value = mine[mine.length - 1].id;
        this._read();
      }
    }
    this._sizes();
    this._describeLibrary();
  }

  _selected() {
    return (this.libraries || []).find((l) => l.id === this.f.library.input.value);
  }

  available() {
    return api.has("/api/plan", "post");
  }

  init() {
    const r = this.root;
    r.append(el("h2", { text: "Plan footsteps" }));
    this.status = el("p", { class: "status", id: "plan-status", role: "status", "aria-live": "polite", hidden: true });
    if (!this.available()) {
      setStatus(this.status, api.notAvailable("Planning", "POST /api/plan"), "warn");
      r.dataset.state = "unavailable";
      r.append(this.status);
      return;
    }
    const s = this.store.s.plan;
    const terrainBox = el("div", { class: "card" });
    this.terrain = new TerrainForm(terrainBox, { prefix: "plan", initial: s.terrain, presets: GENTLE_TERRAINS });
    this.profile = new ProfileView(el("div", { class: "plot profile-host", id: "plan-profile" }),
                                   { label: "terrain profile with planned footholds and speed bands" });
    terrainBox.append(this.profile.node);
    this.terrain.addEventListener("changed", () => {
      this.store.update((sc) => { sc.plan.terrain = this.terrain.value(); });
      this.drawTerrain();
    });
    const f = (this.f = {
      library: field({ id: "plan-library", label: "Primitive library", options: [], onChange: () => this._read() }),
      cost: field({ id: "plan-cost", name: "cost", label: "Cost", value: s.cost, options: COSTS, onChange: () => this._read() }),
      goal_x: field({ id: "plan-goal", name: "x", label: "Goal: reach x", unit: "m", value: s.goal_x, onChange: () => this._read() }),
      z0: field({ id: "plan-z0", name: "z", label: "Entry speed θ̇0²", unit: "rad²/s²", value: s.z0 ?? "", optional: true,
                  hint: "empty: the library's nominal speed", onChange: () => this._read() }),
      exec_planner: field({ id: "plan-exec-planner", name: "planner", label: "Execute with", value: s.exec_planner,
                            options: PLANNERS, onChange: () => this._read() }),
      horizon: field({ id: "plan-horizon", name: "horizon", label: "Replanning horizon", unit: "steps", value: s.horizon ?? "",
                       optional: true, min: 1, step: 1, hint: "empty: plan to the goal every step", onChange: () => this._read() }),
    });
    this.plannerBoxes = PLANNERS.map(([name, text]) => field({ id: `plan-${name}`, name, label: text, type: "checkbox",
                                                                value: s.planners.includes(name), onChange: () => this._read() }));
    this.libStatus = el("p", { class: "status", hidden: true });
    this.libJob = new JobProgress("library build");
    this.buildButton = el("button", { type: "button", class: "secondary", id: "plan-build", text: "Build a library for this walker",
                                      onclick: () => this.buildLibrary() });
    this.libSize = field({ id: "plan-build-size", label: "Size of a new library", value: "small", options: [] });
    this.libNote = el("p", { class: "status", id: "plan-library-walker", role: "status", hidden: true });
    this.pickTheirs = el("button", { type: "button", class: "secondary", id: "plan-pick-walker", hidden: true,
                                     onclick: () => this._pickLibraryWalker() });
    this.planButton = el("button", { type: "button", id: "plan-run", text: "Plan", onclick: () => this.plan() });
    this.execButton = el("button", { type: "button", id: "plan-execute", text: "Execute (receding horizon)", disabled: true,
                                     onclick: () => this.execute() });
    this.execJob = new JobProgress("execution");
    this.compare = el("table", { id: "plan-compare", class: "steps" });
    this.legend = el("ul", { class: "legend", id: "plan-legend" });
    this.profile.node.after(this.legend);
    this.execOut = el("div", { id: "plan-execution" });
    r.append(terrainBox,
      el("div", { class: "card" }, el("h3", { text: "Library and planners" }),
        el("div", { class: "field-grid" }, f.library.root, f.cost.root, f.goal_x.root, f.z0.root),
        this.libNote, el("div", { class: "actions" }, this.pickTheirs), el("div", { class: "field-grid" }, this.libSize.root),
        el("div", { class: "actions" }, this.buildButton), this.libJob.root, this.libStatus,
        el("fieldset", {}, el("legend", { text: "Planners to compare" }), ...this.plannerBoxes.map((b) => b.root)),
        el("div", { class: "field-grid" }, f.exec_planner.root, f.horizon.root),
        el("div", { class: "actions" }, this.planButton, this.execButton), this.status, this.execJob.root),
      el("div", { class: "card table-wrap" }, el("h3", { text: "Planners side by side" }), this.compare),
      el("div", { class: "card" }, el("h3", { text: "Execution" }), this.execOut));
    f.library.input.addEventListener("change", () => this._describeLibrary());
    this._sizes();
    this.loadLibraries();
    this.loadPlanners();
    this.drawTerrain();
  }

  _read() {
    const f = this.f;
    this.store.update((sc) => {
      const p = sc.plan;
      p.library = f.library.input.value || null;
      p.cost = f.cost.input.value;
      p.goal_x = f.goal_x.value();
      p.z0 = f.z0.value();
      p.exec_planner = f.exec_planner.input.value;
      p.horizon = f.horizon.value();
      p.planners = PLANNERS.filter((_, i) => this.plannerBoxes[i].value()).map(([n]) => n);
    });
  }

  load() {
    if (!this.f) return;
    const s = this.store.s.plan;
    this.terrain.set(s.terrain);
    this.f.cost.input.value = s.cost;
    this.f.goal_x.input.value = s.goal_x;
    this.f.z0.input.value = s.z0 ?? "";
    this.f.exec_planner.input.value = s.exec_planner;
    this.f.horizon.input.value = s.horizon ?? "";
    PLANNERS.forEach(([n], i) => { this.plannerBoxes[i].input.checked = s.planners.includes(n); });
    if (s.library) this.f.library.input.value = s.library;
    this.drawTerrain();
  }

  /** The server's planner descriptions, as tooltips of the checkboxes. */
  async loadPlanners() {
    if (!api.has("/api/plan/planners", "get")) return;
    try {
      const { planners } = await api.get("/api/plan/planners");
      const text = Object.fromEntries(planners.map((p) => [p.name, p.description]));
      PLANNERS.forEach(([n], i) => { if (text[n]) this.plannerBoxes[i].root.title = text[n]; });
    } catch {
      // descriptions are a courtesy; the panel works without them
    }
  }

  async loadLibraries(select = null) {
    if (!api.has("/api/libraries", "get")) {
      setStatus(this.libStatus, api.notAvailable("Libraries", "GET /api/libraries"), "warn");
      return;
    }
    try {
      const libs = await api.get("/api/libraries");
      this.libraries = libs;
      this.f.library.input.replaceChildren(...libs.map((l) => el("option", {
        value: l.id, "data-walker": this._walkerOf(l),
        text: `${l.name} — for ${this._walkerOf(l)} (${l.feasible} of ${l.size} primitives feasible)` })));
      const want = select || this.store.s.plan.library;
      if (want && libs.some((l) => l.id === want)) this.f.library.input.value = want;
      this._read();
      if (select) this._describeLibrary();
      else this._onWalker();
      setStatus(this.libStatus, libs.length ? "" : "No library yet: build one.", libs.length ? "info" : "warn");
    } catch (err) {
      setStatus(this.libStatus, err.message, "error");
    }
  }

  /** The walker a library was made for, by name: its preset's, or its own. */
  _walkerOf(lib) {
    return lib.walker ? (lib.walker.preset || lib.walker.name) : "an unnamed walker";
  }

  /** The sizes a new library for the picked walker may have. */
  _sizes() {
    const compass = this._pickedIsCompass();
    const options = compass
      ? [["small", "small: 4 step lengths × 3 height changes × 2 shapes (quick)"], ["like", "like the selected library"]]
      : [["small", "small: 1 step length × 3 height changes × 2 shapes, 18 primitives (about a minute)"],
         ["default", "default: 3 step lengths × 5 height changes × 3 shapes, 675 primitives (several minutes)"]];
    const before = this.libSize.input.value;
    this.libSize.input.replaceChildren(...options.map(([v, t]) => el("option", { value: v, text: t })));
    this.libSize.input.value = options.some(([v]) => v === before) ? before : "small";
    this.libSize.root.dataset.kind = compass ? "compass" : "walker";
  }

  /** Say which walker the selected library is for, and when it is not the picked one. */
  _describeLibrary() {
    const lib = this._selected();
    const mine = this._pickedName();
    this.buildButton.textContent = `Build a library for ${mine}`;
    this.pickTheirs.hidden = true;
    if (!lib) return setStatus(this.libNote, "");
    const theirs = this._walkerOf(lib);
    const match = this._matches(lib);
    this.libNote.dataset.match = String(match);
    this.libNote.dataset.walker = theirs;
    if (!match && lib.walker && lib.walker.preset && this.walkers) {
      this.pickTheirs.textContent = `Pick ${lib.walker.preset} in Walkers`;
      this.pickTheirs.hidden = false;
    }
    setStatus(this.libNote, match ? `This library is for ${theirs}, the walker picked in Walkers.`
      : `This library is for ${theirs}, not for ${mine} (the walker picked in Walkers): the server refuses to plan `
        + `${mine} with it. Build a library for ${mine} below, choose one of ${mine}'s, or pick ${theirs}.`,
    match ? "ok" : "warn");
  }

  _pickLibraryWalker() {
    const lib = this._selected();
    if (lib && lib.walker && lib.walker.preset && this.walkers) this.walkers.choose(lib.walker.preset);
  }

  /** The request fields of a new library: small and quick, or the selected library's spec
   * (a compass gait), or gaitcore's default (any other walker). */
  _buildSpec() {
    const size = this.libSize.value();
    if (!this._pickedIsCompass()) return size === "small" ? { walker_spec: SMALL_WALKER_SPEC } : {};
    if (size === "small") {
      return { spec: { step_lengths: [0.25, 0.3, 0.35, 0.4], height_changes: [-0.025, 0.0, 0.025],
                       shapes: [[-0.6, -0.45], [-1.2, -1.2]] } };
    }
    const lib = this._selected();
    if (!lib || lib.spec.kind === "walker") return {};
    const keys = Object.keys(api.loadedSchemas().LibrarySpecBody?.properties || {});
    return { spec: Object.fromEntries(keys.filter((k) => lib.spec[k] !== undefined && lib.spec[k] !== null)
      .map((k) => [k, lib.spec[k]])) };
  }

  async buildLibrary() {
    if (!api.has("/api/libraries", "post")) {
      setStatus(this.libStatus, api.notAvailable("Building libraries", "POST /api/libraries"), "warn");
      return;
    }
    this.buildButton.disabled = true;
    try {
      const body = { model: this.walkers ? this.walkers.spec() : "heavy_hip", ...this._buildSpec() };
      const { job, result } = await this.libJob.run("/api/libraries", body);
      setStatus(this.libStatus, `Library job ${job.status}: ${job.message}`, job.status === "succeeded" ? "ok" : "warn");
      await this.loadLibraries(result && (result.id || result.library_id));
    } catch (err) {
      setStatus(this.libStatus, err.message, "error");
    } finally {
      this.buildButton.disabled = false;
    }
  }

  async drawTerrain() {
    try {
      this.terrain.clearErrors();
      this.course = await generate(this.terrain.value(), null);
      this._drawPlan(this.plans.find((p) => p.status === "success") || null);
    } catch (err) {
      if (err instanceof api.ApiError && err.status === 422) this.terrain.showError(err);
      else setStatus(this.terrain.status, err.message, "error");
    }
  }

  /** The POST /api/plan body for one planner (the server's default start unless z0 is set). */
  request(planner) {
    const s = this.store.s.plan;
    const body = { terrain: s.terrain, planner, cost: s.cost, goal: { x: s.goal_x } };
    if (s.library) body.library = s.library;
    if (this.walkers && this._picked()) body.model = this.walkers.spec();
    if (s.z0 !== null) body.start = { z: s.z0 };
    return body;
  }

  async plan() {
    const s = this.store.s.plan;
    if (!s.planners.length) return setStatus(this.status, "Choose at least one planner.", "warn");
    this.planButton.disabled = true;
    setStatus(this.status, `Planning with ${s.planners.join(", ")}…`);
    this.plans = [];
    try {
      for (const planner of s.planners) {
        try {
          this.plans.push({ planner, ...(await api.post("/api/plan", this.request(planner))) });
        } catch (err) {
          if (err instanceof api.ApiError && err.status === 422) {
            showFieldErrors(err, { x: this.f.goal_x, z: this.f.z0, library: this.f.library, model: this.f.library }, this.status);
            return;
          }
          this.plans.push({ planner, status: "error", message: err.message });
        }
      }
      this._compare();
      const best = this.plans.find((p) => p.status === "success");
      this._drawPlan(best || null);
      this.execButton.disabled = !best;
      const why = this.plans.filter((p) => p.status !== "success").map((p) => `${p.planner}: ${p.message}`);
      setStatus(this.status, best ? `Plan found by ${best.planner}: ${best.message}`
        : `No planner found a plan. ${why.join("; ")}.`, best ? "ok" : "warn");
      this.root.dataset.state = best ? "planned" : "no-plan";
    } finally {
      this.planButton.disabled = false;
    }
  }

  _compare() {
    const head = el("tr", {}, ["planner", "status", "steps", "cost", "walk time [s]", "nodes expanded", "planning time [ms]",
                               "why"].map((t) => el("th", { scope: "col", text: t })));
    // A failed planner has no plan: no steps, cost or walk time to show (the API's zeros
    // mean "nothing"), but its search effort and its reason.
    const rows = this.plans.map((p) => {
      const ok = p.status === "success";
      return el("tr", { "data-planner": p.planner, "data-status": p.status }, [
        p.planner, p.status, ok ? p.primitives.length : "—", ok ? fmt(p.cost, 5) : "—",
        ok ? fmt(p.step_times.reduce((a, b) => a + b, 0), 5) : "—", p.nodes_expanded ?? "—",
        p.wall_time !== undefined ? fmt(p.wall_time * 1000, 4) : "—", ok ? "" : p.message]
        .map((v, i) => el("td", { text: String(v), class: i === 7 ? "why" : null })));
    });
    this.compare.replaceChildren(el("thead", {}, head), el("tbody", {}, rows));
  }

  _drawPlan(p) {
    if (!this.course) return;
    const data = { ...this.course, goal: this.store.s.plan.goal_x };
    data.others = this.plans.filter((o) => o !== p && o.status === "success" && o.footholds);
    if (p && p.footholds) {
      data.footholds = p.footholds;
      // intervals[k] = [z_lo, z_hi] of step k (z_hi null: unbounded above).
      const bands = p.intervals;
      const scale = Math.max(...p.z_plus, ...bands.map((b) => (b[1] === null ? 0 : b[1])));
      data.bands = p.z_plus.map((z, k) => ({
        x0: p.footholds[k][0], x1: p.footholds[k + 1][0], y: Math.max(p.footholds[k][1], p.footholds[k + 1][1]), z,
        lo: bands[k][0], hi: bands[k][1] === null ? Infinity : bands[k][1], scale,
      }));
    }
    this.profile.set(data);
    this.profile.node.dataset.footholds = p && p.footholds ? String(p.footholds.length) : "0";
    this.profile.node.dataset.plans = String((p && p.footholds ? 1 : 0) + data.others.length);
    this._legend(p, data.others);
  }

  /** What the profile's marks mean (the speed bands are entry speeds, not heights). */
  _legend(p, others) {
    const item = (cls, text) => el("li", {}, el("span", { class: `swatch ${cls}` }), text);
    const items = [item("goal-swatch", `goal: reach x = ${this.store.s.plan.goal_x} m`)];
    if (p && p.footholds) {
      items.push(item("dot foothold-swatch", `footholds of ${p.planner}`),
                 item("band-swatch", `above each step: its admissible entry speed θ̇² (shaded) and the planned one (line), `
                   + "drawn on a speed scale of their own, not the height axis; hover for the values"));
    }
    others.forEach((o, k) => items.push(item(`plan-swatch plan-${k + 1}`, `footholds of ${o.planner} (${o.primitives.length} steps)`)));
    this.legend.replaceChildren(...items);
  }

  async execute() {
    if (!api.has("/api/plan/execute", "post")) {
      setStatus(this.status, api.notAvailable("Execution", "POST /api/plan/execute"), "warn");
      return;
    }
    const s = this.store.s.plan;
    this.execButton.disabled = true;
    try {
      const body = { ...this.request(s.exec_planner), horizon: s.horizon };
      const { job, result } = await this.execJob.run("/api/plan/execute", body);
      if (!result) {
        setStatus(this.status, `Execution ${job.status}: ${job.message}`, "warn");
        return;
      }
      this.execOut.replaceChildren(
        el("p", { id: "exec-status", "data-status": result.status, text: `${result.status}: ${result.message}` }),
        el("p", { id: "exec-summary", text: `${result.steps.length} steps walked in the full simulation; largest relative `
                  + `error of the predicted impact speeds θ̇⁻: ${result.max_speed_error.toExponential(1)}` }));
      this.root.dataset.executed = result.status;
      this.execOut.dataset.footholds = String(result.footholds.length);
      if (result.result_id) await this.viz.show(result.result_id);
    } catch (err) {
      setStatus(this.status, err.message, "error");
    } finally {
      this.execButton.disabled = false;
    }
  }
}
