// Limit cycle: Newton on the step-to-step return map, as a job (POST /api/jobs/limit-cycle,
// with progress and cancel; POST /api/limit-cycle on a server without it): the fixed
// point, period, step length and the return map's eigenvalues against the unit circle, or
// plainly that no cycle was found and why.

import * as api from "./api.js";
import { el, field, fmt, setStatus, showFieldErrors } from "./dom.js";
import { CompassOnly } from "./compass_only.js";
import { JobProgress } from "./jobs.js";
import { unitCircle } from "./plots.js";

export class LimitCycle {
  constructor(root, store, model, designer, simulate) {
    Object.assign(this, { root, store, model, designer, simulate });
  }

  init() {
    const s = this.store.s.cycle;
    const f = (this.f = {
      slope: field({ id: "cycle-slope", name: "angle", label: "Slope", unit: "rad", value: s.terrain.kind === "slope" ? s.terrain.angle : 0,
                     hint: "0: flat ground; > 0 descends", onChange: () => this._read() }),
      controller: field({ id: "cycle-controller", label: "Controller", value: s.controller,
                          options: [["passive", "passive"], ["vhc", "VHC: the designed gait (gains from Simulate)"]],
                          onChange: () => this._read() }),
      guess: field({ id: "cycle-guess", name: "x", label: "Guess [θ_st, θ_sw, θ̇_st, θ̇_sw]", type: "text",
                     value: (s.guess || this.store.s.simulate.start.drake).join(", "),
                     hint: "Drake's convention, just after a foot strike", onChange: () => this._read() }),
    });
    f.guess.root.classList.add("wide");
    if (!api.schemaKinds("Controller").includes("vhc")) f.controller.input.querySelector('option[value="vhc"]').disabled = true;
    this.useLast = el("button", { type: "button", class: "secondary", id: "cycle-use-last", disabled: true,
                                  text: "Guess: the last simulation's final state", onclick: () => this._fromSimulation() });
    this.runButton = el("button", { type: "button", id: "cycle-run", text: "Find the limit cycle", onclick: () => this.run() });
    this.status = el("p", { class: "status", id: "cycle-status", role: "status", "aria-live": "polite", hidden: true });
    this.readout = el("dl", { class: "readout", id: "cycle-readout" });
    this.circle = el("div", { class: "circle-host", id: "cycle-eigenvalues" });
    this.downloads = el("div", { class: "actions", id: "cycle-downloads", hidden: true });
    this.job = new JobProgress("limit-cycle search");
    this.compassOnly = new CompassOnly(this.store, "cycle-compass-only", "Limit-cycle searches");
    this.root.append(el("h2", { text: "Limit cycle" }), this.compassOnly.root,
      el("div", { class: "card" }, el("div", { class: "field-grid" }, f.slope.root, f.controller.root, f.guess.root),
        el("div", { class: "actions" }, this.useLast, this.runButton), this.job.root, this.status),
      el("div", { class: "plot-grid" },
        el("section", { class: "card" }, el("h3", { text: "Fixed point" }), this.readout, this.downloads),
        el("figure", { class: "card" }, el("figcaption", { text: "Return-map eigenvalues and the unit circle (inside: stable)" }), this.circle)));
    this.simulate.addEventListener("result", () => { this.useLast.disabled = false; });
    this.compassOnly.guard(this.runButton);
  }

  load() {
    const s = this.store.s.cycle;
    this.f.slope.input.value = s.terrain.kind === "slope" ? s.terrain.angle : 0;
    this.f.controller.input.value = s.controller;
    this.f.guess.input.value = (s.guess || this.store.s.simulate.start.drake).join(", ");
  }

  _read() {
    const angle = this.f.slope.value();
    this.store.update((sc) => {
      sc.cycle.terrain = Number.isFinite(angle) && angle !== 0 ? { kind: "slope", angle } : { kind: "flat" };
      sc.cycle.controller = this.f.controller.input.value;
      sc.cycle.guess = this.f.guess.value().split(/[\s,]+/).filter(Boolean).map(Number);
    });
  }

  _fromSimulation() {
    const r = this.simulate.result;
    if (!r) return;
    this.f.guess.input.value = r.final.drake_state.map((v) => v.toFixed(8)).join(", ");
    this._read();
  }

  request() {
    const s = this.store.s.cycle, sim = this.store.s.simulate;
    const body = { model: this.model.spec(), terrain: s.terrain,
                   guess: { convention: "drake", x: s.guess || sim.start.drake } };
    if (s.controller === "vhc") {
      body.controller = { kind: "vhc", constraint: this.designer.constraint(), kp: sim.controller.kp, kd: sim.controller.kd };
      if (sim.controller.u_max !== null) body.controller.u_max = sim.controller.u_max;
    }
    return body;
  }

  async run() {
    if (this.compassOnly.blocked) return;
    this.runButton.disabled = true;
    this.f.guess.setError(null);
    this.f.slope.setError(null);
    setStatus(this.status, "Searching…");
    this.downloads.hidden = true;
    this.root.dataset.state = "running";
    try {
      let out;
      if (api.has("/api/jobs/limit-cycle", "post")) {
        const { job, result } = await this.job.run("/api/jobs/limit-cycle", this.request());
        if (!result) {
          setStatus(this.status, `Search ${job.status}: ${job.message}`, job.status === "cancelled" ? "warn" : "error");
          this.root.dataset.state = job.status;
          return;
        }
        out = result;
      } else {
        out = await api.post("/api/limit-cycle", this.request());
      }
      this.show(out);
    } catch (err) {
      this.root.dataset.state = "error";
      if (err instanceof api.ApiError && err.status === 422) {
        showFieldErrors(err, { x: this.f.guess, guess: this.f.guess, angle: this.f.slope, terrain: this.f.slope }, this.status);
      } else {
        setStatus(this.status, err.message, "error");
      }
    } finally {
      this.runButton.disabled = this.compassOnly.blocked;
    }
  }

  show(c) {
    this.root.dataset.state = c.converged ? "converged" : "not-converged";
    if (!c.converged) return this._noCycle(c);
    setStatus(this.status, `${c.status}: ${c.message}`, c.stable ? "ok" : "warn");
    const item = (id, term, value, text) => [el("dt", { text: term }), el("dd", { id, "data-value": JSON.stringify(value) }, text)];
    const eig = c.eigenvalues.map(([re, im], i) => `λ${i + 1} = ${fmt(re, 6)} ${im < 0 ? "−" : "+"} ${fmt(Math.abs(im), 6)}i (|λ| = ${fmt(c.eigenvalue_moduli[i], 6)})`);
    this.readout.replaceChildren(...[
      item("cycle-drake", "fixed point [θ_st, θ_sw, θ̇_st, θ̇_sw]", c.drake_state, c.drake_state.map((v) => fmt(v, 8)).join(", ")),
      item("cycle-seed", "seed coordinates q, q̇", [c.q, c.dq], `q = (${c.q.map((v) => fmt(v, 7)).join(", ")}), q̇ = (${c.dq.map((v) => fmt(v, 7)).join(", ")})`),
      item("cycle-period", "period", c.period, c.period === null ? "—" : `${fmt(c.period, 8)} s`),
      item("cycle-step", "step length", c.step_length, c.step_length === null ? "—" : `${fmt(c.step_length, 8)} m`),
      item("cycle-eig", "eigenvalues", c.eigenvalues, el("ul", {}, eig.map((t) => el("li", { text: t })))),
      item("cycle-stable", "stable", c.stable, c.stable ? "yes: every |λ| < 1" : "no"),
      item("cycle-iterations", "Newton iterations, residual", c.iterations, `${c.iterations}, ${fmt(c.residual, 3)}`),
    ].flat());
    unitCircle(this.circle, c.eigenvalues);
    this.downloads.replaceChildren(
      el("button", { type: "button", id: "cycle-simulate", text: "Simulate from this cycle",
                     onclick: () => this.simulateFrom(c) }),
      el("a", { class: "button secondary", href: api.resultUrl(c.result_id, "json"), download: "", text: "Result (JSON)" }),
      el("a", { class: "button secondary", href: api.resultUrl(c.result_id, "csv"), download: "", text: "Eigenvalues (CSV)" }));
    this.downloads.hidden = false;
  }

  /** Walk from the fixed point on its own ground with its controller, in Simulate. */
  simulateFrom(c) {
    const ground = c.terrain.kind === "slope"
      ? { generator: "slope", angle: c.terrain.angle, ground_height: c.terrain.ground_height ?? 0 }
      : { generator: "flat", ground_height: c.terrain.ground_height ?? 0 };
    const controller = this.store.s.cycle.controller;
    this.store.update((s) => {
      s.simulate.terrain = ground;
      s.simulate.controller = { ...s.simulate.controller, kind: controller };
      s.simulate.start = { ...s.simulate.start, drake: [...c.drake_state] };
    });
    this.simulate.load();
    document.querySelector("#tab-simulate").click();
    this.simulate.run();
  }

  /** No fixed point: say so and why, and show nothing that looks like one. */
  _noCycle(c) {
    setStatus(this.status, `No limit cycle found from this guess: ${c.message} (status ${c.status}). `
      + "Try another guess (e.g. the last simulation's final state), slope or controller.", "error");
    this.readout.replaceChildren(el("dt", { text: "No fixed point" }),
      el("dd", { id: "cycle-none", "data-value": c.status, text: `Newton stopped after ${c.iterations} iterations with `
        + `residual ${fmt(c.residual, 3)}: ${c.message}` }));
    this.circle.replaceChildren();
    this.downloads.replaceChildren();
    this.downloads.hidden = true;
  }
}
