// Simulate: the page's walker (the Walkers tab's pick; a compass preset is the side panel's
// walker), a terrain, a start and a controller (the compass: passive, or the VHC controller
// holding the designed gait; any other walker: passive, joint PD or HZD holding a gait, see
// walker_sim.js) → POST /api/simulate (or a job for long walks) → the walk plays in the 3D
// view; plots of energy, joint angles and rates, torques, tracking errors, ground reaction,
// the step-to-step iterates and the orbit, a step table, the status and why a fall
// happened, downloads.

import * as api from "./api.js";
import { CanvasPlot } from "./canvasplot.js";
import { describeLoc, el, field, fmt, humanize, setStatus, showFieldErrors } from "./dom.js";
import { JobProgress } from "./jobs.js";
import { COLORS, linePlot, seriesPlot } from "./plots.js";
import { GENTLE_TERRAINS, isCompass, simulateRequest } from "./state.js";
import { ProfileView, TerrainForm, generate } from "./terrain.js";
import { GeneralSettings, jointNames } from "./walker_sim.js";

/** Synchronous POST /api/simulate takes at most this many steps (SimulateRequest.steps). */
function syncMaxSteps() {
  return api.loadedSchemas().SimulateRequest?.properties?.steps?.maximum ?? 100;
}

/** Rows of the step table on one page. */
const STEP_PAGE = 50;

const ITERATES_COMPASS = "Step to step: the stance rate θ̇⁺ₖ just after each foot strike (constant on a limit cycle)";
const TRACKING_COMPASS = "Tracking error y = q2 − φ(q1) of the constraint controller";
const COMPASS_RATES = ["θ̇ = q̇1 (stance)", "q̇2 (swing, relative)"];

/** The joints' and motors' names of a walk: the response's own, else the walker's description. */
function walkNames(result, d) {
  const joints = result.joint_names ?? result.walker?.joints ?? (d ? jointNames(d) : result.trajectory.q[0].map((_, i) => `q${i + 1}`));
  const motors = result.motor_names ?? result.walker?.motors ?? (d ? d.actuated : []);
  return { joints, motors };
}

export class Simulate extends EventTarget {
  constructor(root, store, model, designer, viz) {
    super();
    Object.assign(this, { root, store, model, designer, viz });
    this.result = null;
  }

  init() {
    const s = this.store.s.simulate;
    const r = this.root;
    r.append(el("h2", { class: "visually-hidden", text: "Simulate" }));
    const terrainBox = el("div", { class: "card" });
    this.terrain = new TerrainForm(terrainBox, { prefix: "sim", initial: s.terrain, presets: GENTLE_TERRAINS });
    this.profile = new ProfileView(el("div", { class: "plot profile-host" }), { label: "terrain profile" });
    terrainBox.append(this.profile.node);
    this.terrain.addEventListener("changed", () => {
      this.store.update((sc) => { sc.simulate.terrain = this.terrain.value(); });
      this.drawTerrain();
    });

    this.vhcAvailable = api.schemaKinds("Controller").includes("vhc");
    const f = (this.f = {
      controller: field({ id: "sim-controller", label: "Controller", value: s.controller.kind,
                          options: [["passive", "passive (no hip torque)"],
                                    ["vhc", `VHC: hold the designed gait${this.vhcAvailable ? "" : " — not available on this server"}`]],
                          onChange: () => this._read() }),
      kp: field({ id: "sim-kp", name: "kp", label: "k_p", unit: "1/s²", value: s.controller.kp, min: 0, onChange: () => this._read() }),
      kd: field({ id: "sim-kd", name: "kd", label: "k_d", unit: "1/s", value: s.controller.kd, min: 0, onChange: () => this._read() }),
      u_max: field({ id: "sim-umax", name: "u_max", label: "Torque limit", unit: "N·m", value: s.controller.u_max ?? "",
                     optional: true, hint: "empty: none", onChange: () => this._read() }),
      z0: field({ id: "sim-z0", name: "z0", label: "Entry speed θ̇0²", unit: "rad²/s²", value: s.start.z0 ?? "", optional: true,
                  hint: "on the constraint at θ0; empty: the fixed point Z*", onChange: () => this._read() }),
      x: field({ id: "sim-drake", name: "x", label: "Start state [θ_st, θ_sw, θ̇_st, θ̇_sw]", type: "text",
                 value: s.start.drake.join(", "), hint: "Drake's convention, rad and rad/s, just after a foot strike",
                 onChange: () => this._read() }),
      steps: field({ id: "sim-steps", name: "steps", label: "Steps", value: s.steps, min: 1, max: 10000, step: 1,
                     hint: `more than ${syncMaxSteps()} run as a job`, onChange: () => this._read() }),
    });
    f.controller.input.querySelector('option[value="vhc"]').disabled = !this.vhcAvailable;
    f.x.root.classList.add("wide");
    this.vhcFields = el("div", { class: "field-grid" }, f.kp.root, f.kd.root, f.u_max.root, f.z0.root);
    this.passiveFields = el("div", { class: "field-grid" }, f.x.root);
    this.walkerLine = el("p", { class: "hint", id: "sim-walker" });
    this.general = new GeneralSettings(this.store);
    this.compassBox = el("div", { id: "sim-compass" }, el("div", { class: "field-grid" }, f.controller.root),
                         this.vhcFields, this.passiveFields);
    this.runButton = el("button", { type: "button", id: "sim-run", text: "Run simulation", onclick: () => this.run() });
    this.job = new JobProgress("simulation");
    this.status = el("p", { class: "status", id: "sim-status", role: "status", "aria-live": "polite", hidden: true });
    this.downloads = el("div", { class: "actions", id: "sim-downloads", hidden: true });
    this.plots = { energy: el("div", { class: "plot", id: "plot-energy" }), rates: el("div", { class: "plot", id: "plot-rates" }),
                   iterates: el("div", { class: "plot", id: "plot-iterates" }), torque: el("div", { class: "plot", id: "plot-torque" }),
                   tracking: el("div", { class: "plot", id: "plot-tracking" }), reaction: el("div", { class: "plot", id: "plot-reaction" }),
                   friction: el("div", { class: "plot", id: "plot-friction" }), angles: el("div", { class: "plot", id: "plot-angles" }),
                   phase: el("div", { class: "plot", id: "plot-phase" }) };
    this.table = el("table", { id: "step-table", class: "steps" });
    this.prevPage = el("button", { type: "button", class: "secondary", id: "step-prev", text: "← Previous steps",
                                   onclick: () => this._table(this.steps, this.stepPage - 1) });
    this.nextPage = el("button", { type: "button", class: "secondary", id: "step-next", text: "Next steps →",
                                   onclick: () => this._table(this.steps, this.stepPage + 1) });
    this.pageText = el("span", { class: "hint", "aria-live": "polite" });
    this.pager = el("div", { class: "actions", id: "step-pager", hidden: true }, this.prevPage, this.pageText, this.nextPage);
    r.append(
      el("div", { class: "run-bar" }, this.runButton, this.status, this.downloads), this.job.root,
      el("div", { class: "settings-grid" },
        el("div", { class: "card" }, el("h3", { text: "Start and controller" }), this.walkerLine,
          el("div", { class: "field-grid" }, f.steps.root), this.compassBox, this.general.root),
        terrainBox),
      el("div", { class: "plot-grid" },
        el("figure", { class: "card" }, el("figcaption", { text: "Total mechanical energy" }), this.plots.energy),
        this.anglesFigure = el("figure", { class: "card", hidden: true },
          el("figcaption", { text: "Joint angles q (q1: the stance link, absolute; the others relative to their parent)" }),
          this.plots.angles),
        el("figure", { class: "card" }, el("figcaption", { text: "Joint rates" }), this.plots.rates),
        el("figure", { class: "card" }, this.iteratesCaption = el("figcaption", { text: ITERATES_COMPASS }), this.plots.iterates),
        el("figure", { class: "card" }, this.torqueCaption = el("figcaption", { text: "Hip torque u (0 for the passive walker)" }),
          this.plots.torque),
        this.trackingFigure = el("figure", { class: "card" },
          this.trackingCaption = el("figcaption", { text: TRACKING_COMPASS }), this.plots.tracking),
        el("figure", { class: "card" }, el("figcaption", { text: "Ground reaction on the stance foot (world frame: x forward, y up)" }),
          this.plots.reaction),
        this.frictionFigure = el("figure", { class: "card" },
          el("figcaption", { text: "Friction ratio |F_t| / F_n along the ground under the stance foot: the least "
                                   + "friction coefficient μ that holds it (gap: the ground would have to pull)" }),
          this.plots.friction),
        this.phaseFigure = el("figure", { class: "card", hidden: true },
          this.phaseCaption = el("figcaption", { text: "The walked orbit on the phase portrait, one colour per step" }),
          this.plots.phase)),
      el("div", { class: "card table-wrap" }, el("h3", { text: "Steps" }), this.table, this.pager));
    this.energyPlot = linePlot(this.plots.energy, { x: { label: "t", unit: "s" }, y: { label: "E", unit: "J" },
                                                    series: [{ label: "energy" }] });
    this.ratePlot = seriesPlot(this.plots.rates, { x: { label: "t", unit: "s" }, y: { label: "rate", unit: "rad/s" } });
    this.anglePlot = seriesPlot(this.plots.angles, { x: { label: "t", unit: "s" }, y: { label: "q", unit: "rad" } });
    this.iteratePlot = seriesPlot(this.plots.iterates, { x: { label: "k", unit: "step" }, y: { label: "θ̇⁺ₖ", unit: "rad/s" },
                                                         points: { show: true, size: 6 } });
    this.torquePlot = seriesPlot(this.plots.torque, { x: { label: "t", unit: "s" }, y: { label: "u", unit: "N·m" } });
    this.trackingPlot = seriesPlot(this.plots.tracking, { x: { label: "t", unit: "s" }, y: { label: "y", unit: "rad" } });
    this.phasePlot = new CanvasPlot(this.plots.phase, { height: 260, label: "the walked orbit on the phase portrait" });
    this._emptyPlots();
    this.reactionPlot = linePlot(this.plots.reaction, { x: { label: "t", unit: "s" }, y: { label: "F", unit: "N" },
                                                        series: [{ label: "F_x (forward)" }, { label: "F_y (up)" }] });
    this.frictionPlot = linePlot(this.plots.friction, { x: { label: "t", unit: "s" }, y: { label: "|F_t| / F_n", unit: "" },
                                                        series: [{ label: "friction ratio |F_t| / F_n" }] });
    this._toggle();
    this.drawTerrain();
  }

  /** Is the page's walker another than the compass (the Walkers tab's pick)? */
  get isGeneral() {
    return this.store.s.walker !== null && this.store.s.walker !== undefined;
  }

  /** The Walkers tab shows a walker (its WalkerDescription): the settings follow it. */
  setWalker(d) {
    this.walker = d;
    const general = this.isGeneral;
    this.root.dataset.walker = d.preset || d.name;
    this.root.dataset.walkerKind = general ? "general" : "compass";
    this.walkerLine.textContent = general
      ? `Walker: ${d.preset || d.name} (${d.n} coordinates, motors: ${d.actuated.join(", ") || "none"}), picked in the Walkers tab.`
      : `Walker: ${d.preset || "compass gait"} (compass gait, its parameters on the left; pick another in the Walkers tab).`;
    this.compassBox.hidden = general;
    this.general.root.hidden = !general;
    if (general) this.general.setWalker(d);
    if (!this.result) this._emptyPlots();
  }

  /** Empty charts with their axes and series before the first walk. */
  _emptyPlots() {
    const general = this.isGeneral && this.walker;
    const joints = general ? jointNames(this.walker) : null;
    this.ratePlot.setData([], general ? joints.map(() => []) : [[], []],
                          general ? joints.map((n, i) => `q̇${i + 1} ${n}`) : COMPASS_RATES);
    this.anglesFigure.hidden = !general;
    if (general) this.anglePlot.setData([], joints.map(() => []), joints.map((n, i) => `q${i + 1} ${n}`));
    this.iteratePlot.setData([], [[]], ["θ̇⁺ₖ"]);
    this.torquePlot.setData([], [[]], ["hip torque u"]);
    this.trackingPlot.setData([], [[]], ["y = q2 − φ(q1)"]);
  }

  load() {
    const s = this.store.s.simulate, f = this.f;
    this.terrain.set(s.terrain);
    f.controller.input.value = s.controller.kind;
    f.kp.input.value = s.controller.kp;
    f.kd.input.value = s.controller.kd;
    f.u_max.input.value = s.controller.u_max ?? "";
    f.z0.input.value = s.start.z0 ?? "";
    f.x.input.value = s.start.drake.join(", ");
    f.steps.input.value = s.steps;
    this._toggle();
    this.general.load();
    this.drawTerrain();
  }

  _toggle() {
    const vhc = this.f.controller.input.value === "vhc";
    this.vhcFields.hidden = !vhc;
    this.passiveFields.hidden = vhc;
  }

  _read() {
    const f = this.f;
    this._toggle();
    this.store.update((sc) => {
      const s = sc.simulate;
      s.controller = { kind: f.controller.input.value, kp: f.kp.value(), kd: f.kd.value(), u_max: f.u_max.value() };
      s.start = { z0: f.z0.value(), drake: f.x.value().split(/[\s,]+/).filter(Boolean).map(Number) };
      s.steps = f.steps.value();
    });
  }

  async drawTerrain() {
    try {
      this.terrain.clearErrors();
      this.course = await generate(this.terrain.value(), this.profile);
    } catch (err) {
      if (err instanceof api.ApiError && err.status === 422) this.terrain.showError(err);
      else setStatus(this.terrain.status, err.message, "error");
    }
  }

  request() {
    if (this.isGeneral) return simulateRequest(this.store.s);
    const s = this.store.s.simulate;
    const body = { model: this.model.spec(), terrain: s.terrain, steps: s.steps };
    if (s.controller.kind === "vhc") {
      body.controller = { kind: "vhc", constraint: this.designer.constraint(), kp: s.controller.kp, kd: s.controller.kd };
      if (s.controller.u_max !== null) body.controller.u_max = s.controller.u_max;
      body.start = { on_constraint: true };
      if (s.start.z0 !== null) body.start.z0 = s.start.z0;
    } else {
      body.controller = { kind: "passive" };
      body.state = { convention: "drake", x: s.start.drake };
    }
    return body;
  }

  async run() {
    const body = this.request();
    const asJob = body.steps > syncMaxSteps();
    if (asJob) body.sample_dt = null;
    for (const k of Object.keys(this.f)) this.f[k].setError(null);
    this.general.clearErrors();
    this.terrain.clearErrors();
    setStatus(this.status, asJob ? "Running as a job…" : "Simulating…", "info");
    this.runButton.disabled = true;
    this.root.dataset.state = "running";
    this.downloads.hidden = true; // the last run's files, not this one's
    try {
      if (asJob) {
        const { job, result, partial } = await this.job.run("/api/jobs/simulate", body);
        if (!result) {
          setStatus(this.status, `Job ${job.status}: ${job.message}`, job.status === "cancelled" ? "warn" : "error");
          this.root.dataset.state = job.status;
          return;
        }
        this.show(result, { partial });
        await this.viz.show(result.result_id);
      } else {
        // One request: the server plays the walk in this page's 3D view as it answers.
        const result = await api.post(this.viz.showing("/api/simulate"), body);
        this.show(result);
        this.viz.shown(result.result_id);
      }
    } catch (err) {
      this.root.dataset.state = "error";
      if (err instanceof api.ApiError && err.status === 422) this._placeError(err);
      else setStatus(this.status, humanize(err.message), "error");
    } finally {
      this.runButton.disabled = false;
    }
  }

  _placeError(err) {
    if (this.isGeneral) return this._placeGeneralError(err);
    const fields = { kp: this.f.kp, kd: this.f.kd, u_max: this.f.u_max, z0: this.f.z0, x: this.f.x, steps: this.f.steps };
    const items = err.items;
    if (items.some((i) => (i.loc || []).includes("terrain"))) this.terrain.showError(err);
    if (items.some((i) => (i.loc || []).includes("model"))) {
      setStatus(this.status, `${humanize(err.message)} (see the walker's parameters on the left)`, "error");
      return;
    }
    showFieldErrors(err, fields, this.status);
  }

  /** A 422 on a general walker's request: each message beside the field it names. */
  _placeGeneralError(err) {
    const items = err.items.length ? err.items : [{ loc: [], msg: err.message }];
    const leftovers = [];
    for (const item of items) {
      const loc = (item.loc || []).map(String).filter((p) => p !== "body");
      if (loc[0] === "terrain") {
        this.terrain.showError(err);
        continue;
      }
      if (loc[0] === "model") {
        leftovers.push(`the walker: ${humanize(item.msg)} (see the Walkers tab)`);
        continue;
      }
      const fields = loc[0] === "steps" ? [this.f.steps] : this.general.fieldsAt(loc);
      if (fields.length) fields.forEach((x) => x.setError(item.msg));
      else leftovers.push(loc.length ? `${describeLoc(loc)}: ${item.msg}` : humanize(item.msg));
    }
    setStatus(this.status, leftovers.length ? leftovers.join("; ") : "Check the fields marked below.", "error");
  }

  /** Draw a walk; `partial`: a cancelled job's, kept up to where it stopped. */
  show(result, { partial = false } = {}) {
    this.result = result;
    const ok = result.ok;
    const k = result.steps.length;
    if (partial) {
      setStatus(this.status, `Cancelled after ${k} step${k === 1 ? "" : "s"}: what was walked is kept `
        + "(plots, step table and downloads below).", "warn");
    } else {
      setStatus(this.status, `${ok ? "Walked" : "Stopped"}: ${result.message} (status ${result.status}).`, ok ? "ok" : "warn");
    }
    this.root.dataset.state = partial ? "cancelled" : result.status;
    this.root.dataset.partial = String(partial);
    const tr = result.trajectory;
    this.energyPlot.setData(tr.t, [tr.energy]);
    if (this._generalResult(result)) this._showGeneral(result);
    else this._showCompass(result);
    const reaction = tr.ground_reaction || [];
    this.reactionPlot.setData(reaction.length ? tr.t : [], [reaction.map((f) => f[0]), reaction.map((f) => f[1])]);
    this.plots.reaction.dataset.points = String(reaction.length);
    this.plots.tracking.dataset.points = String(tr.outputs ? tr.outputs.length : 0);
    // The friction ratio as the server's core resolved it (null where F_n ≤ 0: a gap).
    const ratio = tr.friction_ratio || [];
    this.frictionFigure.hidden = !tr.friction_ratio;
    this.frictionPlot.setData(ratio.length ? tr.t : [], [ratio]);
    const held = ratio.filter((v) => v !== null);
    this.plots.friction.dataset.points = String(held.length);
    this.plots.friction.dataset.max = held.length ? String(Math.max(...held)) : "";
    this._table(result.steps, 0, this._generalResult(result) ? "q̇1⁺" : "θ̇⁺");
    this.downloads.replaceChildren(
      el("a", { class: "button secondary", href: api.resultUrl(result.result_id, "csv"), download: "",
                text: `Samples (CSV${partial ? ", partial" : ""})` }),
      el("a", { class: "button secondary", href: api.resultUrl(result.result_id, "json"), download: "",
                text: `Result (JSON${partial ? ", partial" : ""})` }));
    this.downloads.hidden = false;
    this.dispatchEvent(new CustomEvent("result", { detail: result }));
  }

  /** Was the shown walk the compass's (the designer draws its orbit)? */
  get showsCompass() {
    return Boolean(this.result) && !this._generalResult(this.result);
  }

  /** A walk of a general walker (n coordinates, m motors), as opposed to the compass's. */
  _generalResult(result) {
    return result.request?.model !== undefined ? !isCompass(result.request.model) : this.isGeneral;
  }

  _showCompass(result) {
    const tr = result.trajectory;
    this.anglesFigure.hidden = true;
    this.phaseFigure.hidden = true;
    this.iteratesCaption.textContent = ITERATES_COMPASS;
    this.torqueCaption.textContent = "Hip torque u (0 for the passive walker)";
    this.trackingCaption.textContent = TRACKING_COMPASS;
    this.ratePlot.setData(tr.t, [tr.dq.map((d) => d[0]), tr.dq.map((d) => d[1])], COMPASS_RATES);
    this.iteratePlot.setData(result.steps.map((st) => st.index), [result.steps.map((st) => st.dq_post[0])], ["θ̇⁺ₖ"]);
    this.plots.iterates.dataset.points = String(result.steps.length);
    this.torquePlot.setData(tr.t, [tr.torque], ["hip torque u"]);
    // The server's samples as they are: the tracking error exists for the constraint
    // controller only; older servers send neither array.
    this.trackingFigure.hidden = !tr.outputs;
    this.trackingPlot.setData(tr.outputs ? tr.t : [], [tr.outputs ? tr.outputs.map((y) => y[0]) : []], ["y = q2 − φ(q1)"]);
    this.plots.tracking.dataset.points = String(tr.outputs ? tr.outputs.length : 0);
  }

  _showGeneral(result) {
    const tr = result.trajectory;
    const names = walkNames(result, this.walker);
    const column = (rows, i) => rows.map((r) => r[i]);
    this.anglesFigure.hidden = false;
    this.anglePlot.setData(tr.t, names.joints.map((_, i) => column(tr.q, i)), names.joints.map((n, i) => `q${i + 1} ${n}`));
    this.ratePlot.setData(tr.t, names.joints.map((_, i) => column(tr.dq, i)), names.joints.map((n, i) => `q̇${i + 1} ${n}`));
    const u = tr.u ?? tr.torque.map((v) => (Array.isArray(v) ? v : [v]));
    this.torqueCaption.textContent = `Motor torques u, one per motor (${names.motors.length}; 0 for the passive walker)`;
    this.torquePlot.setData(tr.t, names.motors.map((_, j) => column(u, j)), names.motors.map((n) => `u ${n}`));
    this.plots.torque.dataset.points = String(u.length);
    this.trackingFigure.hidden = !tr.outputs;
    this.trackingCaption.textContent = "Tracking error y = H₀q − B(s) of each output of the HZD controller";
    const m = tr.outputs ? tr.outputs[0]?.length ?? names.motors.length : 0;
    const outLabels = Array.from({ length: m }, (_, j) => `y${j + 1} ${names.motors[j] ?? ""}`.trim());
    this.trackingPlot.setData(tr.outputs ? tr.t : [], outLabels.map((_, j) => (tr.outputs ? column(tr.outputs, j) : [])),
                              outLabels.length ? outLabels : ["y"]);
    this.plots.tracking.dataset.points = String(tr.outputs ? tr.outputs.length : 0);
    this._iteratesGeneral(result, names);
    this._phaseGeneral(result, names);
  }

  /**
   * Step to step: under the HZD controller the gait's phase rate θ̇⁺ₖ = c q̇ at each step's
   * start (the server's per-step phase data), else the stance link's rate after each strike.
   */
  _iteratesGeneral(result, names) {
    const steps = result.steps;
    const phase = steps.length > 0 && steps.every((st) => st.theta_dot_start !== undefined && st.theta_dot_start !== null);
    if (phase) {
      this.iteratesCaption.textContent = "Step to step: the gait's phase rate θ̇⁺ₖ = c q̇ at each step's start "
        + "(constant on the gait's orbit)";
      this.iteratePlot.setData(steps.map((st) => st.index), [steps.map((st) => st.theta_dot_start)], ["θ̇⁺ₖ (phase)"],
                               { label: "θ̇⁺ₖ", unit: "rad/s" });
    } else {
      this.iteratesCaption.textContent = `Step to step: the stance rate q̇1⁺ₖ (${names.joints[0]}) just after each foot `
        + "strike (constant on a limit cycle)";
      this.iteratePlot.setData(steps.map((st) => st.index), [steps.map((st) => st.dq_post[0])], ["q̇1⁺ₖ"],
                               { label: "q̇1⁺ₖ", unit: "rad/s" });
    }
    this.plots.iterates.dataset.points = String(steps.length);
    this.plots.iterates.dataset.kind = phase ? "phase" : "rate";
  }

  /** The orbit: the stance link's angle against its rate, one curve per step. */
  _phaseGeneral(result, names) {
    const tr = result.trajectory;
    const lines = [];
    tr.t.forEach((_, i) => {
      const k = tr.step[i];
      if (!lines.length || lines.at(-1).k !== k) lines.push({ k, x: [], y: [], color: COLORS[k % COLORS.length] });
      lines.at(-1).x.push(tr.q[i][0]);
      lines.at(-1).y.push(tr.dq[i][0]);
    });
    this.phaseFigure.hidden = false;
    this.phaseCaption.textContent = `The walked orbit: the stance link's angle q1 (${names.joints[0]}) against its rate, `
      + "one colour per step (a limit cycle retraces one closed curve)";
    this.phasePlot.set({ kind: "lines", x: { label: "q1", unit: "rad" }, y: { label: "q̇1", unit: "rad/s" }, lines });
  }

  /** The step table, a page of STEP_PAGE rows at a time (a long walk is not one huge page). */
  _table(steps, page = 0, rate = this.rateName ?? "θ̇⁺") {
    this.steps = steps;
    this.rateName = rate;
    const pages = Math.max(1, Math.ceil(steps.length / STEP_PAGE));
    page = Math.min(Math.max(0, page), pages - 1);
    this.stepPage = page;
    const shown = steps.slice(page * STEP_PAGE, (page + 1) * STEP_PAGE);
    const head = el("tr", {}, ["#", "t impact [s]", "duration [s]", "step length [m]", "Δx [m]", "Δy [m]",
                               `${rate} [rad/s]`, "energy lost [J]"].map((t) => el("th", { scope: "col", text: t })));
    const rows = shown.map((s) => el("tr", {}, [s.index, fmt(s.t_impact, 5), fmt(s.duration, 5), fmt(s.step_length, 5),
                                                fmt(s.step_dx, 4), fmt(s.step_dy, 4), fmt(s.dq_post[0], 5), fmt(s.energy_lost, 4)]
      .map((v) => el("td", { text: v }))));
    const range = steps.length > STEP_PAGE
      ? `, steps ${page * STEP_PAGE + 1}–${page * STEP_PAGE + shown.length} shown` : "";
    const caption = el("caption", { text: steps.length ? `${steps.length} foot strikes${range}` : "no foot strike" });
    this.table.replaceChildren(caption, el("thead", {}, head), el("tbody", {}, rows));
    this.pager.hidden = pages === 1;
    this.pager.dataset.page = String(page);
    this.pageText.textContent = `page ${page + 1} of ${pages}`;
    this.prevPage.disabled = page === 0;
    this.nextPage.disabled = page === pages - 1;
  }
}
