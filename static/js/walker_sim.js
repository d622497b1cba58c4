// The Simulate view's start and controller for a walker other than the compass (the Walkers
// tab's pick): passive, joint PD on every motor, or HZD holding a gait (the one "find a gait"
// found, or a constraint pasted or loaded as JSON); the start on the gait, or a state in the
// walker's own coordinates, one field per joint with its unit. The settings live in the
// scenario (`simulate.general`, see state.js); the request is state.js's `simulateRequest`.

import { el, field, fmt, setStatus } from "./dom.js";

/** The joints' names, one per coordinate, from a WalkerDescription. */
export function jointNames(d) {
  return d.joints.map((j) => j.name);
}

/** A constraint as "find a gait" returns it: H0, c, θ⁺, θ⁻, degree, coefficients. */
export function checkGait(g, d) {
  const keys = ["H0", "c", "theta_plus", "theta_minus", "degree", "coefficients"];
  if (!g || typeof g !== "object") throw new Error("a gait is a JSON object (a find-a-gait result's constraint)");
  const missing = keys.filter((k) => g[k] === undefined);
  if (missing.length) throw new Error(`the gait has no ${missing.join(", ")} (a find-a-gait result's constraint)`);
  if (d && Array.isArray(g.c) && g.c.length !== d.n) {
    throw new Error(`the gait's phase row c has ${g.c.length} numbers, this walker ${d.n} coordinates`);
  }
  if (d && Array.isArray(g.H0) && g.H0.length !== d.actuated.length) {
    throw new Error(`the gait has ${g.H0.length} outputs, this walker ${d.actuated.length} motors`);
  }
  return g;
}

export class GeneralSettings extends EventTarget {
  constructor(store) {
    super();
    this.store = store;
    this.description = null;
    const change = () => this.read();
    this.f = {
      controller: field({ id: "sim-g-controller", label: "Controller", value: "joint_pd",
                          options: [["passive", "passive (no torque)"], ["joint_pd", "joint PD on every motor"],
                                    ["hzd", "HZD: hold the gait"]], onChange: change }),
      pd_kp: field({ id: "sim-pd-kp", name: "kp", label: "k_p", unit: "N·m/rad", value: 50, min: 0, onChange: change }),
      pd_kd: field({ id: "sim-pd-kd", name: "kd", label: "k_d", unit: "N·m·s/rad", value: 5, min: 0, onChange: change }),
      pd_u_max: field({ id: "sim-pd-umax", name: "u_max", label: "Torque limit", unit: "N·m", value: "", optional: true,
                        hint: "every motor; empty: none", onChange: change }),
      hzd_kp: field({ id: "sim-hzd-kp", name: "kp", label: "k_p", unit: "1/s²", value: 400, min: 0,
                      hint: "ÿ = −k_p y − k_d ẏ", onChange: change }),
      hzd_kd: field({ id: "sim-hzd-kd", name: "kd", label: "k_d", unit: "1/s", value: 40, min: 0, onChange: change }),
      hzd_u_max: field({ id: "sim-hzd-umax", name: "u_max", label: "Torque limit", unit: "N·m", value: "", optional: true,
                         hint: "every motor; empty: the walker's own limits", onChange: change }),
      start: field({ id: "sim-g-start", label: "Start", value: "state",
                     options: [["gait", "on the gait"], ["state", "from the state below"]], onChange: change }),
      z0: field({ id: "sim-g-z0", name: "z0", label: "Entry speed θ̇0²", unit: "rad²/s²", value: "", optional: true,
                 hint: "on the gait at θ⁺; empty: its fixed point Z*", onChange: change }),
    };
    this.q = [];
    this.dq = [];
    this.target = [];
    this.pdFields = el("div", { class: "field-grid" }, this.f.pd_kp.root, this.f.pd_kd.root, this.f.pd_u_max.root);
    this.targetGrid = el("div", { class: "field-grid", id: "sim-targets" });
    this.pdBox = el("div", {}, this.pdFields,
      el("h4", { text: "Targets, one per motor (all empty: hold the start's joint angles)" }), this.targetGrid);
    this.gaitText = el("p", { class: "hint", id: "sim-gait" });
    this.gaitStatus = el("p", { class: "status", id: "sim-gait-status", role: "status", hidden: true });
    this.paste = el("textarea", { id: "sim-gait-json", rows: 4, class: "mono", "aria-label": "gait constraint (JSON)",
                                  placeholder: "{\"H0\": …, \"c\": …, \"theta_plus\": …, \"theta_minus\": …, \"degree\": …, \"coefficients\": …}" });
    this.file = el("input", { type: "file", id: "sim-gait-file", accept: "application/json,.json", class: "visually-hidden" });
    this.file.addEventListener("change", () => this._loadFile());
    this.hzdBox = el("div", {},
      el("div", { class: "field-grid" }, this.f.hzd_kp.root, this.f.hzd_kd.root, this.f.hzd_u_max.root, this.f.start.root,
         this.f.z0.root),
      this.gaitText,
      el("details", { class: "limits" }, el("summary", { text: "Paste or load a gait" }), this.paste,
        el("div", { class: "actions" },
          el("button", { type: "button", class: "secondary", id: "sim-gait-use", text: "Use the pasted gait",
                         onclick: () => this._usePasted() }),
          el("label", { class: "button secondary", for: "sim-gait-file", text: "Load a gait or a find-a-gait result…" }),
          this.file)),
      this.gaitStatus);
    this.stateGrid = el("div", { class: "state-grid", id: "sim-state" });
    this.stateBox = el("div", {}, el("h4", { text: "Start state (just after a foot strike)" }), this.stateGrid);
    this.root = el("div", { id: "sim-general", hidden: true },
      el("div", { class: "field-grid" }, this.f.controller.root), this.pdBox, this.hzdBox, this.stateBox);
  }

  /** A walker was picked (its WalkerDescription): one field per coordinate and per motor. */
  setWalker(d) {
    const same = this.description && this.description.name === d.name && this.description.n === d.n
      && JSON.stringify(this.description.joints) === JSON.stringify(d.joints);
    const g = this.store.s.simulate.general;
    const m = d.actuated.length;
    const fits = (v, n) => Array.isArray(v) && v.length === n;
    const first = this.description === null; // a restored scenario's numbers stand as saved
    const gaitFits = g.gait === null || (g.gait.c?.length === d.n && g.gait.H0?.length === m);
    const targetFits = g.pd.target === null || fits(g.pd.target, m);
    if ((!same && !first) || !fits(g.q, d.n) || !fits(g.dq, d.n) || !targetFits || !gaitFits) {
      this.store.update((s) => {
        const gg = s.simulate.general;
        const fresh = !same && !first;
        if (!fits(gg.q, d.n) || fresh) gg.q = [...d.posture];
        if (!fits(gg.dq, d.n) || fresh) gg.dq = d.posture.map(() => 0);
        if (!targetFits || fresh) gg.pd.target = null;
        if (!gaitFits) {
          gg.gait = null;
          if (gg.controller === "hzd") gg.controller = "joint_pd";
          gg.start = "state";
        }
      }, { source: "simulate" });
    }
    this.description = d;
    const names = jointNames(d);
    this.q = names.map((name, i) => field({ id: `sim-q-${i}`, name: `q${i}`, label: `q${i + 1} ${name}`, unit: "rad",
                                            hint: i === 0 ? "the stance link, absolute" : "relative to its parent",
                                            onChange: () => this.read() }));
    this.dq = names.map((name, i) => field({ id: `sim-dq-${i}`, name: `dq${i}`, label: `q̇${i + 1} ${name}`, unit: "rad/s",
                                             onChange: () => this.read() }));
    this.target = d.actuated.map((name, j) => field({ id: `sim-target-${j}`, name: `target${j}`, label: `${name} target`,
                                                      unit: "rad", optional: true, onChange: () => this.read() }));
    this.stateGrid.replaceChildren(el("span", { class: "hint", text: "angle" }), el("span", { class: "hint", text: "rate" }),
      ...this.q.flatMap((f, i) => [f.root, this.dq[i].root]));
    this.targetGrid.replaceChildren(...this.target.map((f) => f.root));
    this.load();
  }

  /** The scenario's settings into the fields. */
  load() {
    const g = this.store.s.simulate.general, f = this.f;
    f.controller.input.value = g.controller;
    f.pd_kp.input.value = g.pd.kp;
    f.pd_kd.input.value = g.pd.kd;
    f.pd_u_max.input.value = g.pd.u_max ?? "";
    f.hzd_kp.input.value = g.hzd.kp;
    f.hzd_kd.input.value = g.hzd.kd;
    f.hzd_u_max.input.value = g.hzd.u_max ?? "";
    f.start.input.value = g.start;
    f.z0.input.value = g.z0 ?? "";
    this.q.forEach((x, i) => { x.input.value = g.q?.[i] ?? ""; });
    this.dq.forEach((x, i) => { x.input.value = g.dq?.[i] ?? ""; });
    this.target.forEach((x, j) => { x.input.value = g.pd.target?.[j] ?? ""; });
    this._toggle();
    this._describeGait();
  }

  _toggle() {
    const kind = this.f.controller.input.value;
    const hasGait = this.store.s.simulate.general.gait !== null;
    this.f.controller.input.querySelector('option[value="hzd"]').textContent =
      hasGait ? "HZD: hold the gait" : "HZD: hold a gait (none yet: find or load one)";
    this.pdBox.hidden = kind !== "joint_pd";
    this.hzdBox.hidden = kind !== "hzd";
    const onGait = kind === "hzd" && this.f.start.input.value === "gait";
    this.f.z0.root.hidden = !onGait;
    this.stateBox.hidden = onGait;
    this.root.dataset.controller = kind;
  }

  /** The fields into the scenario. */
  read() {
    const f = this.f;
    this._toggle();
    this.store.update((s) => {
      const g = s.simulate.general;
      g.controller = f.controller.input.value;
      const target = this.target.map((x) => x.value());
      g.pd = { target: target.every((v) => v === null) ? null : target.map((v) => v ?? NaN), kp: f.pd_kp.value(), kd: f.pd_kd.value(), u_max: f.pd_u_max.value() };
      g.hzd = { kp: f.hzd_kp.value(), kd: f.hzd_kd.value(), u_max: f.hzd_u_max.value() };
      g.start = f.start.input.value;
      g.z0 = f.z0.value();
      g.q = this.q.map((x) => x.value());
      g.dq = this.dq.map((x) => x.value());
    }, { source: "simulate" });
  }

  /**
   * Hold `gait` (a constraint as "find a gait" returns it) with the HZD controller, started
   * on it: what "Simulate this gait" and a loaded gait do. `source` names it on the page.
   */
  useGait(gait, source) {
    checkGait(gait, this.description);
    this.store.update((s) => {
      const g = s.simulate.general;
      g.gait = gait;
      g.gaitSource = source;
      g.controller = "hzd";
      g.start = "gait";
      g.z0 = null;
    }, { source: "simulate" });
    this.load();
  }

  _describeGait() {
    const g = this.store.s.simulate.general;
    const gait = g.gait;
    this.gaitText.textContent = gait
      ? `Gait: ${g.gaitSource || "loaded"}; ${gait.H0.length} outputs, Bézier degree ${gait.degree}, phase θ from `
        + `${fmt(gait.theta_plus, 4)} to ${fmt(gait.theta_minus, 4)} rad.`
      : "No gait yet: find one in the Walkers tab (\"Find a gait\", then \"Simulate this gait\"), or paste or load one.";
    this.gaitText.dataset.gait = gait ? "yes" : "no";
  }

  _usePasted() {
    try {
      this._take(JSON.parse(this.paste.value), "pasted");
    } catch (err) {
      setStatus(this.gaitStatus, `Cannot use the pasted gait: ${err.message}`, "error");
    }
  }

  async _loadFile() {
    const file = this.file.files[0];
    this.file.value = "";
    if (!file) return;
    try {
      this._take(JSON.parse(await file.text()), file.name);
    } catch (err) {
      setStatus(this.gaitStatus, `Cannot load ${file.name}: ${err.message}`, "error");
    }
  }

  /** A constraint, or a whole find-a-gait result (its `constraint`). */
  _take(data, source) {
    const gait = data && data.kind === "gait_optimize" ? data.constraint : data;
    this.useGait(gait, source);
    setStatus(this.gaitStatus, `Holding the ${source} gait.`, "ok");
  }

  /** The fields a 422's location names: [field, …] for `loc` (without "body"). */
  fieldsAt(loc) {
    const f = this.f, kind = this.f.controller.input.value;
    const i = loc.findIndex((p) => typeof p === "number" || /^\d+$/.test(p));
    const index = i >= 0 ? Number(loc[i]) : null;
    const pick = (list) => (index !== null && list[index] ? [list[index]] : list.slice(0, 1));
    if (loc[0] === "state") return loc.includes("dq") ? pick(this.dq) : pick(this.q);
    if (loc[0] === "start") return [f.z0];
    if (loc[0] === "controller") {
      // A union's tag ("hzd", …) may stand between the controller and its field.
      const name = loc.slice(1).find((p) => !["passive", "joint_pd", "hzd", "vhc"].includes(p));
      if (name === "target") return pick(this.target);
      if (name === "constraint") return [];
      const prefix = kind === "hzd" ? "hzd" : "pd";
      if (f[`${prefix}_${name}`]) return [f[`${prefix}_${name}`]];
      return [];
    }
    return [];
  }

  clearErrors() {
    for (const x of [...Object.values(this.f), ...this.q, ...this.dq, ...this.target]) x.setError(null);
    setStatus(this.gaitStatus, "");
  }
}
