"""MASK's decision latency per pose frame, side by side for 1, 4 and 10 people in one run:
the perception engine (cues and curiosity of every person) and the behaviour selection
(refined curiosity, person of interest, transition) on one core, over scripted people's
keypoint streams (COCO-17, noise and dropped frames). Target: 10 people under 2 ms a frame
(30 fps with room to spare).

Then the time to infuse one persona (section 4.3.2: every answer of its behaviour database
scored among the legal labels) on the embedded LLM, started here, or on the server at
--llm-url; --no-infusion skips it.

    .venv/bin/python bench/persona.py [--frames 600] [--persona sloth] [--no-infusion]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import statistics
import time

import numpy as np
from _processes import LOG_DIR, start_app  # (puts the repository on sys.path)

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.behaviour_selection import BehaviourSelector
from services.persona.engine.infuser import PersonaInfuser
from services.persona.engine.perception import PerceptionEngine
from services.persona.engine.presets import BUILTIN_BY_NAME
from services.persona.llm_choices import LLMChoiceModel
from shared.clients.llm import LLMClient
from shared.models.persona import FACES, MOTIONS, RobotState, all_observations
from sim.core.people.behaviours import StreamOptions, pose_stream


def _database() -> BehaviourDatabase:
    states = tuple(
        RobotState(motion=m, face=f) for m, f in zip(MOTIONS[:6], FACES[:6], strict=True)
    )
    observations = all_observations()
    transitions = {
        (s, o): (s + o) % len(states) for s in range(len(states)) for o in range(len(observations))
    }
    return BehaviourDatabase(states, states[0], transitions)


def _frames(people: int, count: int) -> list[tuple[float, dict[int, np.ndarray]]]:
    """`people` people: groups of up to 4 placed side by side, as one stream."""
    options = StreamOptions(duration_s=count / 30.0)
    groups = [min(4, people - k) for k in range(0, people, 4)]
    streams = [
        pose_stream(f"group_of_{n}" if n > 1 else "approach_and_wave", seed=g, options=options)
        for g, n in enumerate(groups)
    ]
    frames = []
    for parts in zip(*streams, strict=True):
        t = parts[0][0]
        merged: dict[int, np.ndarray] = {}
        for g, (_, frame) in enumerate(parts):
            for person, points in frame.items():
                merged[g * 10 + person] = points + np.array([0.0, 1.5 * g, 0.0])
        frames.append((t, merged))
    return frames


async def _infuse(url: str, persona: str) -> tuple[float, int, str]:
    async with LLMClient(url, timeout_s=300) as client:
        infuser = PersonaInfuser(LLMChoiceModel(client, None))
        answers: dict[str, object] = {}
        started = time.perf_counter()
        await infuser.infuse(BUILTIN_BY_NAME[persona].description, answers)
        asked = sum(1 for k in answers if not k.startswith("calibration:"))
        return time.perf_counter() - started, asked, infuser.method or "?"


def infusion(url: str | None, persona: str) -> None:
    process = None
    if url is None:
        process, started = start_app("llm", "services.llm.app:create_app", LOG_DIR, timeout_s=600)
        url = f"{started}/v1"
    try:
        seconds, answers, method = asyncio.run(_infuse(url, persona))
    finally:
        if process is not None:
            process.stop()
    print(f"persona: infusing {persona!r} on {url}")
    print(
        f"  {seconds:.0f} s for {answers} answers "
        f"({seconds / answers * 1000:.0f} ms each, by {method})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=600)
    parser.add_argument("--persona", default="sloth", choices=sorted(BUILTIN_BY_NAME))
    parser.add_argument("--llm-url", default=None)
    parser.add_argument("--no-infusion", action="store_true")
    args = parser.parse_args()
    print(f"persona: decision latency per pose frame, {args.frames} frames, one process")
    print(f"  {'people':>6}{'p50 (ms)':>10}{'p99 (ms)':>10}{'decisions':>11}")
    for people in (1, 4, 10):
        frames = _frames(people, args.frames)
        engine, selector = PerceptionEngine(), BehaviourSelector(_database())
        times, decisions = [], 0
        for t, frame in itertools.islice(frames, args.frames):
            started = time.perf_counter()
            decision = selector.step(t, engine.update(t, "coco17", frame))
            times.append((time.perf_counter() - started) * 1000)
            decisions += decision.changed
        p50, p99 = statistics.median(times), float(np.percentile(times, 99))
        print(f"  {people:>6}{p50:>10.3f}{p99:>10.3f}{decisions:>11}")
    print("  (target: 10 people under 2 ms a frame)")
    if not args.no_infusion:
        infusion(args.llm_url, args.persona)


if __name__ == "__main__":
    main()
