// A general walker's outputs in the designer: one Bézier editor per motor (small multiples,
// each labelled by the joint it drives), the desired output h_d(θ) drawn from the server's
// samples (POST /api/constraints/evaluate) and its coefficients α_{i,k} as handles. The
// constraint is the API's 'outputs' spec (docs/theory.md §13.1); nothing is computed here.

import { BezierEditor } from "./bezier_editor.js";
import { el, fmt } from "./dom.js";

export class OutputEditors extends EventTarget {
  constructor() {
    super();
    this.constraint = null;
    this.names = [];
    this.editors = [];
    this.title = el("h3", { id: "outputs-title", text: "Outputs" });
    this.range = el("p", { class: "hint mono", id: "outputs-range" });
    this.grid = el("div", { class: "plot-grid", id: "output-editors" });
    this.root = el("section", { class: "card", id: "outputs-designer", hidden: true,
                                "aria-labelledby": "outputs-title" },
      this.title,
      el("p", { class: "hint", text: "One curve per motor: the joint's desired angle h_d(θ) along the step, θ the "
        + "phase (the stance foot → hip angle). Drag a handle, or focus it and use ↑/↓ (Shift ×10, Alt ×0.1)." }),
      this.range, this.grid);
  }

  /** True while a handle of any editor is dragged. */
  get dragging() {
    return this.editors.some((e) => e.dragging !== null);
  }

  /** Show `constraint` (an 'outputs' spec) with one editor per row, labelled `names`. */
  set(constraint, names, walker) {
    this.constraint = structuredClone(constraint);
    this.title.textContent = `Outputs of ${walker}: ${names.length} motor${names.length === 1 ? "" : "s"}`;
    if (names.join("\n") !== this.names.join("\n")) this._build(names);
    this.constraint.coefficients.forEach((row, i) => this.editors[i].set(this._curve(i)));
    this.range.textContent = `θ ∈ [${fmt(constraint.theta_plus, 5)}, ${fmt(constraint.theta_minus, 5)}] rad, `
      + `Bézier degree ${constraint.coefficients[0].length - 1}`;
  }

  /** The server's samples of every output (a WalkerEvaluateResult). */
  setCurves(evaluated) {
    evaluated.outputs.forEach((o, i) => this.editors[i]?.setCurve({ theta: evaluated.theta, phi: o.h }));
  }

  _curve(i) {
    const c = this.constraint;
    return { kind: "bezier", coefficients: c.coefficients[i], theta0: c.theta_plus, thetaf: c.theta_minus };
  }

  _build(names) {
    this.names = [...names];
    const figures = [];
    this.editors = names.map((name, i) => {
      const host = el("div", { class: "plot editor-host", "data-output": name });
      const editor = new BezierEditor(host, {
        x: "θ, phase [rad]", y: `${name} [rad]`, group: `desired angle of ${name} along the step`,
        handle: `${name} coefficient`,
      });
      editor.addEventListener("edit", (e) => {
        this.constraint.coefficients[i] = e.detail.coefficients;
        this.dispatchEvent(new CustomEvent("edit", { detail: { output: i, ...e.detail } }));
      });
      editor.addEventListener("dragend", () => this.dispatchEvent(new CustomEvent("dragend")));
      figures.push(el("figure", { class: "card output-editor", "data-output": name },
        el("figcaption", { text: `${name}: h_d(θ) [rad]` }), host));
      return editor;
    });
    this.grid.replaceChildren(...figures);
  }
}
