// Persona view (MASK). "Start" opens a persona session (POST /v1/persona/sessions, with
// `drive_sim` a simulated persona robot plays its decisions) and streams the scripted people
// of persona_people.js to it (docs/persona-stream-protocol.md, JSON) at FRAME_HZ. Every
// decision redraws the stage (the person of interest ringed), each person's cues and
// curiosity, and the robot's state with its face.

import { closeProblem, closeSocket, getJson, openSocket, postJson, remove, sendJson } from "./api.js";
import { busy, guard, showError } from "./banner.js";
import { byTestId, el, fmt, openView, setFacts, setOptions } from "./dom.js";
import { colourIndex, drawFace, drawStage } from "./persona_draw.js";
import { peopleAt } from "./persona_people.js";

const FRAME_HZ = 5; // pose frames per second: the service's perception runs on every one
const ui = {};
let personas = [];
let live = null; // {id, socket, seq, t0, timer, frames, people, simSessionId, decisions}

export async function init() {
  for (const name of ["select", "drive-sim", "start", "stop", "status", "stage", "face", "robot", "people"]) {
    ui[name] = byTestId(`persona-${name}`);
  }
  ui.start.addEventListener("click", busy(ui.start, start));
  ui.stop.addEventListener("click", busy(ui.stop, stop));
  drawStage(ui.stage, peopleAt(0), null);
  drawFace(ui.face, "neutral");
  await loadPersonas();
}

export async function onKey() {
  if (!personas.length) await loadPersonas();
}

export function leave() {
  if (live) closeSocket(live.socket);
}

async function loadPersonas() {
  personas = (await getJson("/v1/persona/personas")).data;
  setOptions(ui.select, personas.map((p) => [p.name, `${p.title} (${p.group})`]), "cowardly-lion");
}

async function start() {
  await stop();
  const session = await postJson("/v1/persona/sessions", {
    persona: ui.select.value, drive_sim: ui["drive-sim"].checked,
  });
  live = { id: session.id, socket: null, seq: 0, t0: 0, timer: null, frames: 0, people: {},
    simSessionId: session.sim_session_id, decisions: 0 };
  ui.stage.dataset.frames = "0";
  ui.start.disabled = true;
  ui.stop.disabled = false;
  ui.status.textContent = `session ${session.id}: connecting`;
  showRobot(session.state, null);
  const mine = live;
  mine.socket = openSocket(session.stream_path, {
    query: { encoding: "json" },
    onMessage: (frame) => onFrame(mine, frame),
    onClose: (event, opened) => guard(() => onClosed(mine, event, opened))(),
    onError: showError,
  });
}

function onFrame(mine, frame) {
  if (mine !== live) return;
  if (frame.type === "metadata") {
    mine.seq = frame.last_seq + 1;
    mine.simSessionId = frame.sim_session_id;
    ui.status.textContent = `playing ${frame.persona} (database ${String(frame.version).slice(0, 8)})`;
    showRobot(frame.state, null);
    showWatchButton(frame.sim_session_id);
    mine.t0 = performance.now() / 1000;
    mine.timer = setInterval(guard(() => sendFrame(mine)), 1000 / FRAME_HZ);
  } else if (frame.type === "decision") {
    mine.frames += 1;
    if (frame.changed) mine.decisions += 1;
    ui.stage.dataset.frames = String(mine.frames);
    drawStage(ui.stage, mine.people, frame);
    showRobot(frame.state, frame);
    showPeople(frame);
  } else if (frame.type === "error") {
    showError({ title: "Pose frame refused", detail: `seq ${frame.seq}, ${frame.field}: ${frame.detail}` });
  }
}

function sendFrame(mine) {
  if (mine !== live) return;
  const t = Math.round((performance.now() / 1000 - mine.t0) * 1000) / 1000;
  mine.people = peopleAt(t);
  if (sendJson(mine.socket, { seq: mine.seq, t, layout: "coco17", people: mine.people })) mine.seq += 1;
}

function showRobot(state, decision) {
  drawFace(ui.face, state.face);
  const rows = [["motion", state.motion], ["face", state.face]];
  if (decision) {
    rows.push(["waist yaw", `${fmt((decision.yaw_rad * 180) / Math.PI, 0)}° (variant ${decision.yaw_index})`]);
    rows.push(["attending", decision.person_of_interest ?? "nobody"]);
    rows.push(["frames / changes", `${live?.frames ?? 0} / ${live?.decisions ?? 0}`]);
    if (decision.sim_tick !== null && decision.sim_tick !== undefined) rows.push(["simulator tick", String(decision.sim_tick)]);
    if (decision.sim_error) rows.push(["simulator", decision.sim_error]);
  }
  setFacts(ui.robot, rows);
  ui.robot.dataset.motion = state.motion;
}

function showWatchButton(simSessionId) {
  document.getElementById("persona-watch")?.remove();
  if (!simSessionId) return;
  ui.robot.after(el("button", { type: "button", id: "persona-watch", "data-testid": "persona-watch",
    text: "watch the simulated robot", onclick: () => openView("sim", { sessionId: simSessionId }) }));
}

function showPeople(decision) {
  const ids = Object.keys(decision.people).sort((a, b) => Number(a) - Number(b));
  ui.people.replaceChildren(...ids.map((id) => {
    const person = decision.people[id];
    const cues = person.cues;
    const focus = decision.person_of_interest === id;
    const card = el("div", { class: `person${focus ? " focus" : ""}`, "data-person-id": id, "data-focus": String(focus) },
      el("h3", {}, el("span", { class: `swatch c${colourIndex(id)}` }), `person ${id}${focus ? " (person of interest)" : ""}`),
      el("dl", { class: "facts" }));
    setFacts(card.querySelector("dl"), [
      ["hands raised", String(cues.hands)], ["distance", `${cues.distance} (${fmt(person.distance_m)} m)`],
      ["gaze", cues.gaze], ["hand motion", cues.hand_motion], ["approach", cues.approach],
      ["heading", `${fmt((person.heading_rad * 180) / Math.PI, 0)}°`],
      ["curiosity", fmt(person.curiosity)], ["refined curiosity", fmt(person.refined_curiosity)],
    ]);
    return card;
  }));
}

async function onClosed(mine, event, opened) {
  if (mine !== live) return;
  halt(mine);
  ui.status.textContent = `stream closed (${event.code})`;
  if (!opened) await getJson(`/v1/persona/sessions/${mine.id}`); // says why it was refused
  if (event.code !== 1000) throw closeProblem(event, "The persona stream");
}

function halt(mine) {
  if (mine.timer !== null) clearInterval(mine.timer);
  mine.timer = null;
  if (live === mine) live = null;
  ui.start.disabled = false;
  ui.stop.disabled = true;
}

async function stop() {
  const mine = live;
  if (!mine) return;
  halt(mine);
  closeSocket(mine.socket);
  showWatchButton(null);
  ui.status.textContent = "stopped";
  await remove(`/v1/persona/sessions/${mine.id}`);
}
