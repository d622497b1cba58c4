// Find a gait: the gait optimiser as a job (POST /api/gaits/optimize, progress in SLSQP
// iterations, cancel) for the walker picked in walker.js, at a target speed. Shows the
// optimum's cost, speed, step, period, fixed point and the binding constraints, or plainly
// that there is none and why. "Simulate this gait" hands an optimum to the Simulate view
// (a `simulate` event with the result: its constraint held by the HZD controller).

import * as api from "./api.js";
import { el, field, fmt, setStatus, showFieldErrors } from "./dom.js";
import { JobProgress } from "./jobs.js";
import { isCompass } from "./state.js";

export class OptimizePanel extends EventTarget {
  constructor(root, walkers) {
    super();
    Object.assign(this, { root, walkers });
    this.result = null;
  }

  init() {
    const f = (this.f = {
      speed: field({ id: "opt-speed", name: "speed", label: "Target speed", unit: "m/s", value: 0.75, min: 0, max: 5,
                     hint: "average speed, (0, 5]" }),
      torque_limit: field({ id: "opt-torque", name: "torque_limit", label: "Torque limit", unit: "N·m", value: 150,
                            min: 0, optional: true, hint: "every motor; empty: the walker's own" }),
      mu: field({ id: "opt-mu", name: "mu", label: "Friction μ", value: 0.6, min: 0, max: 10, hint: "[0, 10]" }),
      min_clearance: field({ id: "opt-clearance", name: "min_clearance", label: "Mid-step clearance", unit: "m",
                             value: 0.1, min: 0, max: 1, optional: true, hint: "empty: straight legs" }),
      cost: field({ id: "opt-cost", name: "cost", label: "Cost", value: "torque²",
                    options: [["torque²", "∫Σu² dt / L"], ["cost_of_transport", "cost of transport"]] }),
    });
    // The search's own settings, with the API's defaults and bounds (OptimizeRequest).
    const props = api.loadedSchemas().OptimizeRequest?.properties || {};
    const search = (name, id, label, hint) => {
      const p = props[name] || {};
      return field({ id, name, label, value: p.default ?? "", min: p.minimum, max: p.maximum, step: 1,
                     hint: `${hint}; [${p.minimum ?? "…"}, ${p.maximum ?? "…"}]` });
    };
    this.s = {
      degree: search("degree", "opt-degree", "Bézier degree", "of every output"),
      num: search("num", "opt-num", "Phase samples", "where the limits are checked"),
      max_iter: search("max_iter", "opt-max-iter", "Iterations", "SLSQP, per stage"),
    };
    this.runButton = el("button", { type: "button", id: "opt-run", text: "Find a gait", onclick: () => this.run() });
    this.job = new JobProgress("gait optimisation");
    this.job.root.id = "opt-job";
    this.status = el("p", { class: "status", id: "opt-status", role: "status", "aria-live": "polite", hidden: true });
    this.readout = el("dl", { class: "readout", id: "opt-result" });
    this.downloads = el("div", { class: "actions", id: "opt-downloads", hidden: true });
    this.simulateButton = el("button", { type: "button", id: "opt-simulate", text: "Simulate this gait", hidden: true,
                                         title: "Hold this gait with the HZD controller, start on it and walk it in Simulate",
                                         onclick: () => this.dispatchEvent(new CustomEvent("simulate", { detail: this.result })) });
    this.root.append(el("h2", { text: "Find a gait" }),
      el("div", { class: "card" }, el("div", { class: "field-grid" }, Object.values(f).map((x) => x.root)),
        el("details", { class: "limits", id: "opt-search" }, el("summary", { text: "Search settings" }),
          el("div", { class: "field-grid" }, Object.values(this.s).map((x) => x.root))),
        el("div", { class: "actions" }, this.runButton), this.job.root, this.status, this.readout,
        el("div", { class: "actions" }, this.simulateButton), this.downloads));
    if (!api.has("/api/gaits/optimize", "post")) {
      this.runButton.disabled = true;
      setStatus(this.status, api.notAvailable("Gait optimisation", "/api/gaits/optimize"), "warn");
    }
  }

  request() {
    const v = (k) => this.f[k].value();
    const body = { model: this.walkers.spec(), speed: v("speed"), cost: v("cost"),
                   limits: { mu: v("mu"), torque_limit: v("torque_limit"), min_clearance: v("min_clearance") } };
    // Only what was changed from the API's default is sent (a default request stays as it was).
    const props = api.loadedSchemas().OptimizeRequest?.properties || {};
    for (const [k, x] of Object.entries(this.s)) {
      if (x.value() !== props[k]?.default) body[k] = x.value();
    }
    return body;
  }

  async run() {
    this.runButton.disabled = true;
    this.root.dataset.state = "running";
    this.readout.replaceChildren();
    this.downloads.hidden = true;
    this.simulateButton.hidden = true;
    setStatus(this.status, "");
    try {
      const { job, result } = await this.job.run("/api/gaits/optimize", this.request());
      if (!result) {
        setStatus(this.status, `No result: ${job.message}`, job.status === "cancelled" ? "warn" : "error");
        this.root.dataset.state = job.status;
        return;
      }
      this.result = result;
      this._show(result);
      this.root.dataset.state = result.status;
      this.dispatchEvent(new CustomEvent("result", { detail: result }));
    } catch (err) {
      if (err instanceof api.ApiError && err.status === 422) showFieldErrors(err, { ...this.f, ...this.s }, this.status);
      else setStatus(this.status, err.message, "error");
      this.root.dataset.state = "error";
    } finally {
      this.runButton.disabled = false;
    }
  }

  _show(r) {
    const ok = r.status === "optimal";
    setStatus(this.status, ok ? `Found a gait for ${r.walker}: ${r.reason}.` : `No gait (${r.status}): ${r.reason}`,
              ok ? "ok" : "warn");
    const rows = [
      ["status", r.status],
      ["cost", `${fmt(r.cost)} ${r.cost_unit}`],
      ["speed", `${fmt(r.speed)} m/s`],
      ["step length", `${fmt(r.step_length)} m`],
      ["step time", `${fmt(r.period)} s`],
      ["Z* = θ̇⁺²", `${fmt(r.z_star)} rad²/s²`],
      ["δ²Γ", fmt(r.multiplier)],
      ["binding", r.binding.length ? r.binding.join(", ") : "none"],
      ["iterations", `${r.iterations} (${r.evaluations} evaluations)`],
    ];
    if (!ok) rows.push(["unmet", Object.keys(r.violations).join(", ") || "—"]);
    this.readout.replaceChildren(...rows.flatMap(([k, v]) => [el("dt", { text: k }), el("dd", { text: v, "data-key": k })]));
    this.downloads.replaceChildren(
      ...(ok && r.constraint ? [el("button", { type: "button", class: "secondary", id: "opt-load", text: "Edit in Design",
        onclick: () => this.dispatchEvent(new CustomEvent("load", { detail: r })) })] : []),
      el("a", { class: "button secondary", href: api.resultUrl(r.result_id, "json"), download: "", text: "Result (JSON)" }),
      el("a", { class: "button secondary", href: api.resultUrl(r.result_id, "csv"), download: "", text: "Coefficients (CSV)" }));
    this.downloads.hidden = false;
    // The HZD controller walks any walker but the compass, whose gaits the VHC controller
    // of the Design view holds.
    const model = r.request?.model;
    this.simulateButton.hidden = !(ok && r.constraint && api.schemaKinds("Controller").includes("hzd")
                                   && model !== undefined && !isCompass(model));
  }
}
