// Drawing for the persona view: the stage (people as skeletons seen from behind the robot,
// and a floor map of everyone as dots with the robot's waist yaw) and the robot's face screen,
// one drawing per facial expression of MASK's state space (shared/models/persona.py).

import { COCO_BONES } from "./persona_people.js";
import { svg } from "./dom.js";

const COLOURS = ["#2f6fdb", "#d9822b", "#1f9d74", "#b4469e", "#7a5cc9", "#c23b3b"];
const CAMERA = { back: 1.2, height: 1.35, focal: 300 };

/** A track's colour slot (console.css has a `.swatch.c<slot>` per colour). */
export function colourIndex(trackId) {
  return Math.abs(Number(trackId) || 0) % COLOURS.length;
}

function colourOf(trackId) {
  return COLOURS[colourIndex(trackId)];
}

function project([x, y, z], width, height) {
  const depth = Math.max(x + CAMERA.back, 0.3);
  return [width / 2 - (CAMERA.focal * y) / depth, height * 0.42 - (CAMERA.focal * (z - CAMERA.height)) / depth];
}

function floorLine(ctx, a, b, w, h) {
  const [u0, v0] = project(a, w, h);
  const [u1, v1] = project(b, w, h);
  ctx.moveTo(u0, v0);
  ctx.lineTo(u1, v1);
}

/** The whole stage: `people` {id: keypoints}, `decision` (or null) for cues and yaw. */
export function drawStage(canvas, people, decision) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  ctx.clearRect(0, 0, w, h);
  ctx.fillStyle = "#f4f6f8";
  ctx.fillRect(0, 0, w, h);
  ctx.strokeStyle = "#d5dbe1";
  ctx.lineWidth = 1;
  ctx.beginPath();
  for (let x = 0; x <= 6; x += 1) floorLine(ctx, [x, -3, 0], [x, 3, 0], w, h);
  for (let y = -3; y <= 3; y += 1) floorLine(ctx, [0, y, 0], [6, y, 0], w, h);
  ctx.stroke();
  const order = Object.entries(people).sort(([, a], [, b]) => b[0][0] - a[0][0]); // far first
  for (const [id, keypoints] of order) drawPerson(ctx, id, keypoints, decision?.person_of_interest === id, w, h);
  drawMap(ctx, people, decision, w);
}

function drawPerson(ctx, id, keypoints, focus, w, h) {
  const points = keypoints.map((p) => project(p, w, h));
  ctx.strokeStyle = colourOf(id);
  ctx.lineWidth = focus ? 4 : 2;
  ctx.lineCap = "round";
  ctx.beginPath();
  for (const [a, b] of COCO_BONES) {
    ctx.moveTo(...points[a]);
    ctx.lineTo(...points[b]);
  }
  ctx.stroke();
  const [nu, nv] = points[0];
  ctx.fillStyle = colourOf(id);
  ctx.beginPath();
  ctx.arc(nu, nv - 4, focus ? 9 : 7, 0, 2 * Math.PI);
  ctx.fill();
  ctx.font = "12px system-ui, sans-serif";
  ctx.textAlign = "center";
  ctx.fillStyle = "#1d2733";
  ctx.fillText(focus ? `${id} (attended)` : id, nu, nv - 18);
}

function drawMap(ctx, people, decision, w) {
  const size = 130;
  const x0 = w - size - 8;
  const y0 = 8;
  const scale = size / 6; // 6 m across
  const robot = [x0 + size / 2, y0 + size - 10];
  const at = (p) => [robot[0] - p[1] * scale, robot[1] - p[0] * scale];
  ctx.fillStyle = "rgba(255,255,255,0.9)";
  ctx.strokeStyle = "#9aa6b2";
  ctx.lineWidth = 1;
  ctx.fillRect(x0, y0, size, size);
  ctx.strokeRect(x0, y0, size, size);
  const yaw = decision?.yaw_rad ?? 0;
  ctx.strokeStyle = "#1d2733";
  ctx.beginPath();
  ctx.moveTo(...robot);
  ctx.lineTo(robot[0] - Math.sin(yaw) * 40, robot[1] - Math.cos(yaw) * 40);
  ctx.stroke();
  ctx.fillStyle = "#1d2733";
  ctx.fillRect(robot[0] - 6, robot[1] - 4, 12, 8);
  for (const [id, keypoints] of Object.entries(people)) {
    const [u, v] = at(keypoints[0]);
    ctx.fillStyle = colourOf(id);
    ctx.beginPath();
    ctx.arc(u, v, 5, 0, 2 * Math.PI);
    ctx.fill();
    if (decision?.person_of_interest === id) {
      ctx.strokeStyle = colourOf(id);
      ctx.beginPath();
      ctx.arc(u, v, 9, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }
}

// Eyes, brows and mouth per expression; each an SVG path in the 120 x 90 face screen.
const EYES = {
  round: "M38,34 a6,6 0 1,0 0.1,0 M82,34 a6,6 0 1,0 0.1,0",
  big: "M38,31 a9,9 0 1,0 0.1,0 M82,31 a9,9 0 1,0 0.1,0",
  happy: "M31,38 q7,-9 14,0 M75,38 q7,-9 14,0",
  closed: "M31,36 h14 M75,36 h14",
  down: "M32,40 a6,4 0 1,0 0.1,0 M76,40 a6,4 0 1,0 0.1,0",
};
const FACES = {
  neutral: { eyes: "round", mouth: "M45,64 h30" },
  smile: { eyes: "round", mouth: "M42,60 q18,16 36,0" },
  cry: { eyes: "happy", mouth: "M44,68 q16,-12 32,0", extra: "M36,44 v10 M84,44 v10" },
  angry: { eyes: "round", brows: "M30,22 l16,7 M90,22 l-16,7", mouth: "M44,68 q16,-8 32,0" },
  scared: { eyes: "big", brows: "M30,18 l14,-4 M90,18 l-14,-4", mouth: "M46,66 q4,-4 7,0 q4,4 7,0 q4,-4 7,0 q4,4 7,0" },
  excited: { eyes: "big", mouth: "M40,58 q20,24 40,0 z" },
  "reading book": { eyes: "down", mouth: "M50,62 h20", extra: "M40,70 h40 v14 h-40 z M60,70 v14" },
  confused: { eyes: "round", brows: "M30,24 q8,-6 16,0 M76,20 l14,4", mouth: "M45,64 q5,-5 10,0 q5,5 10,0 q5,-5 10,0" },
  yes: { eyes: "happy", mouth: "M42,58 q18,18 36,0", extra: "M96,62 l5,6 l10,-14" },
  "tongue out": { eyes: "happy", mouth: "M42,60 q18,14 36,0", extra: "M54,66 q6,12 12,0" },
  yawn: { eyes: "closed", mouth: "M60,56 a9,11 0 1,0 0.1,0" },
  "nod head": { eyes: "happy", mouth: "M46,62 q14,10 28,0", extra: "M104,20 v14 m-5,-5 l5,5 l5,-5" },
};

/** Draw `face` (a MASK expression name) into the face screen <svg>. */
export function drawFace(root, face) {
  const parts = FACES[face] || FACES.neutral;
  root.replaceChildren(
    svg("rect", { x: 2, y: 2, width: 116, height: 86, rx: 12, class: "screen" }),
    svg("path", { d: EYES[parts.eyes], class: "feature" }),
    parts.brows ? svg("path", { d: parts.brows, class: "feature" }) : null,
    svg("path", { d: parts.mouth, class: "feature" }),
    parts.extra ? svg("path", { d: parts.extra, class: "feature extra" }) : null,
    svg("title", { text: face || "neutral" }),
  );
  root.dataset.face = face || "";
}
