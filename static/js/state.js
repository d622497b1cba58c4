// The scenario: everything needed to reproduce what the page shows (model, gait, terrain,
// simulation, planner and analysis settings). It lives in the URL hash as base64url-encoded JSON, so
// a link or a reload reproduces it, and it can be exported and imported as a JSON file.

export const FORMAT = "gait-explorer/scenario";
export const VERSION = 1;
/** The passive Goswami walker's fixed point on the 0.0525 rad slope (Drake's convention). */
const PASSIVE = [-0.21877462, 0.32377462, 1.09286681, 0.37613459];

/** The scenario a first visit starts from (the model comes from GET /api/presets). */
export function defaultScenario() {
  return {
    format: FORMAT,
    version: VERSION,
    tab: "design",
    model: { preset: "goswami", parameters: null },
    gait: { source: "flat", constraint: null },
    design: { slope: 0, u_max: null, mu: null, min_normal_force: 0 },
    simulate: {
      terrain: { generator: "random_blocks", seed: 7, length: 6, block_length: [0.4, 1.0],
                 height_change: [-0.02, 0.02], run_up: 1.0 },
      controller: { kind: "vhc", kp: 2500, kd: 100, u_max: null },
      start: { z0: null, drake: [...PASSIVE] },
      steps: 12,
      job: false,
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

function merge(base, over) {
  if (over === null || typeof over !== "object" || Array.isArray(over)) return over;
  const out = { ...base };
  for (const [k, v] of Object.entries(over)) {
    out[k] = base && typeof base[k] === "object" && base[k] !== null && !Array.isArray(base[k])
      ? merge(base[k], v) : v;
  }
  return out;
}

/** A scenario read from JSON: checked for its format, missing parts filled from defaults. */
export function parseScenario(data) {
  if (!data || typeof data !== "object") throw new Error("a scenario must be a JSON object");
  if (data.format !== FORMAT) {
    throw new Error(`not a gait-explorer scenario (format must be "${FORMAT}")`);
  }
  if (data.version !== VERSION) {
    throw new Error(`scenario version ${data.version} is not supported (expected ${VERSION})`);
  }
  return merge(defaultScenario(), data);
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

/** The scenario in `location.hash`, or null when there is none (or it is unreadable). */
export function decodeHash(hash) {
  const m = /^#s=([A-Za-z0-9_-]+)$/.exec(hash || "");
  if (!m) return null;
  try {
    return parseScenario(JSON.parse(fromBase64Url(m[1])));
  } catch (err) {
    console.warn("ignoring the scenario in the URL:", err.message);
    return null;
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
