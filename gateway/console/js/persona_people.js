// Scripted people for the persona view: COCO-17 keypoints in the robot frame (metres; x
// forward from the robot, y left, z up), the pose frames a camera would stream
// (docs/persona-stream-protocol.md). One visitor walks up, waves, and leaves; another stands
// aside and raises both hands now and then. Pure functions of time, so the cues they
// should show (approach, waving, hands, gaze, leave) come out the same on every run.

export const COCO_BONES = [
  [0, 1], [0, 2], [1, 3], [2, 4], [5, 6], [5, 7], [7, 9], [6, 8], [8, 10],
  [5, 11], [6, 12], [11, 12], [11, 13], [13, 15], [12, 14], [14, 16],
];

const LOOP_S = 24;

// A standing body in its own frame: [forward, left, up] per COCO-17 joint.
const BODY = [
  [0.1, 0, 1.6], [0.08, 0.035, 1.64], [0.08, -0.035, 1.64], [0, 0.075, 1.62], [0, -0.075, 1.62],
  [0, 0.19, 1.42], [0, -0.19, 1.42], [0, 0.22, 1.12], [0, -0.22, 1.12], [0.02, 0.23, 0.86],
  [0.02, -0.23, 0.86], [0, 0.11, 0.95], [0, -0.11, 0.95], [0, 0.11, 0.52], [0, -0.11, 0.52],
  [0, 0.11, 0.08], [0, -0.11, 0.08],
];

function lerp(a, b, u) {
  return a + (b - a) * Math.min(Math.max(u, 0), 1);
}

/** The body at (x, y) facing `yaw` (0: +x), walking with phase `stride` (0 standing) and
 * with `right`/`left` "down", "wave" (at time t) or "up". */
export function pose({ x, y, yaw, stride = 0, right = "down", left = "down", t = 0 }) {
  const joints = BODY.map((j) => [...j]);
  const swing = 0.18 * Math.sin(stride);
  joints[13][0] += swing; joints[15][0] += swing * 1.4;
  joints[14][0] -= swing; joints[16][0] -= swing * 1.4;
  const raise = (side, how) => {
    const s = side === "left" ? 1 : -1;
    const [elbow, wrist] = side === "left" ? [7, 9] : [8, 10];
    if (how === "down") return;
    const sway = how === "wave" ? 0.12 * Math.sin(t * 9) : 0;
    joints[elbow] = [0.05, s * 0.3, 1.5];
    joints[wrist] = [0.08, s * (0.3 + sway), 1.82];
  };
  raise("right", right);
  raise("left", left);
  const c = Math.cos(yaw);
  const s = Math.sin(yaw);
  return joints.map(([f, l, z]) => [x + f * c - l * s, y + f * s + l * c, z].map((v) => Math.round(v * 1000) / 1000));
}

function facingRobot(x, y) {
  return Math.atan2(-y, -x);
}

function visitor(u) {
  // 0-8 s walk in, 8-14 s stand and wave (9-13 s), 14-21 s walk away, 21-24 s out of view.
  if (u < 8) {
    const x = lerp(4.2, 1.3, u / 8);
    const y = lerp(1.3, 0.3, u / 8);
    return pose({ x, y, yaw: facingRobot(x, y), stride: u * 6 });
  }
  if (u < 14) {
    const waving = u >= 9 && u < 13 ? "wave" : "down";
    return pose({ x: 1.3, y: 0.3, yaw: facingRobot(1.3, 0.3), right: waving, t: u });
  }
  if (u < 21) {
    const x = lerp(1.3, 4.4, (u - 14) / 7);
    const y = lerp(0.3, -1.2, (u - 14) / 7);
    return pose({ x, y, yaw: facingRobot(x, y) + Math.PI, stride: u * 6 });
  }
  return null;
}

function bystander(u) {
  const up = u >= 15 && u < 19 ? "up" : "down";
  return pose({ x: 2.6, y: -1.4, yaw: facingRobot(2.6, -1.4), right: up, left: up });
}

/** The people in view at time `t` (s): {trackId: 17 x 3 keypoints}. */
export function peopleAt(t) {
  const u = t % LOOP_S;
  const people = { 2: bystander(u) };
  const first = visitor(u);
  if (first) people[1] = first;
  return people;
}
