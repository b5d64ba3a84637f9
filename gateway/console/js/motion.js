// Motion view (MoLaM). "Generate" starts a text-to-motion job (POST /v1/motionlm/generations)
// and follows its stream (docs/motionlm-stream-protocol.md): phase and tokens as the model
// decodes, then the motion it made. A motion (generated, or loaded by id) is fetched as joint
// positions (GET .../download?format=joints: T x P x 22 x 3, SMPL joints, metres, Y up) and
// played on the canvas at its 30 fps, one skeleton per person, with its caption.

import { closeSocket, getJson, openSocket, postJson } from "./api.js";
import { busy, guard, showError } from "./banner.js";
import { byTestId } from "./dom.js";

// SMPL 22-joint parents (docs/motion-representation.md).
export const SMPL_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19];
const HEAD = 15;
const FPS = 30;
const DEFAULT_YAW = 0.5; // radians the camera is turned about the vertical (one person)
const TILT = 0.6; // from side-on to the pair, turned towards a three-quarter view
const COLOURS = ["#2f6fdb", "#d9822b", "#1f9d74", "#b4469e", "#7a5cc9", "#c23b3b"];
const ui = {};
let motion = null; // {id, joints, frames, persons, fit}
let playing = null; // {raf, started, offset}
let job = null; // the generation followed: {id, socket}
let modelTimer = null;
const MODEL_POLL_MS = 5000;

export async function init() {
  for (const name of ["model", "prompt", "duration", "generate", "progress", "progress-text", "id",
    "load", "play", "pause", "canvas", "caption"]) {
    ui[name] = byTestId(`motion-${name}`);
  }
  document.getElementById("motion-form").addEventListener("submit", (event) => {
    event.preventDefault();
    busy(ui.generate, generate)();
  });
  ui.load.addEventListener("click", busy(ui.load, () => load(ui.id.value.trim())));
  ui.play.addEventListener("click", play);
  ui.pause.addEventListener("click", pause);
  ui.canvas.dataset.playing = "false";
  clearCanvas();
  await modelStatus();
}

export const onKey = modelStatus;

export function hide() {
  pause();
}

export function leave() {
  pause();
  if (job) closeSocket(job.socket);
}

async function modelStatus() {
  const model = await getJson("/v1/motionlm/model");
  const info = model.info || {};
  const about = [info.backbone, info.codebook_size && `codebook ${info.codebook_size}`].filter(Boolean).join(", ");
  ui.model.textContent = `model ${model.status}${about ? `: ${about}` : ""}${model.detail ? ` (${model.detail})` : ""}`;
  ui.model.dataset.status = model.status;
  // A checkpoint loads in the background: look again until it is ready (or failed).
  if (model.status === "loading" && modelTimer === null) {
    modelTimer = setTimeout(guard(async () => {
      modelTimer = null;
      await modelStatus();
    }), MODEL_POLL_MS);
  }
}

function setProgress(phase, value, text) {
  ui.progress.value = Math.min(Math.max(value, 0), 1);
  ui.progress.dataset.phase = phase;
  ui["progress-text"].textContent = text;
}

async function generate() {
  const text = ui.prompt.value.trim();
  if (!text) return;
  if (job) closeSocket(job.socket);
  const seconds = Number(ui.duration.value);
  const body = { task: "t2m", text, ...(Number.isFinite(seconds) && seconds > 0 ? { duration_s: seconds } : {}) };
  setProgress("queued", 0, "submitting...");
  const started = await postJson("/v1/motionlm/generations", body).catch((error) => {
    setProgress("", 0, "");
    throw error;
  });
  const mine = { id: started.id, socket: null, maxTokens: started.progress.max_tokens, tokens: 0, text: "" };
  job = mine;
  if (started.status === "done" || started.status === "failed") return finished(mine, started);
  setProgress(started.progress.phase, 0, `${started.status}: job ${started.id}`);
  mine.socket = openSocket(started.links.stream, {
    query: { encoding: "json" },
    onMessage: (frame) => guard(() => onFrame(mine, frame))(),
    onClose: (event) => {
      if (mine === job && !mine.ended && event.code !== 1000) {
        showError({ title: "The generation stream closed", detail: `close code ${event.code} ${event.reason}` });
      }
    },
    onError: showError,
  });
}

async function onFrame(mine, frame) {
  if (mine !== job) return;
  if (frame.type === "metadata") {
    mine.maxTokens = frame.job.progress.max_tokens ?? mine.maxTokens;
  } else if (frame.type === "progress") {
    mine.tokens = frame.tokens;
    mine.text += frame.text || "";
    const share = mine.maxTokens ? frame.tokens / mine.maxTokens : 0;
    setProgress(frame.phase, share, `${frame.phase}: ${frame.tokens}${mine.maxTokens ? ` / ${mine.maxTokens}` : ""} tokens`);
  } else if (frame.type === "done" || frame.type === "failed") {
    mine.ended = true;
    await finished(mine, frame.job);
  }
}

async function finished(mine, finishedJob) {
  if (mine !== job) return;
  if (finishedJob.status === "failed") {
    const error = finishedJob.error || {};
    setProgress("failed", 0, `failed: ${error.kind ?? "error"}`);
    throw { title: `Generation failed (${error.kind ?? "error"})`, detail: error.detail ?? "", status: error.status ?? "" };
  }
  const result = finishedJob.result;
  const ms = result.timing_ms?.total;
  setProgress("done", 1, `done: ${result.tokens.generated} tokens${ms ? ` in ${(ms / 1000).toFixed(1)} s` : ""}`);
  const id = result.motion_ids[0];
  if (id) {
    ui.id.value = id;
    await load(id);
    play();
  }
}

async function load(id) {
  if (!/^[0-9a-f]{32}$/.test(id)) {
    showError({ title: "Not a motion id", detail: "a motion id is 32 hex digits" });
    return;
  }
  pause();
  const [about, array] = await Promise.all([
    getJson(`/v1/motionlm/motions/${id}`),
    getJson(`/v1/motionlm/motions/${id}/download`, { format: "joints" }),
  ]);
  const joints = array.data;
  motion = { id, joints, frames: joints.length, persons: joints[0]?.length ?? 0, fit: fit(joints) };
  ui.canvas.dataset.frames = String(motion.frames);
  ui.canvas.dataset.frame = "0";
  ui.caption.textContent = about.caption
    ? `${about.caption} (${about.persons} people, ${about.duration_s.toFixed(1)} s, ${about.source})`
    : `(no caption) ${about.persons} people, ${about.duration_s.toFixed(1)} s`;
  ui.play.disabled = motion.frames === 0;
  ui.pause.disabled = true;
  drawFrame(0);
}

/** Camera-plane coordinates of a joint: across, up, and depth (for the floor's tilt). */
export function toView([x, y, z], yaw = DEFAULT_YAW) {
  const c = Math.cos(yaw);
  const s = Math.sin(yaw);
  return [x * c - z * s, y, x * s + z * c];
}

/** The camera's yaw: looking across the line between the first two people (their pelvises,
 * averaged over the motion), so they stand side by side rather than one behind the other. */
export function viewYaw(joints) {
  let [dx, dz] = [0, 0];
  for (const frame of joints) {
    if (frame.length < 2) return DEFAULT_YAW;
    dx += frame[1][0][0] - frame[0][0][0];
    dz += frame[1][0][2] - frame[0][0][2];
  }
  return Math.hypot(dx, dz) > 1e-6 ? Math.atan2(-dz, dx) + TILT : DEFAULT_YAW;
}

/** Scale and offsets that fit every frame's joints on the canvas. Pure. */
export function fit(joints, width = 640, height = 400) {
  const yaw = viewYaw(joints);
  let [minU, maxU, minV, maxV] = [Infinity, -Infinity, Infinity, -Infinity];
  let [sumX, sumZ, roots] = [0, 0, 0];
  for (const frame of joints) {
    for (const person of frame) {
      sumX += person[0][0];
      sumZ += person[0][2];
      roots += 1;
      for (const joint of person) {
        const [u, v, d] = toView(joint, yaw);
        const up = v + 0.25 * d;
        minU = Math.min(minU, u); maxU = Math.max(maxU, u);
        minV = Math.min(minV, up, 0); maxV = Math.max(maxV, up);
      }
    }
  }
  if (!Number.isFinite(minU)) return { scale: 100, u0: 0, v0: 0, x0: 0, z0: 0, yaw, width, height };
  const scale = 0.85 * Math.min(width / Math.max(maxU - minU, 0.5), height / Math.max(maxV - minV, 0.5));
  // x0, z0: where the people are on the floor, the middle of its grid.
  return { scale, u0: (minU + maxU) / 2, v0: (minV + maxV) / 2, x0: sumX / roots, z0: sumZ / roots, yaw, width, height };
}

function screen(joint, f) {
  const [u, v, d] = toView(joint, f.yaw);
  return [f.width / 2 + f.scale * (u - f.u0), f.height / 2 - f.scale * (v + 0.25 * d - f.v0)];
}

function clearCanvas() {
  const ctx = ui.canvas.getContext("2d");
  ctx.fillStyle = "#f4f6f8";
  ctx.fillRect(0, 0, ui.canvas.width, ui.canvas.height);
}

function drawFrame(index) {
  if (!motion || !motion.frames) return;
  const ctx = ui.canvas.getContext("2d");
  const f = { ...motion.fit, width: ui.canvas.width, height: ui.canvas.height };
  clearCanvas();
  ctx.strokeStyle = "#d5dbe1";
  ctx.lineWidth = 1;
  ctx.beginPath();
  const { x0, z0 } = f;
  for (let k = -4; k <= 4; k += 1) {
    const a = screen([x0 + k * 0.5, 0, z0 - 2], f); const b = screen([x0 + k * 0.5, 0, z0 + 2], f);
    const c = screen([x0 - 2, 0, z0 + k * 0.5], f); const d = screen([x0 + 2, 0, z0 + k * 0.5], f);
    ctx.moveTo(...a); ctx.lineTo(...b); ctx.moveTo(...c); ctx.lineTo(...d);
  }
  ctx.stroke();
  motion.joints[index].forEach((person, p) => {
    const points = person.map((joint) => screen(joint, f));
    ctx.strokeStyle = COLOURS[p % COLOURS.length];
    ctx.fillStyle = COLOURS[p % COLOURS.length];
    ctx.lineWidth = 3;
    ctx.lineCap = "round";
    ctx.beginPath();
    SMPL_PARENTS.forEach((parent, j) => {
      if (parent < 0) return;
      ctx.moveTo(...points[parent]);
      ctx.lineTo(...points[j]);
    });
    ctx.stroke();
    ctx.beginPath();
    ctx.arc(...points[HEAD], Math.max(4, f.scale * 0.08), 0, 2 * Math.PI);
    ctx.fill();
  });
  ctx.fillStyle = "#1d2733";
  ctx.font = "12px system-ui, sans-serif";
  ctx.fillText(`frame ${index + 1} / ${motion.frames}`, 10, 18);
  ui.canvas.dataset.frame = String(index);
}

function play() {
  if (!motion || !motion.frames || playing) return;
  const offset = Number(ui.canvas.dataset.frame) || 0;
  playing = { raf: 0, started: performance.now(), offset };
  ui.canvas.dataset.playing = "true";
  ui.play.disabled = true;
  ui.pause.disabled = false;
  const step = (now) => {
    if (!playing) return;
    // A frame's timestamp may be a little before the click that started the playback.
    const elapsed = Math.max(0, now - playing.started);
    const index = (playing.offset + Math.floor((elapsed / 1000) * FPS)) % motion.frames;
    try {
      drawFrame(index);
    } catch (error) {
      pause();
      showError(error);
      return;
    }
    playing.raf = requestAnimationFrame(step);
  };
  playing.raf = requestAnimationFrame(step);
}

function pause() {
  if (playing) cancelAnimationFrame(playing.raf);
  playing = null;
  if (!ui.canvas) return;
  ui.canvas.dataset.playing = "false";
  ui.play.disabled = !motion?.frames;
  ui.pause.disabled = true;
}
