// A view that only the compass gait has (the limit-cycle search, the basin, bifurcation and
// shape analyses): while the page's walker (the Walkers tab's pick) is another walker, its
// run buttons are disabled and a notice says why and what that walker uses instead. The
// server refuses such a request with a 422 saying the same; the page does not send it.

import { $, el } from "./dom.js";
import { isCompass } from "./state.js";

/** The page's walker as the notice names it. */
function walkerName(w) {
  if (typeof w === "string") return w;
  if (w.kind === "urdf") return "the uploaded URDF walker";
  return w.name ? `walker ${w.name}` : "the edited walker";
}

export class CompassOnly {
  /** `what`: the view's searches, said as a plural subject ("Limit-cycle searches"). */
  constructor(store, id, what) {
    Object.assign(this, { store, what });
    this.buttons = [];
    this.text = el("span", { class: "compass-only-text" });
    this.root = el("div", { class: "status", id, role: "status", "data-kind": "warn", hidden: true },
      this.text, " ",
      el("button", { type: "button", class: "secondary", text: "Go to Walkers → Find a gait",
                     onclick: () => $("#tab-walkers")?.click() }));
    const update = () => this.update();
    store.addEventListener("changed", update);
    store.addEventListener("replaced", update);
  }

  /** Disable `buttons` while the page's walker is not the compass gait. */
  guard(...buttons) {
    this.buttons.push(...buttons);
    this.update();
  }

  /** Is the page's walker one this view cannot run? */
  get blocked() {
    const w = this.store.s.walker;
    return w !== null && w !== undefined && !isCompass(w);
  }

  update() {
    const blocked = this.blocked;
    this.root.hidden = !blocked;
    this.root.dataset.blocked = String(blocked);
    if (blocked) {
      const name = walkerName(this.store.s.walker);
      this.text.textContent = `${this.what} are for the compass gait (the walker of the left panel), not for `
        + `${name}, the page's walker. For its gait: optimise one (Walkers → Find a gait), then read its zero `
        + "dynamics (Design: the admissible entry speeds, δ, the fixed point Z* and its stability δ²Γ) or walk "
        + "it (Simulate). Pick a compass walker in Walkers to use this view.";
    }
    for (const b of this.buttons) {
      b.disabled = blocked;
      b.title = blocked ? this.text.textContent : "";
    }
  }
}
