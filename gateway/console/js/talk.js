// Talk to the robot. A command is classified by CLARA (POST /v1/clara/classify) against the
// scene of the chosen task and config: the names in a fresh simulator session's scene graph,
// as POST /v1/interactions reads them. The decision shows sigma against the robot's
// threshold, every sample, and the question (ambiguous) or the reason (infeasible); answers
// go to the dialogue session (POST /v1/clara/sessions/{id}/answer). Once clear, "Plan and
// execute" sends the command through POST /v1/interactions and follows its execution live.

import { closeSocket, getBlobUrl, getJson, openSocket, postJson, remove } from "./api.js";
import { busy, guard, showError } from "./banner.js";
import { byTestId, el, fmt, openView, setOptions, svg } from "./dom.js";

const SEED = 0; // the interaction classifies with its seed: the same one gives the same answer
const ui = {};
let tasks = [];
const scenes = new Map(); // "task/config" -> scene object names
let dialogue = null; // {goal, sessionId, answers, label}
let events = null;
let interaction = null; // the interaction followed
const POLL_MS = 2000;
let videoUrl = null;

export async function init() {
  for (const name of ["robot", "task", "config", "samples-n", "command", "send", "decision",
    "objects", "sigma", "samples", "question", "options", "answer", "answer-send", "dialogue", "execute",
    "interaction-status", "links", "video"]) {
    ui[name] = byTestId(`talk-${name}`);
  }
  ui.task.addEventListener("change", () => { fillConfigs(); pickRobot(); });
  document.getElementById("talk-form").addEventListener("submit", (event) => {
    event.preventDefault();
    busy(ui.send, send)();
  });
  document.getElementById("talk-answer-form").addEventListener("submit", (event) => {
    event.preventDefault();
    busy(ui["answer-send"], answer)();
  });
  ui.execute.addEventListener("click", busy(ui.execute, execute));
  await load();
}

export async function onKey() {
  if (!tasks.length) await load();
}

export function leave() {
  const open = events;
  events = null;
  interaction = null;
  closeSocket(open);
}

async function load() {
  const [taskList, robots] = await Promise.all([getJson("/v1/sim/tasks"), getJson("/v1/clara/robots")]);
  // The arm's tasks: the persona stage has no CLARA profile and nothing to plan.
  tasks = taskList.data.filter((t) => t.name !== "persona_stage");
  setOptions(ui.task, tasks.map((t) => t.name));
  setOptions(ui.robot, robots.data.map((r) => [r.name, `${r.name}: ${r.type}`]));
  fillConfigs();
  pickRobot();
}

function fillConfigs() {
  const task = tasks.find((t) => t.name === ui.task.value);
  setOptions(ui.config, task ? task.configs.map((c) => [c.name, `${c.name} (${c.split})`]) : []);
}

function pickRobot() {
  // The built-in profile named after the task describes the arm's skills there.
  if ([...ui.robot.options].some((o) => o.value === ui.task.value)) ui.robot.value = ui.task.value;
}

/** The scene's object names, read once per task and config from a session made for it. */
async function sceneObjects(task, config) {
  const key = `${task}/${config}`;
  if (!scenes.has(key)) {
    const session = await postJson("/v1/sim/sessions", { task, config: config || null, seed: SEED, paced: false });
    try {
      const graph = await getJson(`/v1/sim/sessions/${session.id}/scene-graph`, { boxes: "projection" });
      const names = graph.nodes.filter((n) => n.kind !== "gripper").map((n) => n.name);
      scenes.set(key, [...new Set(names)]);
    } finally {
      await remove(`/v1/sim/sessions/${session.id}`);
    }
  }
  return scenes.get(key);
}

function samplesWanted() {
  const n = Math.round(Number(ui["samples-n"].value));
  return Number.isFinite(n) ? Math.min(Math.max(n, 1), 32) : 10;
}

async function send() {
  const goal = ui.command.value.trim();
  if (!goal) return;
  dialogue = null;
  setAnswering(false);
  ui.execute.disabled = true;
  setInteraction("", "-");
  ui.decision.textContent = "thinking...";
  ui.decision.dataset.decision = "";
  const objects = await sceneObjects(ui.task.value, ui.config.value);
  ui.objects.textContent = `scene: ${objects.join(", ")}`;
  const decision = await postJson("/v1/clara/classify", {
    goal, scene: { objects }, robot: ui.robot.value, samples: samplesWanted(), seed: SEED, session: true,
  }).catch((error) => { ui.decision.textContent = "-"; throw error; });
  dialogue = { goal, sessionId: decision.session_id, answers: [], turns: [] };
  if (decision.question) dialogue.turns = [{ question: decision.question, answer: null }];
  showDecision(decision, decision.label === "ambiguous" && Boolean(decision.session_id));
}

async function answer() {
  const text = ui.answer.value.trim();
  if (!text || !dialogue?.sessionId) return;
  const record = await postJson(`/v1/clara/sessions/${dialogue.sessionId}/answer`, { answer: text });
  ui.answer.value = "";
  dialogue.answers.push(text);
  dialogue.turns = record.turns;
  showDecision(record.last, record.status === "open");
  if (record.status === "gave_up") ui.question.textContent = "The robot gave up asking; rephrase the command.";
}

function showDecision(decision, open) {
  ui.decision.textContent = decision.label;
  ui.decision.dataset.decision = decision.label;
  drawSigma(decision);
  ui.samples.replaceChildren(...decision.samples.map(sampleItem));
  if (decision.label === "ambiguous") ui.question.textContent = decision.question || "(no question)";
  else if (decision.label === "infeasible") {
    ui.question.textContent = decision.explanation || decision.feasibility || "infeasible for this robot";
  } else ui.question.textContent = decision.plan?.length ? `plan: ${decision.plan.join(", ")}` : "clear";
  drawOptions(open ? decision.options || [] : []);
  drawDialogue();
  setAnswering(open);
  ui.execute.disabled = decision.label !== "clear";
}

function sampleItem(sample) {
  const actions = sample.actions.map((a) => `${a.action}(${a.argument})`).join(" ");
  const note = sample.parse_error ? `unparsed: ${sample.parse_error}` : sample.grounded ? "grounded" : "not grounded";
  return el("li", { class: sample.grounded ? "grounded" : "ungrounded" },
    el("code", { text: sample.text.trim() }), el("div", { class: "muted", text: `${actions} (${note})` }));
}

function drawSigma(decision) {
  const { sigma, threshold, samples } = decision;
  const top = Math.max(1, sigma, threshold) * 1.1;
  const x = (v) => 4 + (292 * v) / top;
  const above = sigma > threshold;
  ui.sigma.replaceChildren(
    svg("svg", { viewBox: "0 0 300 34", width: 300, height: 34, class: "sigma-bar", role: "img",
      "aria-label": `sigma ${fmt(sigma, 3)}, threshold ${fmt(threshold, 3)}` },
    svg("rect", { x: 4, y: 8, width: 292, height: 12, class: "track" }),
    svg("rect", { x: 4, y: 8, width: Math.max(1, x(sigma) - 4), height: 12, class: above ? "over" : "under" }),
    svg("line", { x1: x(threshold), x2: x(threshold), y1: 2, y2: 26, class: "threshold" }),
    svg("text", { x: Math.min(x(threshold) + 3, 240), y: 32, class: "tick", text: `threshold ${fmt(threshold, 3)}` })),
    el("div", { text: `sigma ${fmt(sigma, 3)} ${above ? ">" : "<="} threshold ${fmt(threshold, 3)}` }),
    el("div", { class: "muted", text: groundingNote(decision, above) }),
    decision.label !== "clear" && decision.explanation
      ? el("div", { class: "muted", text: `why: ${decision.explanation}` }) : "",
  );
  ui.sigma.dataset.sigma = String(sigma);
  ui.sigma.dataset.threshold = String(threshold);
}

/** CLARA is uncertain above the threshold, and also when fewer than half the samples are
 * grounded (their actions in the robot's set, their arguments in the scene). */
function groundingNote(decision, above) {
  const n = decision.samples.length;
  const grounded = decision.samples.filter((s) => s.grounded).length;
  const unparsed = decision.unparseable ? `, ${decision.unparseable} unparseable` : "";
  const note = `${grounded} of ${n} samples grounded${unparsed}`;
  return !above && decision.label !== "clear" && grounded < n / 2
    ? `${note}: uncertain although sigma is below the threshold` : note;
}

function drawDialogue() {
  const items = [el("li", { class: "user", text: `you: ${dialogue?.goal ?? ""}` })];
  for (const turn of dialogue?.turns ?? []) {
    items.push(el("li", { class: "robot", text: `robot: ${turn.question}` }));
    if (turn.answer) items.push(el("li", { class: "user", text: `you: ${turn.answer}` }));
  }
  ui.dialogue.replaceChildren(...items);
}

// The scene entities a grounded question offers, one button each: a click answers with it.
function drawOptions(options) {
  ui.options.replaceChildren(...options.map((option) => {
    const button = el("button", { type: "button", text: option });
    button.addEventListener("click", () => {
      ui.answer.value = `the ${option}`;
      busy(button, answer)();
    });
    return button;
  }));
}

function setAnswering(open) {
  ui.answer.disabled = !open;
  ui["answer-send"].disabled = !open;
  if (open) ui.answer.focus();
}

function setInteraction(status, text) {
  ui["interaction-status"].dataset.status = status;
  ui["interaction-status"].textContent = text;
}

/** The command as the chain will read it: the goal with the answers that made it clear. */
function clarifiedCommand() {
  const extra = dialogue.answers.length ? ` (${dialogue.answers.join("; ")})` : "";
  return `${dialogue.goal}${extra}`.slice(0, 300);
}

async function execute() {
  if (!dialogue) return;
  const previous = events;
  events = null;
  interaction = null;
  closeSocket(previous);
  ui.links.replaceChildren();
  hideVideo();
  setInteraction("", "planning...");
  const body = {
    command: clarifiedCommand(), task: ui.task.value, config: ui.config.value || null, seed: SEED,
    robot: ui.robot.value, samples: samplesWanted(), variant: "full", replan: false, wait_s: 0,
  };
  const record = await postJson("/v1/interactions", body).catch((error) => {
    setInteraction("", "-");
    throw error;
  });
  interaction = record;
  showInteraction(record);
  if (record.status === "running" && record.execution) follow(record);
  else if (record.status === "executed") await showVideo(record);
}

function showInteraction(record) {
  const words = {
    needs_clarification: `needs clarification: ${record.decision?.question ?? ""}`,
    refused: `refused: ${record.decision?.explanation ?? ""}`,
    failed: `failed: ${record.error ?? ""}`,
  };
  const execution = record.execution;
  setInteraction(record.status, words[record.status]
    || `${record.status}${execution ? `: ${execution.status} ${execution.reason}` : ""}`);
  const links = [];
  if (record.plan) {
    links.push(el("button", { type: "button", text: "open the plan tree",
      onclick: () => openView("plan", { planId: record.plan.id, sessionId: record.session_id }) }));
  }
  if (record.session_id) {
    links.push(el("button", { type: "button", text: "watch the session",
      onclick: () => openView("sim", { sessionId: record.session_id }) }));
  }
  ui.links.replaceChildren(...links);
}

/** The execution's events as the gateway reaches them: an interaction holds the record the
 * controller answered the gateway itself, with the path on the controller. */
function eventsPath(execution) {
  const path = execution.events_path;
  return path.startsWith("/v1/") ? path : `/v1/controller${path}`;
}

function follow(record) {
  const execution = record.execution;
  let edges = execution.edges;
  let done = 0;
  const mine = openSocket(eventsPath(execution), {
    onMessage: (event) => {
      if (event.type === "edge_started") {
        ui["interaction-status"].textContent = `running edge ${event.index + 1}/${edges.length}: ${event.edge}`;
      } else if (event.type === "edge_done") done += 1;
      else if (event.type === "replanned") edges = edges.slice(0, event.index).concat(event.edges);
      else if (event.type === "finished") {
        const text = `executed: ${event.status}${event.reason ? ` (${event.reason})` : ""}, ${done} edges done`;
        setInteraction("executed", text);
      }
    },
    onClose: (_event, opened) => {
      if (mine !== events) return;
      events = null;
      guard(() => finish(record, opened))();
    },
    onError: showError,
  });
  events = mine;
}

async function finish(record, opened) {
  let execution = await getJson(`/v1/controller/executions/${record.execution.id}`);
  // No events (the socket was refused or broke off): poll the record until it ends.
  while (execution.status === "running" && events === null && interaction === record) {
    setInteraction("running", `running (events ${opened ? "ended" : "unavailable"}); ${execution.edges_done.length} edges done`);
    await new Promise((resolve) => setTimeout(resolve, POLL_MS));
    execution = await getJson(`/v1/controller/executions/${record.execution.id}`);
  }
  if (interaction !== record) return;
  setInteraction("executed", `executed: ${execution.status}${execution.reason ? ` (${execution.reason})` : ""}`);
  await showVideo(record);
}

async function showVideo(record) {
  if (!record.video_path) return;
  const url = await getBlobUrl(record.video_path);
  hideVideo();
  videoUrl = url;
  ui.video.src = url;
  ui.video.hidden = false;
}

function hideVideo() {
  ui.video.hidden = true;
  ui.video.removeAttribute("src");
  if (videoUrl) URL.revokeObjectURL(videoUrl);
  videoUrl = null;
}
