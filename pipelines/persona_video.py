"""Render the persona stage to an mp4: the robot's motions and faces with the people in
front of it, as Fig. 4.4 shows them (the emoji on the robot's screen, the motion's name).

`render_trace(ticks, path)` steps the `persona_stage` physics through per-tick (action,
people) pairs (an action is the 20 joint targets and the face index; people map track ids
to 17 x 3 COCO-17 keypoints in the robot frame, or None to leave them as they stand) and
writes one frame per tick at 20 fps. The main plays a scripted behaviour of
`sim.core.people` with a fixed motion sequence from the action library:

    python -m pipelines.persona_video --behaviour approach_and_wave --out persona.mp4

With `--database` it plays a persona's behaviour database instead: the people's frames go
through the same interaction engine as the service's, and its decisions through the motion
queue that drives the simulator's stage:

    python -m pipelines.persona_video --database results/persona-eval/databases/minion.json \
        --behaviour approach_and_wave --seed 3 --out docs/media/persona-minion.mp4
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.interaction import Interaction
from shared.conventions import CONTROL_HZ
from shared.models.persona import FACES
from sim.core.people.behaviours import StreamOptions, pose_stream
from sim.core.persona.action_library import library, yaw_index_for
from sim.core.persona.faces import draw_face
from sim.core.persona.motion_queue import MotionQueue
from sim.core.rendering import FrameRenderer
from sim.core.tasks import load_task

People = Mapping[str | int, np.ndarray]
Tick = tuple[np.ndarray, People | None]
# (motion, face) played in turn by the main, each turned towards the person.
SEQUENCE = (
    ("look around", "neutral"),
    ("wave hand big", "smile"),
    ("attract to come closer", "excited"),
    ("small bow", "yes"),
    ("teasing", "tongue out"),
    ("cross arms", "angry"),
)


def _decorate(frame: np.ndarray, face: int, caption: str) -> np.ndarray:
    """BGR frame with the shown emoji in a corner and a caption under it."""
    bgr = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    height, width = bgr.shape[:2]
    emoji = cv2.cvtColor(cv2.resize(draw_face(FACES[face]), (64, 48)), cv2.COLOR_RGB2BGR)
    bgr[6:54, width - 70 : width - 6] = emoji
    cv2.rectangle(bgr, (0, height - 26), (width, height), (30, 30, 30), -1)
    cv2.putText(
        bgr,
        caption,
        (8, height - 9),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    return bgr


def render_trace(
    ticks: Iterable[Tick],
    path: str | Path,
    *,
    config: str = "cafe",
    size: tuple[int, int] = (320, 240),
    captions: Sequence[str] | None = None,
    camera: str | tuple[str, ...] = "scene",
) -> Path:
    """Step the stage through `ticks` and write them as an mp4 (mp4v, 20 fps); returns the
    path. `captions` (one per tick) label the frames, the face's name by default. Several
    cameras are rendered side by side (each at `size`)."""
    cameras = (camera,) if isinstance(camera, str) else camera
    task = load_task("persona_stage")
    state = task.reset(0, task.config(config))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    width = size[0] * len(cameras)
    writer = cv2.VideoWriter(
        str(out), cv2.VideoWriter.fourcc(*"mp4v"), CONTROL_HZ, (width, size[1])
    )
    renderer = FrameRenderer(max_cached=1)
    try:
        for i, (action, people) in enumerate(tqdm(list(ticks), desc="render", unit="tick")):
            if people is not None:
                fields = task.parse_command_fields({"people": dict(people)})
                state = task.apply_command_fields(state, fields)
            state = task.step(state, np.asarray(action, dtype=np.float64))
            image = np.hstack(
                [asyncio.run(renderer.rgb(state, c, *size)) for c in cameras]  # type: ignore[arg-type]
            )
            face = int(state.gripper)
            caption = captions[i] if captions is not None else FACES[face]
            writer.write(_decorate(image, face, caption))
    finally:
        writer.release()
        renderer.close()
    return out


def _heading(people: Mapping[int, np.ndarray]) -> float:
    """The heading of the nearest person (robot frame), straight ahead with nobody there."""
    if not people:
        return 0.0
    nose = min((p[0] for p in people.values()), key=lambda n: float(np.hypot(n[0], n[1])))
    return math.atan2(float(nose[1]), float(nose[0]))


def scripted_trace(behaviour: str, seed: int = 0) -> tuple[list[Tick], list[str]]:
    """The ticks and captions of `behaviour`'s people with `SEQUENCE` played to them."""
    lib = library()
    duration = 1.0 + sum(len(lib.trajectory(m, 3)) for m, _ in SEQUENCE) / CONTROL_HZ * 1.6
    options = StreamOptions(fps=CONTROL_HZ, duration_s=duration, drop=0.0)
    frames = [people for _, people in pose_stream(behaviour, seed, options)]
    ticks: list[Tick] = []
    captions: list[str] = []
    q = lib.robot.home.copy()
    for motion, face in SEQUENCE:
        now = frames[min(len(ticks), len(frames) - 1)]
        actions = lib.actions(q, motion, yaw_index_for(_heading(now)), FACES.index(face))
        for action in actions:
            people = frames[min(len(ticks), len(frames) - 1)]
            ticks.append((action, {str(t): p for t, p in people.items()}))
            captions.append(f"{motion} / {face}")
        q = actions[-1, :-1]
    return ticks, captions


def persona_trace(
    database: BehaviourDatabase,
    behaviour: str,
    seed: int = 0,
    duration_s: float = 10.0,
    title: str = "",
) -> tuple[list[Tick], list[str]]:
    """The ticks and captions of a persona reacting to `behaviour`'s people: every tick's
    pose frame through the interaction engine the service runs, its decisions through the
    same motion queue that drives the simulator's stage."""
    options = StreamOptions(fps=CONTROL_HZ, duration_s=duration_s)
    interaction = Interaction(database)
    motions = MotionQueue(library())
    ticks: list[Tick] = []
    captions: list[str] = []
    for t, people in pose_stream(behaviour, seed, options):
        decision = interaction.step(t, "coco17", people).decision
        motions.set(decision.state.motion, decision.state.face, decision.yaw_index)
        ticks.append((motions.take(1)[0], {str(k): p for k, p in people.items()}))
        cues = decision.observation
        seen = (
            f"{cues.hands} up, {cues.distance}, {cues.hand_motion}, {cues.approach}"
            if cues
            else "nobody"
        )
        label = f"{title}: " if title else ""
        captions.append(f"{label}{decision.state.motion} / {decision.state.face}  [{seen}]")
    return ticks, captions


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--behaviour", default="approach_and_wave")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", default="cafe")
    parser.add_argument(
        "--database", type=Path, help="a behaviour database (JSON) to play instead of SEQUENCE"
    )
    parser.add_argument("--duration-s", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=Path("persona_stage.mp4"))
    args = parser.parse_args(argv)
    if args.database is not None:
        database = BehaviourDatabase.from_json(json.loads(args.database.read_text()))
        title = args.database.stem
        ticks, captions = persona_trace(database, args.behaviour, args.seed, args.duration_s, title)
        cameras: tuple[str, ...] = ("scene", "front")
    else:
        ticks, captions = scripted_trace(args.behaviour, args.seed)
        cameras = ("scene",)
    path = render_trace(ticks, args.out, config=args.config, captions=captions, camera=cameras)
    print(f"{len(ticks)} ticks -> {path}")


if __name__ == "__main__":
    main()
