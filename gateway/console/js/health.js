// Health view: one row per dependency of the gateway's /readyz (Redis, every service), with
// the gateway's own request counts per service from its /metrics (requests, 4xx, 5xx and the
// 5xx since the last refresh), and, with a key, each service's requests in flight from its
// own /metrics (`/v1/<service>/metrics`: the queue a slow service builds up). Refreshed
// every REFRESH_S seconds while the view is shown.

import { call, getKey } from "./api.js";
import { busy, guard } from "./banner.js";
import { byTestId, el, fmt } from "./dom.js";

const REFRESH_S = 5;
const ui = {};
let timer = null;
let last5xx = new Map(); // service -> its 5xx count at the previous refresh

export async function init() {
  for (const name of ["refresh", "updated", "table"]) ui[name] = byTestId(`health-${name}`);
  ui.refresh.addEventListener("click", busy(ui.refresh, refresh));
}

export function show() {
  guard(refresh)();
  if (timer === null) timer = setInterval(guard(refresh), REFRESH_S * 1000);
}

export function hide() {
  if (timer !== null) clearInterval(timer);
  timer = null;
}

export const leave = hide;
export const onKey = refresh;

/** Prometheus text exposition -> [{name, labels, value}]. Pure. */
export function parseMetrics(text) {
  const samples = [];
  for (const line of text.split("\n")) {
    if (!line || line.startsWith("#")) continue;
    const match = /^([a-zA-Z_:][a-zA-Z0-9_:]*)(\{(.*)\})?\s+(\S+)/.exec(line);
    if (!match) continue;
    const labels = {};
    for (const pair of (match[3] || "").matchAll(/([a-zA-Z_][a-zA-Z0-9_]*)="((?:[^"\\]|\\.)*)"/g)) {
      labels[pair[1]] = pair[2].replace(/\\(.)/g, (_, c) => (c === "n" ? "\n" : c));
    }
    samples.push({ name: match[1], labels, value: Number(match[4]) });
  }
  return samples;
}

/** Per service: requests, 4xx and 5xx the gateway forwarded, and its open sockets. Pure. */
export function gatewayCounts(samples) {
  const counts = new Map();
  const entry = (service) => {
    if (!counts.has(service)) counts.set(service, { requests: 0, c4xx: 0, c5xx: 0, sockets: 0 });
    return counts.get(service);
  };
  for (const { name, labels, value } of samples) {
    if (name === "gateway_upstream_requests_total") {
      const row = entry(labels.service);
      row.requests += value;
      if (labels.status?.startsWith("4")) row.c4xx += value;
      if (labels.status?.startsWith("5")) row.c5xx += value;
    } else if (name === "gateway_websockets_open") {
      entry(labels.service).sockets += value;
    }
  }
  return counts;
}

/** Requests in flight in a process, less the scrape that read it (counted as it runs). */
function inFlight(samples) {
  const total = samples.filter((s) => s.name === "http_requests_in_flight").reduce((sum, s) => sum + s.value, 0);
  return Math.max(0, total - 1);
}

async function serviceInFlight(service) {
  if (!getKey()) return null;
  try {
    const response = await call("GET", `/v1/${service}/metrics`);
    return inFlight(parseMetrics(await response.text()));
  } catch {
    return null; // shown as unknown: the service's readiness row already says it is down
  }
}

async function refresh() {
  // One after the other, so the gateway's in-flight count holds only the metrics scrape.
  const readiness = await (await call("GET", "/readyz", { auth: false, allow: [503] })).json();
  const samples = parseMetrics(await (await call("GET", "/metrics", { auth: false })).text());
  const counts = gatewayCounts(samples);
  const total = { requests: 0, c4xx: 0, c5xx: 0, sockets: 0 };
  for (const c of counts.values()) for (const k of Object.keys(total)) total[k] += c[k];
  counts.set("gateway", total);
  const failing = readiness.checks.filter((c) => !c.ok).length;
  // The gateway answered both: it is up, whatever its dependencies say.
  const rows = [{ name: "gateway", service: "gateway", ok: true, inFlight: inFlight(samples), counted: true,
    detail: failing ? `answering; ${failing} of ${readiness.checks.length} checks failing` : "answering; every check passes" }];
  for (const check of readiness.checks) {
    const service = check.name.replace(/^service:/, "");
    const upstream = check.name.startsWith("service:");
    rows.push({ name: check.name, service, ok: check.ok, detail: check.detail || (check.ok ? "ok" : "down"),
      latency: check.latency_ms, upstream, counted: upstream });
  }
  await Promise.all(rows.filter((r) => r.upstream && r.ok).map(async (r) => {
    r.inFlight = await serviceInFlight(r.service);
  }));
  const seen = new Map();
  ui.table.tBodies[0].replaceChildren(...rows.map((row) => {
    const c = counts.get(row.service) || { requests: 0, c4xx: 0, c5xx: 0, sockets: 0 };
    seen.set(row.service, c.c5xx);
    const fresh = last5xx.has(row.service) ? c.c5xx - last5xx.get(row.service) : 0;
    const flight = row.inFlight === null || row.inFlight === undefined ? "-" : String(row.inFlight);
    return el("tr", { "data-testid": "health-row", "data-service": row.service, "data-ready": String(row.ok),
      class: row.ok ? "ready" : "not-ready" },
    el("td", { text: row.service }),
    el("td", { class: "ready-cell", text: row.ok ? "ready" : "down" }),
    el("td", { text: `${row.detail}${row.latency === undefined || row.latency === null ? "" : ` (${fmt(row.latency, 1)} ms)`}` }),
    el("td", { text: c.sockets ? `${flight} + ${c.sockets} ws` : flight }),
    el("td", { text: row.counted ? String(c.requests) : "" }),
    el("td", { text: row.counted ? String(c.c4xx) : "" }),
    el("td", { text: row.counted ? String(c.c5xx) : "" }),
    el("td", { class: fresh > 0 ? "errors" : "", text: row.counted ? String(fresh) : "" }));
  }));
  last5xx = seen;
  ui.updated.textContent = `updated ${new Date().toLocaleTimeString()}: ${readiness.status}`;
  ui.updated.dataset.status = readiness.status;
}
