// Long work as a job: submit, follow its server-sent events (GET /api/jobs/{id}/events)
// with a progress bar, cancel it (DELETE /api/jobs/{id}), then fetch its stored result.

import * as api from "./api.js";
import { el, fmt } from "./dom.js";

/** A progress bar with a cancel button; hidden until a job runs. */
export class JobProgress {
  constructor(label) {
    this.bar = el("progress", { max: 1, value: 0, "aria-label": `${label} progress` });
    this.text = el("span", { class: "job-text", "aria-live": "polite" });
    this.cancel = el("button", { type: "button", class: "secondary", text: "Cancel" });
    this.root = el("div", { class: "job", hidden: true }, this.bar, this.text, this.cancel);
    this.jobId = null;
    this.cancel.addEventListener("click", () => this.jobId && api.cancelJob(this.jobId).catch(() => {}));
  }

  _update(job) {
    const p = job.progress;
    if (p && p.fraction !== null && p.fraction !== undefined) this.bar.value = p.fraction;
    else this.bar.removeAttribute("value"); // indeterminate
    const done = p ? `${p.done}${p.total ? ` / ${p.total}` : ""} ${p.unit}` : "";
    const t = p && p.t !== null && p.t !== undefined ? `, t = ${fmt(p.t, 4)} s` : "";
    this.text.textContent = `${job.status}${done ? `: ${done}` : ""}${t}`;
  }

  /**
   * Submit `body` to `path` (a POST /api/jobs/... route), follow it to the end and return
   * {job, result}; `result` is the stored JSON when it succeeded.
   */
  async run(path, body) {
    const job = await api.post(path, body);
    this.jobId = job.id;
    this.root.hidden = false;
    this.root.dataset.jobId = job.id;
    this.cancel.disabled = false;
    this._update(job);
    try {
      const final = await api.followJob(job.id, (event) => this._update(event.job));
      this._update(final);
      this.cancel.disabled = true;
      if (final.status !== "succeeded") return { job: final, result: null };
      const result = await api.get(`/api/results/${final.result_id}.json`);
      return { job: final, result };
    } finally {
      this.jobId = null;
      this.cancel.disabled = true;
    }
  }
}
