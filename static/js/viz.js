// The live 3D view: viser runs on its own port; GET /api/viz says where. The page embeds
// it in an <iframe> and sends walks to it with POST /api/viz/show {result_id}.

import * as api from "./api.js";
import { el, setStatus } from "./dom.js";

export class VizView {
  constructor(root) {
    this.root = root;
    this.status = el("p", { class: "status", role: "status", hidden: true });
    this.frame = null;
    this.exportLink = el("a", { class: "button secondary", hidden: true, id: "viz-export",
                                text: "Download the 3D walk (standalone HTML)" });
    this.info = null;
    root.append(el("h2", { class: "visually-hidden", text: "3D view" }), this.status);
    this.actions = el("div", { class: "actions" }, this.exportLink);
    root.append(this.actions);
  }

  async init() {
    if (!api.has("/api/viz", "get")) {
      setStatus(this.status, api.notAvailable("3D view", "GET /api/viz"), "warn");
      this.root.dataset.state = "unavailable";
      return;
    }
    try {
      this.info = await api.get("/api/viz");
    } catch (err) {
      setStatus(this.status, `3D view: ${err.message}`, "error");
      return;
    }
    if (!this.info.running || !this.info.url) {
      setStatus(this.status, "The 3D view is not running on this server.", "warn");
      this.root.dataset.state = "stopped";
      return;
    }
    this.frame = el("iframe", { src: this.info.url, title: "3D view of the walker (viser)", id: "viz-frame",
                                allow: "fullscreen" });
    this.root.insertBefore(this.frame, this.actions);
    this.root.dataset.state = "ready";
  }

  /** Play a stored walk in the view; returns the show response, or null when unavailable. */
  async show(resultId) {
    if (api.has("/api/viz/export/{result_id}.html", "get")) {
      this.exportLink.href = api.vizExportUrl(resultId);
      this.exportLink.setAttribute("download", `walk-${resultId}.html`);
      this.exportLink.hidden = false;
    }
    if (!this.frame || !api.has("/api/viz/show", "post")) return null;
    try {
      const out = await api.post("/api/viz/show", { result_id: resultId });
      setStatus(this.status, "");
      this.root.dataset.shown = resultId;
      return out;
    } catch (err) {
      setStatus(this.status, `3D view: ${err.message}`, "error");
      return null;
    }
  }
}
