// The scenario: everything needed to reproduce what the page shows (model, walker, gait, terrain,
// simulation, planner and analysis settings). It lives in the URL hash as base64url-encoded JSON, so
// a link or a reload reproduces it. Exported as a file it is the walk's request: the body of
// POST /api/simulate tagged `"kind": "simulate"` (the same file the command line runs), and such
// a file imports back into the page.

export const FORMAT = "gait-explorer/scenario";
export const VERSION = 1;
/** The passive Goswami walker's fixed point on the 0.0525 rad slope (Drake's convention). */
const PASSIVE = [-0.21877462, 0.32377462, 1.09286681, 0.37613459];

/**
 * Terrains of each kind the default walker walks (the "flat" HZD gait under the VHC
 * controller, 12 steps): what a kind starts from when the user switches to it. Harder
 * terrain is a matter of raising the heights.
 */
export const GENTLE_TERRAINS = {
  flat: { generator: "flat", ground_height: 0.0 },
  slope: { generator: "slope", angle: 0.0525, ground_height: 0.0 },
  random_blocks: { generator: "random_blocks", seed: 1, length: 6, block_length: [0.4, 1.0],
                   height_change: [-0.01, 0.01], run_up: 1.0 },
  stairs: { generator: "stairs", step_length: 0.5, step_height: 0.01, steps: 10, up: false, run_up: 1.0 },
  random_stones: { generator: "random_stones", seed: 0, length: 6, stone_length: [0.4, 0.8], gap: [0.02, 0.06],
                   height_change: [-0.005, 0.005], run_up: 1.0, pit_depth: 1.0 },
};

/**
 * The Simulate view's settings for a walker other than the compass (the Walkers tab's pick,
 * `s.walker`): the controller (passive, joint PD on the motors, or HZD holding `gait`, the
 * virtual constraint "find a gait" returns) and the start: on the gait (`start: "gait"`, at
 * its fixed point unless `z0`) or the state `q`, `dq` in the walker's own coordinates.
 * `q`/`dq` are null until a walker is picked (then its drawn posture, at rest); the PD's
 * `target` null holds the start's joint angles. Gains default to the API's.
 */
export function defaultGeneral() {
  return {
    controller: "joint_pd",
    pd: { target: null, kp: 50, kd: 5, u_max: null },
    hzd: { kp: 400, kd: 40, u_max: null },
    gait: null,
    gaitSource: null,
    start: "state",
    z0: null,
    q: null,
    dq: null,
  };
}

/** The scenario a first visit starts from (the model comes from GET /api/presets). */
export function defaultScenario() {
  return {
    format: FORMAT,
    version: VERSION,
    tab: "design",
    model: { preset: "goswami", parameters: null },
    walker: null,
    gait: { source: "flat", constraint: null },
    // The Design view's outputs for the page's walker (an 'outputs' spec: H0, c, θ⁺, θ⁻,
    // degree, one Bézier row per motor); null: it designs the compass gait's `gait`.
    outputs: null,
    design: { slope: 0, u_max: null, mu: null, min_normal_force: 0 },
    simulate: {
      terrain: structuredClone(GENTLE_TERRAINS.random_blocks),
      controller: { kind: "vhc", kp: 2500, kd: 100, u_max: null },
      start: { z0: null, drake: [...PASSIVE] },
      steps: 12,
      job: false,
      general: defaultGeneral(),
    },
    cycle: { terrain: { kind: "slope", angle: 0.0525 }, controller: "passive" },
    plan: {
      terrain: { generator: "random_blocks", seed: 3, length: 5, block_length: [0.6, 1.2],
                 height_change: [-0.025, 0.025], run_up: 1.0, height_step: 0.025 },
      library: null,
      planners: ["greedy", "best_first_energy"],
      cost: "steps",
      goal_x: 4.0,
      z0: null,
      horizon: 3,
      exec_planner: "best_first_viability",
    },
    analysis: {
      kind: "basin",
      view: { basin: "outcome", bifurcation: "period" },
      basin: { slope: 0.0525, guess: [...PASSIVE], "dq1.start": -0.6, "dq1.stop": 0.6, "dq1.num": 21,
               "dq2.start": -2.0, "dq2.stop": 2.0, "dq2.num": 21, steps: 20, tol: 1e-3 },
      bifurcation: { "slopes.start": 0.06, "slopes.stop": 0.08, "slopes.num": 21, transient: 100, record: 16,
                     tol: 1e-4, start: [...PASSIVE], settle: true },
      shape: { "offset1.start": -0.9, "offset1.stop": 0.3, "offset1.num": 25, "offset2.start": -0.9,
               "offset2.stop": 0.3, "offset2.num": 25, step_length: 0.3, height_change: 0.0, slope_end: -1.5,
               u_max: null, mu: null },
    },
  };
}

/**
 * Fill what an older or hand-written scenario leaves out, and nothing else: a missing
 * section (e.g. `analysis`) or a missing setting of a section (e.g. `simulate.steps`) comes
 * from the defaults, but every setting present is kept exactly as saved. A terrain, a
 * controller or a start is one value: a saved slope never picks up the default blocks'
 * fields, which the server would reject.
 */
function fillMissing(base, saved) {
  const out = { ...base };
  for (const [section, value] of Object.entries(saved)) {
    const def = base[section];
    const isObject = (v) => v !== null && typeof v === "object" && !Array.isArray(v);
    out[section] = isObject(def) && isObject(value) ? { ...def, ...value } : value;
  }
  return out;
}

/** The tag of an exported scenario: the request it is the body of. */
export const REQUEST_KIND = "simulate";

/**
 * The body of POST /api/simulate for the scenario's Simulate view: model, terrain, steps and,
 * for the VHC controller, the designer's constraint started on itself (`start.on_constraint`,
 * at its periodic speed Z* unless `z0` is set); for the passive walker, Drake's state.
 */
export function simulateRequest(s) {
  if (s.walker !== null && s.walker !== undefined) return generalRequest(s);
  const sim = s.simulate;
  const body = { model: s.model.parameters ?? s.model.preset, terrain: sim.terrain, steps: sim.steps };
  if (sim.controller.kind === "vhc") {
    body.controller = { kind: "vhc", constraint: s.gait.constraint, kp: sim.controller.kp, kd: sim.controller.kd };
    if (sim.controller.u_max !== null) body.controller.u_max = sim.controller.u_max;
    body.start = { on_constraint: true };
    if (sim.start.z0 !== null) body.start.z0 = sim.start.z0;
  } else {
    body.controller = { kind: "passive" };
    body.state = { convention: "drake", x: sim.start.drake };
  }
  return body;
}

/** The body of POST /api/simulate for a walker other than the compass (`s.walker`). */
function generalRequest(s) {
  const sim = s.simulate, g = sim.general;
  const body = { model: s.walker, terrain: sim.terrain, steps: sim.steps };
  if (g.controller === "hzd") {
    body.controller = { kind: "hzd", constraint: g.gait, kp: g.hzd.kp, kd: g.hzd.kd };
    if (g.hzd.u_max !== null) body.controller.u_max = g.hzd.u_max;
  } else if (g.controller === "joint_pd") {
    body.controller = { kind: "joint_pd", kp: g.pd.kp, kd: g.pd.kd };
    if (g.pd.target !== null) body.controller.target = g.pd.target;
    if (g.pd.u_max !== null) body.controller.u_max = g.pd.u_max;
  } else {
    body.controller = { kind: "passive" };
  }
  if (g.controller === "hzd" && g.start === "gait") {
    body.start = { on_constraint: true };
    if (g.z0 !== null) body.start.z0 = g.z0;
  } else {
    body.state = { convention: "seed", q: g.q, dq: g.dq };
  }
  return body;
}

/** The scenario file the page exports: the simulate request, tagged with its kind. */
export function exportScenario(s) {
  return { kind: REQUEST_KIND, ...simulateRequest(s) };
}

/** Request fields the page sets; a file with others (t_max, rule, …) is run from the command line. */
const PAGE_FIELDS = new Set(["kind", "model", "terrain", "steps", "controller", "start", "state"]);

/**
 * A page scenario from an exported request (`kind: "simulate"`): its walk in the Simulate view,
 * the rest from the defaults. What the page cannot hold is an error naming the field, so an
 * imported file never posts a different request than it holds.
 */
export function scenarioFromRequest(data) {
  const extra = Object.keys(data).find((k) => !PAGE_FIELDS.has(k));
  if (extra !== undefined) {
    throw new Error(`${extra}: the page does not set this field; run this scenario with the command line`);
  }
  const s = defaultScenario();
  s.tab = "simulate";
  const model = data.model ?? "goswami";
  if (data.terrain !== undefined) s.simulate.terrain = data.terrain;
  if (data.steps !== undefined) s.simulate.steps = data.steps;
  if (!isCompass(model)) {
    s.walker = model;
    s.simulate.general = generalFromRequest(data);
    // The gait held is what the Design view designs, as the compass gait's constraint is.
    const { kind: _, ...gait } = s.simulate.general.gait ?? {};
    if (s.simulate.general.gait) s.outputs = { kind: "outputs", ...gait };
    return s;
  }
  if (typeof model === "string") s.model = { preset: model, parameters: null };
  else {
    const { kind: _, ...parameters } = model; // the side panel holds the numbers, not the tag
    s.model = { preset: null, parameters };
  }
  const c = data.controller ?? { kind: "passive" };
  if (c.kind === "vhc") {
    if (!c.constraint || c.constraints !== undefined || c.cycle !== undefined) {
      throw new Error("controller.constraints: the page holds one constraint for every step (controller.constraint)");
    }
    if (!data.start || data.state !== undefined) {
      throw new Error("start: the page starts a vhc walk on its constraint (start.on_constraint)");
    }
    // The API's defaults for gains a hand-written file leaves out.
    s.simulate.controller = { kind: "vhc", kp: c.kp ?? 400, kd: c.kd ?? 40, u_max: c.u_max ?? null };
    s.gait = c.constraint.kind === "gait"
      ? { source: c.constraint.name, constraint: null } : { source: "custom", constraint: c.constraint };
    s.simulate.start = { ...s.simulate.start, z0: data.start.z0 ?? null };
  } else if (c.kind === "passive") {
    if (!data.state || data.state.convention !== "drake" || data.start !== undefined) {
      throw new Error("state: the page starts a passive compass walk from Drake's state (convention \"drake\", x)");
    }
    s.simulate.controller = { ...s.simulate.controller, kind: "passive" };
    s.simulate.start = { ...s.simulate.start, drake: [...data.state.x] };
  } else {
    throw new Error(`controller.kind: a compass walker's must be "passive" or "vhc", got ${JSON.stringify(c.kind)}`);
  }
  return s;
}

/** The Simulate settings of a general walker's request; what the page cannot hold names its field. */
function generalFromRequest(data) {
  const g = defaultGeneral();
  const c = data.controller ?? { kind: "passive" };
  const numbers = (v) => Array.isArray(v) && v.every((x) => typeof x === "number");
  if (!["passive", "joint_pd", "hzd"].includes(c.kind)) {
    throw new Error(`controller.kind: the page runs "passive", "joint_pd" or "hzd" for this walker, got ${JSON.stringify(c.kind)}`);
  }
  g.controller = c.kind;
  if (c.kind === "joint_pd") {
    if ((c.target !== undefined && c.target !== null && !numbers(c.target)) || ["kp", "kd", "u_max"].some((k) => c[k] !== undefined && c[k] !== null && typeof c[k] !== "number")) {
      throw new Error("controller.target: the page holds one target per motor and one kp, kd and u_max for all of them");
    }
    g.pd = { target: numbers(c.target) ? [...c.target] : null, kp: c.kp ?? g.pd.kp, kd: c.kd ?? g.pd.kd, u_max: c.u_max ?? null };
  } else if (c.kind === "hzd") {
    if (!c.constraint || typeof c.constraint !== "object") throw new Error("controller.constraint: an hzd walk needs its gait's constraint");
    g.gait = c.constraint;
    g.gaitSource = "the scenario's";
    g.hzd = { kp: c.kp ?? g.hzd.kp, kd: c.kd ?? g.hzd.kd, u_max: c.u_max ?? null };
  }
  if (data.start !== undefined) {
    if (c.kind !== "hzd" || data.state !== undefined) throw new Error("start: the page starts only an hzd walk on its gait");
    g.start = "gait";
    g.z0 = data.start.z0 ?? null;
  } else {
    const st = data.state;
    if (!st || st.convention !== "seed" || !numbers(st.q) || !numbers(st.dq)) {
      throw new Error("state: the page starts this walker from its own coordinates (convention \"seed\", q, dq)");
    }
    g.start = "state";
    g.q = [...st.q];
    g.dq = [...st.dq];
  }
  return g;
}

/**
 * The compass presets' names (GET /api/presets): a `model` naming one, or compass parameters,
 * is the compass walker of the side panel; any other walker is the Walkers tab's.
 */
let compassPresets = new Set(["seed", "goswami", "heavy_hip"]);

export function setCompassPresets(names) {
  compassPresets = new Set(names);
}

/** Is a request's `model` the compass walker (a compass preset's name or compass parameters)? */
export function isCompass(model) {
  if (typeof model === "string") return compassPresets.has(model);
  return Boolean(model) && typeof model === "object" && (model.kind === undefined || model.kind === "compass");
}

/**
 * A scenario read from JSON: an exported request (`kind: "simulate"`), or the page's own format
 * (a link's, or a file saved before exports were requests) checked for its format, where only
 * missing parts come from defaults.
 */
export function parseScenario(data) {
  if (!data || typeof data !== "object") throw new Error("a scenario must be a JSON object");
  if (data.kind === REQUEST_KIND) return scenarioFromRequest(data);
  if (data.kind !== undefined) {
    throw new Error(`kind: the page imports "${REQUEST_KIND}" scenarios, got ${JSON.stringify(data.kind)}`);
  }
  if (data.format !== FORMAT) {
    throw new Error(`not a gait-explorer scenario (format must be "${FORMAT}")`);
  }
  if (data.version !== VERSION) {
    throw new Error(`scenario version ${data.version} is not supported (expected ${VERSION})`);
  }
  return fillMissing(defaultScenario(), data);
}

function toBase64Url(text) {
  const bytes = new TextEncoder().encode(text);
  let bin = "";
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

function fromBase64Url(text) {
  const bin = atob(text.replace(/-/g, "+").replace(/_/g, "/"));
  return new TextDecoder().decode(Uint8Array.from(bin, (c) => c.charCodeAt(0)));
}

export function encodeHash(scenario) {
  return "#s=" + toBase64Url(JSON.stringify(scenario));
}

/** Thrown when a link's `#s=` part cannot be read. */
export class ScenarioLinkError extends Error {}

/**
 * The scenario in `location.hash`: null when the hash holds none; throws
 * ScenarioLinkError (with the reason) when it holds one that cannot be read.
 */
export function decodeHash(hash) {
  if (!hash || !hash.startsWith("#s=")) return null;
  const raw = hash.slice(3);
  if (!/^[A-Za-z0-9_-]+$/.test(raw)) {
    throw new ScenarioLinkError("the link's scenario part (#s=…) holds characters a scenario never has");
  }
  let data;
  try {
    data = JSON.parse(fromBase64Url(raw));
  } catch {
    throw new ScenarioLinkError("the link's scenario part (#s=…) is not readable (cut short or altered?)");
  }
  try {
    return parseScenario(data);
  } catch (err) {
    throw new ScenarioLinkError(err.message);
  }
}

/** A tiny store: panels read `store.s`, change it with `update`, and hear `changed`. */
export class Store extends EventTarget {
  constructor(scenario) {
    super();
    this.s = scenario;
    this._timer = null;
  }

  /** Change the scenario with `fn(s)`; the URL follows shortly (coalesced). */
  update(fn, { source = null } = {}) {
    fn(this.s);
    this.dispatchEvent(new CustomEvent("changed", { detail: { source } }));
    clearTimeout(this._timer);
    this._timer = setTimeout(() => this.writeUrl(), 100);
  }

  replace(scenario) {
    this.s = scenario;
    this.writeUrl();
    this.dispatchEvent(new CustomEvent("replaced"));
  }

  writeUrl() {
    clearTimeout(this._timer);
    const hash = encodeHash(this.s);
    if (location.hash !== hash) history.replaceState(null, "", location.pathname + location.search + hash);
  }
}
