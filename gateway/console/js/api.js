// The platform's public API from the browser: REST calls through the gateway with the user's
// key (`Authorization: Bearer KEY`), WebSockets with `?access_token=KEY` (a browser cannot set
// headers there; the gateway strips it before forwarding). The key lives in this tab's
// sessionStorage only: never localStorage, cookies, or a URL other than a socket's.

const KEY_NAME = "hri-console-key";
const keyListeners = [];
let keyState = "unset"; // unset | set | accepted | refused

/** A failed call: the problem+json document (RFC 9457) the platform answered, or one built
 * from the status when the answer was not one (a proxy's page, a network failure). */
export class ApiError extends Error {
  constructor(problem, status) {
    super(`${problem.title}: ${problem.detail}`);
    this.name = "ApiError";
    this.status = status;
    this.title = String(problem.title || `HTTP ${status}`);
    this.detail = String(problem.detail ?? "");
    this.problem = problem;
  }
}

export function getKey() {
  try {
    return sessionStorage.getItem(KEY_NAME) || "";
  } catch {
    return ""; // storage disabled: the console works without a key for the open routes
  }
}

export function setKey(key) {
  try {
    if (key) sessionStorage.setItem(KEY_NAME, key);
    else sessionStorage.removeItem(KEY_NAME);
  } catch {
    // nothing to keep it in; calls go out without it
  }
  setKeyState(key ? "set" : "unset");
}

/** Call `listener(state)` whenever the key is set, cleared, accepted or refused. */
export function onKeyState(listener) {
  keyListeners.push(listener);
  listener(getKey() ? (keyState === "unset" ? "set" : keyState) : "unset");
}

function setKeyState(state) {
  if (state === keyState) return;
  keyState = state;
  for (const listener of keyListeners) listener(state);
}

function withQuery(path, query) {
  const url = new URL(path, location.href);
  for (const [name, value] of Object.entries(query || {})) {
    if (value !== undefined && value !== null) url.searchParams.set(name, String(value));
  }
  return url;
}

async function problemOf(response) {
  let text = "";
  try {
    text = await response.text();
    const body = JSON.parse(text);
    if (body && typeof body === "object" && (body.title || body.detail)) return body;
  } catch {
    // not a problem document: describe the answer instead
  }
  return {
    title: response.statusText || `HTTP ${response.status}`,
    status: response.status,
    detail: text.slice(0, 300) || `${response.status} with no body`,
  };
}

/**
 * One REST call. Resolves with the Response when its status is 2xx (or listed in `allow`),
 * rejects with an ApiError otherwise. `body` is sent as JSON.
 */
export async function call(method, path, { body, query, allow = [], auth = true } = {}) {
  const headers = {};
  const key = getKey();
  if (auth && key) headers.Authorization = `Bearer ${key}`;
  if (auth && !key && path.startsWith("/v1/")) throw new ApiError({ title: "No API key", detail: "type the key above: every /v1/ call needs one" }, 401);
  const init = { method, headers, cache: "no-store" };
  if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(withQuery(path, query), init);
  } catch (error) {
    const detail = `${method} ${path}: ${error instanceof Error ? error.message : error}`;
    throw new ApiError({ title: "The gateway did not answer", detail, status: 0 }, 0);
  }
  if (auth && key && path.startsWith("/v1/")) {
    if (response.status === 401) setKeyState("refused");
    else if (response.ok) setKeyState("accepted");
  }
  if (!response.ok && !allow.includes(response.status)) {
    throw new ApiError(await problemOf(response), response.status);
  }
  return response;
}

export async function getJson(path, query, options = {}) {
  return (await call("GET", path, { query, ...options })).json();
}

export async function postJson(path, body = {}, query) {
  const response = await call("POST", path, { body, query });
  return response.status === 204 ? null : response.json();
}

export async function remove(path) {
  await call("DELETE", path);
}

/** A binary answer (an image, a video) as an object URL; revoke it when replaced. */
export async function getBlobUrl(path, query) {
  const response = await call("GET", path, { query });
  return URL.createObjectURL(await response.blob());
}

/**
 * A WebSocket to a gateway path, JSON text frames. `onMessage(frame)` gets each parsed
 * frame; `onClose(event, opened)` the close (code and reason as the service sent them; 1006
 * with no reason when the handshake was refused). Handlers that throw go to `onError`.
 */
export function openSocket(path, { query, onOpen, onMessage, onClose, onError }) {
  const url = withQuery(path, query);
  url.protocol = location.protocol === "https:" ? "wss:" : "ws:";
  const key = getKey();
  if (key) url.searchParams.set("access_token", key);
  const socket = new WebSocket(url);
  let opened = false;
  const safely = (handler) => (...args) => {
    try {
      handler?.(...args);
    } catch (error) {
      onError?.(error);
    }
  };
  socket.addEventListener("open", safely(() => {
    opened = true;
    onOpen?.();
  }));
  socket.addEventListener("message", safely((event) => {
    if (typeof event.data !== "string") return; // every console stream asks for JSON text
    onMessage?.(JSON.parse(event.data));
  }));
  socket.addEventListener("close", safely((event) => onClose?.(event, opened)));
  return socket;
}

/** Send a JSON frame if the socket is open; false when it is not. */
export function sendJson(socket, frame) {
  if (!socket || socket.readyState !== WebSocket.OPEN) return false;
  socket.send(JSON.stringify(frame));
  return true;
}

/** Close a socket we opened, whatever state it is in, without raising. */
export function closeSocket(socket, reason = "closed by the console") {
  if (!socket) return;
  try {
    if (socket.readyState === WebSocket.CONNECTING || socket.readyState === WebSocket.OPEN) {
      socket.close(1000, reason);
    }
  } catch {
    // already closing
  }
}

/** A close the user should hear about: anything but a normal end or one we asked for. */
export function closeProblem(event, what) {
  const reason = event.reason ? `: ${event.reason}` : "";
  return new ApiError(
    { title: `${what} closed`, detail: `close code ${event.code}${reason}`, status: 0 },
    0,
  );
}
