// Walkers: pick a preset (GET /api/walkers) or upload a URDF, see it drawn to scale in
// mid-stride (links by side, joints, masses with area ∝ mass), and its parameters with units and bounds; edited
// values are checked and redrawn by the server (POST /api/walkers/describe). Every number
// and every point drawn comes from the server: gaitcore's kinematics, not the page's.
// The pick is the page's walker (the scenario's `walker`): a compass preset is the side
// panel's compass walker (`walker: null`, the side panel follows the pick), any other the
// walker the Simulate view walks.

import * as api from "./api.js";
import { debounce, el, fmt, setStatus } from "./dom.js";
import { isCompass } from "./state.js";

/** The 3D view's colours: stance side blue, swing side orange, the body slate. */
const SIDE_COLORS = { stance: "#1f54c8", swing: "#f58518", body: "#5f5f6e" };
const UPLOAD = "__urdf__";
/** The pick of a walker no preset names: compass parameters edited on the left, or an edited form. */
const EDITED = "__edited__";
/** Largest URDF sent [bytes]: the server's cap (256 KiB). */
export const MAX_URDF_BYTES = 256 * 1024;

/** Draw a WalkerDescription on a canvas: uniform scale, ground line at the stance foot. */
export function drawWalker(canvas, d) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height;
  ctx.clearRect(0, 0, w, h);
  const pts = [...d.segments.flatMap((s) => [s.start, s.end]), ...d.masses.map((m) => m.position)];
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
  const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys, 0), 0.1);
  const scale = 0.8 * Math.min(w, h) / span;
  const cx = (Math.max(...xs) + Math.min(...xs)) / 2, cy = (Math.max(...ys) + Math.min(...ys, 0)) / 2;
  const px = (p) => [w / 2 + (p[0] - cx) * scale, h / 2 - (p[1] - cy) * scale];
  const [, gy] = px([0, 0]);
  ctx.strokeStyle = "#689f38";
  ctx.lineWidth = 3;
  ctx.beginPath(); ctx.moveTo(0, gy); ctx.lineTo(w, gy); ctx.stroke();
  ctx.lineCap = "round";
  for (const s of d.segments) {
    ctx.strokeStyle = SIDE_COLORS[s.side] || SIDE_COLORS.body;
    ctx.lineWidth = Math.max(3, 0.03 * scale);
    const [x0, y0] = px(s.start), [x1, y1] = px(s.end);
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
  }
  // Masses to scale: disc area ∝ mass, the heaviest 0.06 of the drawing's span across.
  const heaviest = Math.max(...d.masses.map((m) => m.mass), 1e-9);
  for (const m of d.masses) {
    const [x, y] = px(m.position);
    ctx.fillStyle = "rgba(45, 45, 55, 0.85)";
    ctx.beginPath(); ctx.arc(x, y, Math.max(2, 0.06 * span * scale * Math.sqrt(m.mass / heaviest)), 0, 2 * Math.PI); ctx.fill();
  }
  for (const j of d.joints) {
    const [x, y] = px(j.position);
    ctx.fillStyle = j.actuated ? "#fff" : "#333";
    ctx.strokeStyle = "#333";
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  }
  canvas.dataset.segments = String(d.segments.length);
  canvas.dataset.walker = d.preset || d.name;
}

/** Set `form`'s number at `path` ("links[2].com[1]", "gravity"). */
function setPath(form, path, value) {
  const keys = path.replace(/\[(\d+)\]/g, ".$1").split(".");
  let node = form;
  for (const k of keys.slice(0, -1)) node = node[k];
  node[keys.at(-1)] = value;
}

export class WalkerPanel extends EventTarget {
  /** `store`: the scenario (its `walker`); `model`: the side panel (the compass walker). */
  constructor(root, store = null, model = null) {
    super();
    Object.assign(this, { root, store, model });
    this.presets = [];
    this.description = null;
    this.walkerSpec = "rabbit";
    this._shown = null;
  }

  async init() {
    this.pick = el("select", { id: "walker-pick", "aria-label": "Walker" });
    this.file = el("input", { type: "file", id: "walker-urdf", accept: ".urdf,.xml,text/xml,application/xml",
                              class: "visually-hidden" });
    this.fileLabel = el("label", { class: "button secondary", for: "walker-urdf", text: "Upload URDF…" });
    this.text = el("p", { id: "walker-text", class: "hint" });
    this.canvas = el("canvas", { id: "walker-canvas", width: 360, height: 360, role: "img",
                                 style: "max-width: 100%; height: auto",
                                 "aria-label": "The walker drawn to scale" });
    this.summary = el("dl", { class: "readout", id: "walker-summary" });
    this.status = el("p", { class: "status", id: "walker-status", role: "status", hidden: true });
    this.table = el("table", { class: "steps", id: "walker-params" });
    this.apply = el("button", { type: "button", class: "secondary", id: "walker-apply", text: "Apply edited values",
                                disabled: true, onclick: () => this._applyEdits() });
    this.root.append(el("h2", { text: "Walker" }),
      el("div", { class: "plot-grid" },
        el("section", { class: "card" },
          el("div", { class: "actions" }, el("label", { for: "walker-pick", text: "Walker" }), this.pick, this.fileLabel, this.file),
          this.text, this.canvas, this.summary, this.status),
        el("section", { class: "card" }, el("h3", { text: "Parameters" }),
          el("div", { class: "table-wrap", style: "max-height: 24rem; overflow-y: auto" }, this.table), el("div", { class: "actions" }, this.apply))));
    if (!api.has("/api/walkers", "get")) {
      setStatus(this.status, api.notAvailable("Walkers", "/api/walkers"), "warn");
      return;
    }
    this.presets = await api.get("/api/walkers");
    for (const p of this.presets) this.pick.append(el("option", { value: p.preset, text: p.preset }));
    this.pick.append(el("option", { value: UPLOAD, text: "URDF (uploaded)", disabled: true }),
                     el("option", { value: EDITED, text: "edited walker", disabled: true }));
    this.pick.addEventListener("change", () => this.choose(this.pick.value));
    this.file.addEventListener("change", () => this._upload());
    if (!this.store) {
      this.choose("rabbit");
      return;
    }
    // The side panel's compass walker, edited there while it is the page's walker.
    const follow = debounce(() => this.load(), 300);
    this.store.addEventListener("changed", (e) => {
      if (e.detail.source === "model" && this.store.s.walker === null) follow();
    });
    await this.load();
  }

  /** The walker as a request's `model`. */
  spec() {
    return this.walkerSpec;
  }

  /** Show the scenario's walker (after start-up, an import, a link or a reset). */
  async load() {
    const w = this.store.s.walker;
    if (w === null || w === undefined) {
      const m = this.store.s.model;
      const preset = m.preset && this.presets.find((p) => p.preset === m.preset);
      const same = preset && (!m.parameters || this.model?.presets.some((p) => p.name === m.preset
        && Object.entries(p.parameters).every(([k, v]) => m.parameters[k] === v)));
      if (same) this._pickShown(m.preset, preset, m.preset);
      else await this._describe({ kind: "compass", ...m.parameters }, "", EDITED, { adopt: false });
    } else if (typeof w === "string") {
      const d = this.presets.find((p) => p.preset === w);
      if (d) this._pickShown(w, d, w);
      else await this._describe(w, "", EDITED, { adopt: false });
    } else {
      await this._describe(w, "", w.kind === "urdf" ? UPLOAD : EDITED, { adopt: false });
    }
  }

  /** The user's pick: the page's walker from now on. */
  choose(name) {
    const d = this.presets.find((p) => p.preset === name);
    if (!d) return;
    this._adopt(name);
    this._pickShown(name, d, name);
  }

  _pickShown(value, d, spec) {
    this.pick.value = value;
    this._show(d, spec);
  }

  /** Make `spec` the scenario's walker (before it is shown: the "change" event's listeners
   * read the scenario); a compass preset is the side panel's walker. */
  _adopt(spec) {
    if (!this.store) return;
    if (typeof spec === "string" && isCompass(spec)) {
      if (this.store.s.walker !== null) this.store.update((s) => { s.walker = null; }, { source: "walker" });
      if (this.model && this.store.s.model.preset !== spec) {
        this.model.presetField.input.value = spec; // as if picked on the left
        this.model.choosePreset(spec);
      }
    } else {
      this.store.update((s) => { s.walker = spec; }, { source: "walker" });
    }
  }

  async _upload() {
    const file = this.file.files[0];
    this.file.value = "";
    if (!file) return;
    if (file.size > MAX_URDF_BYTES) {
      setStatus(this.status, `${file.name} is larger than ${MAX_URDF_BYTES / 1024} KiB, the server's limit.`, "error");
      return;
    }
    await this._describe({ kind: "urdf", urdf: await file.text() }, `Read ${file.name}.`, UPLOAD);
  }

  async _describe(spec, okText, pick, { adopt = true } = {}) {
    this.root.dataset.busy = "true";
    try {
      const d = await api.post("/api/walkers/describe", { model: spec });
      this.pick.value = pick || EDITED;
      if (adopt) this._adopt(spec);
      this._show(d, spec);
      setStatus(this.status, okText, "ok");
    } catch (err) {
      setStatus(this.status, err.message, "error");
    } finally {
      delete this.root.dataset.busy;
    }
  }

  _show(d, spec) {
    this.description = d;
    this.walkerSpec = spec;
    this.text.textContent = d.description;
    drawWalker(this.canvas, d);
    this.summary.replaceChildren(
      el("dt", { text: "links" }), el("dd", { text: String(d.n) }),
      el("dt", { text: "motors" }), el("dd", { text: d.actuated.join(", ") || "none" }),
      el("dt", { text: "total mass" }), el("dd", { text: `${fmt(d.total_mass)} kg` }),
      el("dt", { text: "height" }), el("dd", { text: `${fmt(d.height)} m (${d.posture_source})` }),
      el("dt", { text: "walks" }), el("dd", { text: d.can_walk ? "yes (mirror data)" : "no: no mirror data" }));
    const head = el("tr", {}, ["parameter", "value", "unit", "bounds"].map((t) => el("th", { scope: "col", text: t })));
    const rows = d.parameters.map((p) => {
      const input = el("input", { type: "number", step: "any", value: p.value ?? "", "data-path": p.path,
                                  min: p.minimum ?? null, max: p.maximum ?? null, "aria-label": p.path,
                                  placeholder: p.value === null ? "none" : null, class: "param" });
      input.addEventListener("input", () => { this.apply.disabled = false; });
      const lo = p.minimum === null ? "−∞" : `${p.exclusive_minimum ? "(" : "["}${fmt(p.minimum)}`;
      const hi = p.maximum === null ? "∞" : `${fmt(p.maximum)}]`;
      return el("tr", {}, el("td", { text: p.description, title: `${p.path}: ${p.meaning}` }), el("td", {}, input),
        el("td", { text: p.unit }), el("td", { text: `${lo}, ${hi}` }));
    });
    this.table.replaceChildren(el("thead", {}, head), el("tbody", {}, rows));
    this.apply.disabled = true;
    this.root.dataset.walker = d.preset || d.name;
    this.dispatchEvent(new CustomEvent("change", { detail: d }));
  }

  async _applyEdits() {
    const form = structuredClone(this.description.form);
    for (const input of this.table.querySelectorAll("input.param")) {
      const raw = input.value.trim();
      setPath(form, input.dataset.path, raw === "" ? null : Number(raw));
    }
    await this._describe(form, "Edited values accepted.", null);
  }
}
