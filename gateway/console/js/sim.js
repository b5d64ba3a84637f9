// Live simulator view. A session the console starts is driven over its action stream
// (docs/sim-stream-protocol.md, JSON encoding): every 1/fps seconds one command holds the arm
// at the targets it tracks and asks for a scene render, never more than one in flight, so
// the frame rate is what the CPU renderer keeps up with. A session driven elsewhere (by the
// controller, by a persona) is watched without its stream, whose newer connection would
// take the session over: its renders and state are polled over REST instead.

import { closeProblem, closeSocket, getBlobUrl, getJson, openSocket, postJson, remove, sendJson } from "./api.js";
import { guard, showError } from "./banner.js";
import { byTestId, el, setOptions } from "./dom.js";

const GRAPH_EVERY = 4; // frames between scene-graph reads
const ui = {};
let tasks = [];
let live = null; // the session this view drives: {id, socket, seq, obs, meta, inFlight}
let watched = null; // a session watched over REST: {id, busy}
let timer = null;
let frames = 0;
let frameUrl = null;
const graphless = new Set(); // sessions whose task has no scene graph
const NO_GRAPH_TASKS = new Set(["persona_stage"]); // people and a robot, no objects to relate

function noteTask(id, task) {
  if (!NO_GRAPH_TASKS.has(task)) return;
  graphless.add(id);
  ui["scene-graph"].replaceChildren(el("p", { class: "muted", text: `${task} has no scene graph` }));
  ui["scene-graph"].dataset.nodes = "0";
}

export async function init() {
  for (const name of ["task", "config", "fps", "start", "reset", "close", "watch-id", "watch",
    "session-id", "status", "frame", "instruction", "scene-graph"]) {
    ui[name] = byTestId(`sim-${name}`);
  }
  ui.view = byTestId("view-sim");
  ui.task.addEventListener("change", fillConfigs);
  ui.fps.addEventListener("change", schedule);
  ui.start.addEventListener("click", guard(start));
  ui.reset.addEventListener("click", guard(reset));
  ui.close.addEventListener("click", guard(close));
  ui.watch.addEventListener("click", guard(() => watch(ui["watch-id"].value.trim())));
  await loadTasks();
}

export async function onKey() {
  if (!tasks.length) await loadTasks();
}

/** From another view: watch a session it drives ({sessionId}). */
export async function open(detail) {
  if (!detail.sessionId) return;
  ui["watch-id"].value = detail.sessionId;
  await watch(detail.sessionId);
}

/** Frames are asked for only while the view is shown: a hidden one costs the renderer nothing. */
export function hide() {
  stopTimer();
}

export function show() {
  if (timer === null && (live?.meta || watched)) schedule();
}

export function leave() {
  stopTimer();
  if (live) closeSocket(live.socket);
}

async function loadTasks() {
  tasks = (await getJson("/v1/sim/tasks")).data;
  setOptions(ui.task, tasks.map((t) => [t.name, `${t.name} (${t.robot})`]));
  fillConfigs();
}

function fillConfigs() {
  const task = tasks.find((t) => t.name === ui.task.value);
  setOptions(ui.config, task ? task.configs.map((c) => [c.name, `${c.name} (${c.split})`]) : []);
}

function setStatus(text) {
  ui.status.textContent = text;
}

function setSession(id, driven) {
  ui["session-id"].textContent = id || "none";
  ui.reset.disabled = !driven;
  ui.close.disabled = !driven;
}

function stopTimer() {
  if (timer !== null) clearInterval(timer);
  timer = null;
}

function schedule() {
  stopTimer();
  if (!live && !watched) return;
  const fps = Math.min(Math.max(Number(ui.fps.value) || 1, 0.2), 5);
  timer = setInterval(guard(live ? command : poll), 1000 / fps);
}

function resetFrames() {
  frames = 0;
  ui.frame.dataset.frames = "0";
  ui.frame.removeAttribute("src");
  if (frameUrl) URL.revokeObjectURL(frameUrl);
  frameUrl = null;
}

function showFrame(src, isObjectUrl) {
  if (frameUrl) URL.revokeObjectURL(frameUrl);
  frameUrl = isObjectUrl ? src : null;
  ui.frame.src = src;
  frames += 1;
  ui.frame.dataset.frames = String(frames);
}

async function start() {
  await stopDriving(true);
  stopWatching();
  const body = { task: ui.task.value, config: ui.config.value || null, seed: 0, paced: false };
  const session = await postJson("/v1/sim/sessions", body);
  live = { id: session.id, socket: null, seq: 0, obs: null, meta: null, inFlight: false };
  resetFrames();
  setSession(session.id, true);
  ui.instruction.textContent = session.config.instruction;
  noteTask(session.id, session.task);
  setStatus("connecting");
  connect(session.stream_path);
  await refreshGraph(session.id);
}

function connect(path) {
  const mine = live;
  mine.socket = openSocket(path, {
    query: { encoding: "json" },
    onMessage: (frame) => onFrame(mine, frame),
    onClose: (event, opened) => guard(() => onClosed(mine, event, opened))(),
    onError: showError,
  });
}

function onFrame(mine, frame) {
  if (mine !== live) return;
  if (frame.type === "metadata") {
    mine.meta = frame;
    mine.obs = frame.obs;
    mine.seq = frame.last_seq + 1;
    ui.instruction.textContent = frame.instruction;
    setStatus(`streaming at tick ${frame.tick}${frame.restored ? " (restored from a checkpoint)" : ""}`);
    if (!ui.view.hidden) schedule();
  } else if (frame.type === "observation") {
    mine.inFlight = false;
    mine.obs = frame.obs;
    if (frame.image) showFrame(`data:image/jpeg;base64,${frame.image}`, false);
    const outcome = frame.obs.outcome;
    const step = frame.server_timing?.total_ms;
    setStatus(`tick ${frame.obs.tick}, ${outcome.status}${outcome.reason ? ` (${outcome.reason})` : ""}`
      + (step ? `, ${step.toFixed(0)} ms per frame` : ""));
    if (frames % GRAPH_EVERY === 1) guard(() => refreshGraph(mine.id))();
  } else if (frame.type === "hold") {
    mine.inFlight = false;
    setStatus(`held at tick ${frame.tick}: ${frame.reason}`);
  }
}

async function onClosed(mine, event, opened) {
  if (mine !== live) return; // a stream we replaced or closed ourselves
  stopTimer();
  mine.socket = null;
  if (event.code === 4004) {
    setStatus("the session was deleted");
    setSession(null, false);
    live = null;
    return;
  }
  if (event.code === 4000) {
    setStatus("another client took the session over");
    return;
  }
  setStatus(`stream closed (${event.code})`);
  if (!opened) await getJson(`/v1/sim/sessions/${mine.id}`); // says why the handshake failed
  if (event.code !== 1000) throw closeProblem(event, "The simulator stream");
}

/** Hold the arm where it is tracking and ask for a frame (one tick of simulated time). */
function command() {
  const mine = live;
  if (!mine || !mine.obs || !mine.meta || mine.inFlight) return;
  const obs = mine.obs;
  const targets = obs.arm_target?.length ? obs.arm_target : obs.qpos;
  const action = [...targets, obs.gripper].slice(0, mine.meta.action_dim);
  while (action.length < mine.meta.action_dim) action.push(0);
  if (sendJson(mine.socket, { seq: mine.seq, action, render: "scene" })) {
    mine.seq += 1;
    mine.inFlight = true;
  }
}

async function reset() {
  const mine = live;
  if (!mine) return;
  await postJson(`/v1/sim/sessions/${mine.id}/reset`, {});
  // The targets are the reset state's: hold those, not the ones before the reset.
  mine.obs = await getJson(`/v1/sim/sessions/${mine.id}/state`);
  mine.inFlight = false;
  setStatus(`reset at tick ${mine.obs.tick}`);
  await refreshGraph(mine.id);
}

async function close() {
  await stopDriving(true);
  setStatus("closed");
}

async function stopDriving(deleteSession) {
  const mine = live;
  live = null;
  stopTimer();
  if (!mine) return;
  closeSocket(mine.socket);
  setSession(null, false);
  if (deleteSession) await remove(`/v1/sim/sessions/${mine.id}`);
}

async function watch(id) {
  if (!/^[0-9a-f]{32}$/.test(id)) {
    showError({ title: "Not a session id", detail: "a simulator session id is 32 hex digits" });
    return;
  }
  await stopDriving(false);
  const session = await getJson(`/v1/sim/sessions/${id}`);
  watched = { id, busy: false };
  resetFrames();
  setSession(id, false);
  ui.instruction.textContent = session.config.instruction;
  noteTask(id, session.task);
  setStatus(`watching (${session.streaming ? "driven" : "idle"}) at tick ${session.tick}`);
  await refreshGraph(id);
  schedule();
}

function stopWatching() {
  watched = null;
  stopTimer();
}

async function poll() {
  const mine = watched;
  if (!mine || mine.busy) return;
  mine.busy = true;
  try {
    const url = await getBlobUrl(`/v1/sim/sessions/${mine.id}/render`, { format: "jpeg" });
    if (mine !== watched) return URL.revokeObjectURL(url);
    showFrame(url, true);
    const session = await getJson(`/v1/sim/sessions/${mine.id}`);
    const outcome = session.outcome;
    setStatus(`watching: tick ${session.tick}, ${outcome.status}, ${session.streaming ? "driven" : "idle"}`);
    if (frames % GRAPH_EVERY === 1) await refreshGraph(mine.id);
  } catch (error) {
    stopWatching();
    if (error?.status === 404) { // deleted by whoever drove it: nothing went wrong here
      setSession(null, false);
      setStatus("the watched session is gone");
      return;
    }
    setStatus("stopped watching");
    throw error;
  } finally {
    mine.busy = false;
  }
}

async function refreshGraph(id) {
  if (graphless.has(id)) return;
  let graph;
  try {
    graph = await getJson(`/v1/sim/sessions/${id}/scene-graph`, { boxes: "projection" });
  } catch (error) {
    if (error?.status !== 409) throw error;
    graphless.add(id); // a task without one (the persona stage): say so once, ask no more
    ui["scene-graph"].replaceChildren(el("p", { class: "muted", text: `no scene graph: ${error.detail}` }));
    ui["scene-graph"].dataset.nodes = "0";
    return;
  }
  if (id !== (live?.id ?? watched?.id)) return;
  drawGraph(graph);
}

function drawGraph(graph) {
  const nodes = graph.nodes.map((n) => el("li", { class: `node ${n.kind}`, "data-kind": n.kind },
    el("strong", { text: n.name }),
    el("span", { class: "muted", text: ` ${n.kind}${n.state ? `, ${n.state}` : ""}`
      + `${n.visible ? "" : ", occluded"} at (${n.center.join(", ")})` })));
  const relations = graph.relations.map((r) => el("li", { text: `${r.subject} ${r.predicate} ${r.object}` }));
  ui["scene-graph"].replaceChildren(
    el("p", { class: "muted", text: `tick ${graph.tick}, ${graph.camera} camera, boxes by ${graph.box_source}` }),
    el("h3", { text: `Nodes (${graph.nodes.length})` }), el("ul", { class: "nodes" }, nodes),
    el("h3", { text: `Relations (${graph.relations.length})` }), el("ul", { class: "relations" }, relations),
  );
  ui["scene-graph"].dataset.nodes = String(graph.nodes.length);
}
