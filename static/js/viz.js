// The live 3D view: viser runs on its own port; GET /api/viz says where. The page embeds
// its own view in an <iframe>: it makes up a session id, opens the viewer at the
// session's address and names the session when it shows a walk, so no other page or tab
// sees its walks: a simulation asks for it in the same request
// (POST /api/simulate?show=<session>, see `showing`), a stored result by its id
// (POST /api/viz/show {result_id, session}).
// While the page is hidden or the view is off-screen the view is paused
// (POST /api/viz/visibility), so the viewer costs nothing then.

import * as api from "./api.js";
import { el, setStatus } from "./dom.js";

const LOOPBACK = { "127.0.0.1": "localhost", localhost: "127.0.0.1" };

/**
 * The viewer's address under another site than the page's when both are on this machine
 * (127.0.0.1 ↔ localhost). Chromium runs a cross-site iframe in a process of its own, so
 * the viewer's WebGL rendering (slow under software rendering) never blocks the page.
 */
export function ownProcessUrl(url, pageHost = location.hostname) {
  const viewerHost = /^https?:\/\/([^:/]+)/.exec(url)?.[1];
  if (!(pageHost in LOOPBACK) || viewerHost !== pageHost) return url; // already its own site
  const other = LOOPBACK[pageHost];
  return url.replace(/(https?|wss?):\/\/(127\.0\.0\.1|localhost)(?=[:/])/g, `$1://${other}`);
}

/** A fresh id for this page's view (not kept across reloads: a new page starts empty). */
function newSession() {
  const bytes = crypto.getRandomValues(new Uint8Array(12));
  return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
}

export class VizView {
  constructor(root) {
    this.root = root;
    this.session = newSession();
    this.visible = null;
    this._sent = null;
    this._sending = false;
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
    const src = ownProcessUrl(this.info.session_url ? this.info.session_url.replace("{session}", this.session)
      : this.info.url);
    this.frame = el("iframe", { src, title: "3D view of the walker (viser)", id: "viz-frame", allow: "fullscreen" });
    this.root.insertBefore(this.frame, this.actions);
    this.root.dataset.state = "ready";
    this.root.dataset.session = this.session;
    this._watchVisibility();
  }

  /** Pause the view while the page is hidden or the view is off-screen (or its tab shut). */
  _watchVisibility() {
    if (!this.info.session_url || !api.has("/api/viz/visibility", "post")) return;
    let onScreen = false;
    const update = () => this._setVisible(onScreen && document.visibilityState === "visible");
    new IntersectionObserver((entries) => {
      onScreen = entries[entries.length - 1].isIntersecting;
      update();
    }).observe(this.frame);
    document.addEventListener("visibilitychange", update);
  }

  /** One request in flight at a time, the latest wish last, so answers cannot cross. */
  async _setVisible(visible) {
    this.visible = visible;
    if (this._sending) return;
    this._sending = true;
    try {
      while (this._sent !== this.visible) {
        const want = this.visible;
        await api.post("/api/viz/visibility", { session: this.session, visible: want });
        this._sent = want;
        this.root.dataset.visible = String(want);
      }
    } catch (err) {
      setStatus(this.status, `3D view: ${err.message}`, "error");
    } finally {
      this._sending = false;
    }
  }

  /**
   * `path` (a POST route that returns a walk and takes `?show=<session>`) asking the server
   * to play the walk in this page's view as well, when the view is up; else `path` as is.
   */
  showing(path) {
    if (!this.frame || !this.info?.session_url || !this._takesShow(path)) return path;
    return `${path}?show=${encodeURIComponent(this.session)}`;
  }

  _takesShow(path) {
    return (api.operation(path, "post")?.parameters || []).some((p) => p.name === "show" && p.in === "query");
  }

  /** A walk the server already played here (`showing`): its export link, no request. */
  shown(resultId) {
    this._exportLink(resultId);
    if (this.frame) this.root.dataset.shown = resultId;
  }

  _exportLink(resultId) {
    if (!api.has("/api/viz/export/{result_id}.html", "get")) return;
    this.exportLink.href = api.vizExportUrl(resultId);
    this.exportLink.setAttribute("download", `walk-${resultId}.html`);
    this.exportLink.hidden = false;
  }

  /** Play a stored walk in the view; returns the show response, or null when unavailable. */
  async show(resultId) {
    this._exportLink(resultId);
    if (!this.frame || !api.has("/api/viz/show", "post")) return null;
    try {
      const body = { result_id: resultId };
      if (this.info.session_url) body.session = this.session;
      const out = await api.post("/api/viz/show", body);
      setStatus(this.status, "");
      this.root.dataset.shown = resultId;
      return out;
    } catch (err) {
      setStatus(this.status, `3D view: ${err.message}`, "error");
      return null;
    }
  }
}
