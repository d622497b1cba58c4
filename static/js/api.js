// The HTTP client: every request the page makes goes through here.
//
// Errors come back as ApiError with the server's own `message` and `detail` (the API's
// ErrorResponse), so panels can put the sentence beside the field it names. A 404 on a
// route the server does not have is reported as `missing`, so a panel can say "not
// available on this server" instead of failing.

import { humanize } from "./dom.js";

let base = "";

/** Where the API lives: same origin by default; `?api=http://host:port` overrides it. */
export function setBase(url) {
  base = (url || "").replace(/\/+$/, "");
}

export function apiUrl(path) {
  return base + path;
}

export class ApiError extends Error {
  constructor(status, message, detail, path) {
    super(message);
    this.status = status;
    this.detail = detail;
    this.path = path;
  }

  /** The route does not exist on this server (as opposed to an unknown id). */
  get missing() {
    return this.status === 404 && (this.detail === "Not Found" || this.detail === undefined);
  }

  /** Validation errors as [{loc: [...], msg}] (empty for non-422 errors). */
  get items() {
    return Array.isArray(this.detail) ? this.detail : [];
  }
}

async function request(method, path, body, { signal } = {}) {
  const init = { method, signal, headers: {} };
  if (body !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(apiUrl(path), init);
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(0, `cannot reach the server (${err.message})`, undefined, path);
  }
  const text = await response.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = text;
  }
  if (!response.ok) {
    const message = (data && data.message) || (data && data.detail) || response.statusText;
    // Raw paths such as "body.model.parameters.hip_mass" are said as the field's label.
    throw new ApiError(response.status, humanize(String(message)), data && data.detail, path);
  }
  return data;
}

export const get = (path, opts) => request("GET", path, undefined, opts);
export const post = (path, body, opts) => request("POST", path, body, opts);
export const del = (path, opts) => request("DELETE", path, undefined, opts);

// -- what this server offers ---------------------------------------------------------------
let openapi = null;

/** The server's OpenAPI document (fetched once). */
export async function loadOpenApi() {
  if (!openapi) openapi = await get("/openapi.json");
  return openapi;
}

/** The schemas of the loaded OpenAPI document. */
export function loadedSchemas() {
  return openapi ? openapi.components?.schemas || {} : {};
}

/** Does the server document `method path` (e.g. "post", "/api/plan")? */
export function has(path, method = null) {
  if (!openapi) return false;
  const item = openapi.paths[path];
  return Boolean(item && (method === null || item[method.toLowerCase()]));
}

/** The OpenAPI operation of `method path` (its parameters, …), or null. */
export function operation(path, method) {
  return openapi?.paths?.[path]?.[method.toLowerCase()] ?? null;
}

/** The discriminator values a schema union accepts (e.g. controller kinds). */
export function schemaKinds(schemaName, field = "kind") {
  if (!openapi) return [];
  const schemas = openapi.components?.schemas || {};
  const out = new Set();
  for (const [name, s] of Object.entries(schemas)) {
    const prop = s.properties?.[field];
    if (!prop || !name.toLowerCase().includes(schemaName.toLowerCase())) continue;
    if (prop.const !== undefined) out.add(prop.const);
    for (const v of prop.enum || []) out.add(v);
  }
  return [...out];
}

export const NOT_AVAILABLE = "not available on this server";

/** A sentence for a panel whose endpoint is missing. */
export function notAvailable(what, path) {
  return `${what}: ${NOT_AVAILABLE} (${path} is not in its API).`;
}

// -- jobs ----------------------------------------------------------------------------------
/**
 * Follow a job's server-sent events until it ends. `onEvent(event)` gets every JobEvent;
 * resolves with the final JobInfo.
 */
export function followJob(jobId, onEvent) {
  return new Promise((resolve, reject) => {
    const source = new EventSource(apiUrl(`/api/jobs/${jobId}/events`));
    const final = new Set(["succeeded", "failed", "cancelled"]);
    const handle = (msg) => {
      let event;
      try {
        event = JSON.parse(msg.data);
      } catch {
        return;
      }
      onEvent(event);
      if (final.has(event.type)) {
        source.close();
        resolve(event.job);
      }
    };
    for (const type of ["queued", "started", "progress", ...final]) {
      source.addEventListener(type, handle);
    }
    source.onerror = () => {
      // The stream ends after the final event; an error before it is a lost connection.
      source.close();
      get(`/api/jobs/${jobId}`).then((job) => {
        if (final.has(job.status)) resolve(job);
        else reject(new ApiError(0, "lost the job's event stream", undefined, jobId));
      }, reject);
    };
  });
}

export const cancelJob = (jobId) => del(`/api/jobs/${jobId}`);

export const resultUrl = (id, ext) => apiUrl(`/api/results/${id}.${ext}`);
export const vizExportUrl = (id) => apiUrl(`/api/viz/export/${id}.html`);
