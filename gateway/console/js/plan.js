// The plan tree view. "Plan" opens a simulator session of the task and config and asks the
// planner for a plan from its scene (POST /v1/planner/plans); "Load" reads a plan by id. The
// tree is drawn by plan_tree.js; a click on a node shows its scene graph and numbers.
// "Execute" runs the plan with System 1 (POST /v1/controller/executions) and follows the
// controller's events (WS .../events): edges done and the one running light up along the
// path, and a replan marks the abandoned edge and the branch taken instead.

import { closeProblem, closeSocket, getJson, openSocket, postJson } from "./api.js";
import { busy, guard, showError } from "./banner.js";
import { byTestId, el, fmt, openView, setOptions } from "./dom.js";
import { clearMarks, drawTree, followEdges, markEdge, markNode, pathNodeIds } from "./plan_tree.js";

const ui = {};
let tasks = [];
let plan = null;
let session = null; // {id, task}: the session the plan was made in, to execute it there
let run = null; // the execution followed: {id, socket, path, done, replans}

export async function init() {
  for (const name of ["task", "config", "variant", "instruction", "start", "id", "load",
    "show-rejected", "replan", "execute", "status", "tree", "path", "node-detail"]) {
    ui[name] = byTestId(`plan-${name}`);
  }
  ui.task.addEventListener("change", fillConfigs);
  ui.start.addEventListener("click", busy(ui.start, makePlan));
  ui.load.addEventListener("click", busy(ui.load, () => loadPlan(ui.id.value.trim())));
  ui.execute.addEventListener("click", busy(ui.execute, execute));
  ui["show-rejected"].addEventListener("change", () => redraw());
  await loadTasks();
}

export async function onKey() {
  if (!tasks.length) await loadTasks();
}

/** From another view: show a plan ({planId, sessionId}). */
export async function open(detail) {
  if (!detail.planId) return;
  ui.id.value = detail.planId;
  await loadPlan(detail.planId);
}

export function leave() {
  if (run) closeSocket(run.socket);
}

async function loadTasks() {
  const [taskList, planners] = await Promise.all([getJson("/v1/sim/tasks"), getJson("/v1/planner/planners")]);
  const planned = new Set(planners.data.map((p) => p.task));
  tasks = taskList.data.filter((t) => planned.has(t.name));
  if (!tasks.length) tasks = taskList.data.filter((t) => t.name !== "persona_stage");
  setOptions(ui.task, tasks.map((t) => t.name));
  fillConfigs();
  ui.status.textContent = `planners: ${planners.data.map((p) => `${p.task}-${p.variant}`).join(", ") || "none trained"}`;
}

function fillConfigs() {
  const task = tasks.find((t) => t.name === ui.task.value);
  setOptions(ui.config, task ? task.configs.map((c) => [c.name, `${c.name} (${c.split})`]) : []);
}

function configInstruction() {
  const task = tasks.find((t) => t.name === ui.task.value);
  return task?.configs.find((c) => c.name === ui.config.value)?.instruction || "";
}

async function newSession() {
  const created = await postJson("/v1/sim/sessions", {
    task: ui.task.value, config: ui.config.value || null, seed: 0, paced: false,
  });
  return { id: created.id, task: created.task };
}

async function makePlan() {
  stopFollowing();
  const instruction = ui.instruction.value.trim() || configInstruction();
  ui.status.textContent = "planning...";
  session = await newSession();
  const made = await postJson("/v1/planner/plans", {
    instruction, task: session.task, variant: ui.variant.value, session_id: session.id,
  }).catch((error) => { ui.status.textContent = "no plan"; throw error; });
  show(made);
}

async function loadPlan(id) {
  if (!/^[0-9a-f]{32}$/.test(id)) {
    showError({ title: "Not a plan id", detail: "a plan id is 32 hex digits" });
    return;
  }
  stopFollowing();
  const loaded = await getJson(`/v1/planner/plans/${id}`);
  session = null; // executed in a new session of the chosen config
  if ([...ui.task.options].some((o) => o.value === loaded.task)) {
    ui.task.value = loaded.task;
    fillConfigs();
  }
  show(loaded);
}

function show(made) {
  plan = made;
  ui.id.value = made.id;
  const timing = Object.entries(made.timing_ms || {}).map(([k, v]) => `${k} ${v.toFixed(0)} ms`).join(", ");
  ui.status.textContent = `${made.variant} plan of ${made.edges.length} edges, `
    + `${made.complete ? "complete" : "incomplete"}, Q ${fmt(made.value)}; `
    + `${made.tree.nodes.length} nodes, ${made.tree.rejected.length} rejected; ${timing}`;
  ui["node-detail"].textContent = "click a node";
  ui.execute.disabled = !made.edges.length;
  redraw();
}

function redraw() {
  if (!plan) return;
  const { drawn, rootX } = drawTree(ui.tree, plan, { showRejected: ui["show-rejected"].checked, onSelect: detail });
  ui.tree.dataset.nodes = String(drawn);
  const wrap = ui.tree.parentElement;
  if (wrap && wrap.scrollWidth > wrap.clientWidth) wrap.scrollLeft = Math.max(0, rootX - wrap.clientWidth / 2);
  ui.tree.dataset.progress = String(run?.done ?? 0);
  drawPath();
  if (run) remark();
}

function drawPath() {
  const edges = run?.edges ?? plan.edges;
  ui.path.replaceChildren(...edges.map((edge, i) => {
    const state = !run ? "planned" : i < run.done ? "done" : i === run.active ? "active" : "pending";
    return el("li", { class: state, "data-state": state, text: edge });
  }));
}

function detail(node) {
  const incoming = plan.tree.edges.find((e) => e.child === node.id);
  const rejected = plan.tree.rejected.filter((r) => r.parent === node.id);
  const lines = [
    `node n${node.id} (depth ${node.depth}${node.parent === null ? ", root" : `, parent n${node.parent}`})`,
    `V ${fmt(node.value, 3)}  Q ${fmt(node.q, 3)}  N ${node.visits}`
      + `${node.terminal ? "  terminal" : ""}${node.dead_end ? "  dead end" : ""}`
      + `${node.rank === null || node.rank === undefined ? "" : `  rank ${node.rank}`}`,
  ];
  if (incoming) {
    lines.push(`edge ${incoming.text}: P ${fmt(incoming.probability, 3)}, S ${fmt(incoming.score, 3)} (${incoming.source})`);
  }
  if (node.effects_missed?.length) lines.push("effects missed:", ...node.effects_missed.map((e) => `  ${e}`));
  if (node.corrected?.length) lines.push("corrected:", ...node.corrected.map((e) => `  ${e}`));
  if (rejected.length) lines.push("rejected here:", ...rejected.map((r) => `  ${r.text} (P ${fmt(r.probability)}): ${r.reason}`));
  lines.push("", node.scene);
  ui["node-detail"].textContent = lines.join("\n");
  ui["node-detail"].dataset.nodeId = String(node.id);
}

async function execute() {
  if (!plan) return;
  stopFollowing();
  if (!session || session.task !== plan.task) session = await newSession();
  const execution = await postJson("/v1/controller/executions", {
    session_id: session.id, task: plan.task, instruction: plan.instruction, plan_id: plan.id,
    options: { replan: ui.replan.checked },
  });
  // The next execution needs a session of its own (this one's arm ends where it stops).
  const used = session;
  session = null;
  ui.status.textContent = `executing in session ${used.id}`;
  document.getElementById("plan-watch")?.remove();
  ui.execute.after(el("button", { type: "button", id: "plan-watch", "data-testid": "plan-watch",
    text: "watch the session", onclick: () => openView("sim", { sessionId: used.id }) }));
  run = { id: execution.id, socket: null, path: pathNodeIds(plan), edges: [...execution.edges],
    done: 0, active: 0, replans: [] };
  redraw();
  follow(run, execution.events_path);
}

function follow(mine, path) {
  mine.socket = openSocket(path, {
    onMessage: (event) => onEvent(mine, event),
    onClose: (event, opened) => guard(() => ended(mine, event, opened))(),
    onError: showError,
  });
}

function onEvent(mine, event) {
  if (mine !== run) return;
  if (event.type === "edge_started") {
    mine.active = event.index;
    ui.status.textContent = `edge ${event.index + 1}/${mine.edges.length}: ${event.edge}`;
  } else if (event.type === "edge_done") {
    mine.done = event.index + 1;
  } else if (event.type === "chunk") {
    ui.status.textContent = `edge ${event.index + 1}/${mine.edges.length}: tick ${event.tick}, `
      + `p_done ${fmt(event.p_done)}, variance ${fmt(event.variance, 4)}`;
    return; // frequent; nothing to redraw
  } else if (event.type === "replanned") {
    mine.replans.push({ index: event.index, from: mine.path[event.index], abandoned: mine.path[event.index + 1] });
    const branch = followEdges(plan.tree.edges, mine.path[event.index], event.edges);
    mine.path = mine.path.slice(0, event.index + 1).concat(branch);
    mine.edges = mine.edges.slice(0, event.index).concat(event.edges);
  } else if (event.type === "finished") {
    mine.active = -1;
    ui.status.textContent = `finished: ${event.status}${event.reason ? ` (${event.reason})` : ""}; `
      + `${event.edges_done?.length ?? mine.done} edges done, ${mine.replans.length} replans`;
  }
  ui.tree.dataset.progress = String(mine.done);
  ui.tree.dataset.replans = String(mine.replans.length);
  drawPath();
  remark();
}

/** The execution's progress on the drawing: edges done, the active one, replans. */
function remark() {
  clearMarks(ui.tree);
  const { path, done, active, replans } = run;
  for (let k = 0; k + 1 < path.length; k += 1) {
    if (k < done) markEdge(ui.tree, path[k], path[k + 1], "done");
    else if (k === active) markEdge(ui.tree, path[k], path[k + 1], "active");
  }
  for (const r of replans) {
    if (r.abandoned !== undefined) markEdge(ui.tree, r.from, r.abandoned, "abandoned");
    markNode(ui.tree, r.from, "replanned");
  }
  for (let k = (replans[0]?.index ?? path.length); k + 1 < path.length; k += 1) {
    markEdge(ui.tree, path[k], path[k + 1], "replanned");
  }
}

async function ended(mine, event, opened) {
  if (mine !== run) return;
  mine.socket = null;
  if (!opened || event.code !== 1000) {
    const execution = await getJson(`/v1/controller/executions/${mine.id}`);
    ui.status.textContent = `${execution.status}${execution.reason ? ` (${execution.reason})` : ""}`;
    if (opened) throw closeProblem(event, "The execution's events");
  }
}

function stopFollowing() {
  if (run) closeSocket(run.socket);
  run = null;
}
