"""Takeovers: System 1's own rollouts, finished by the scripted operator (DAgger-style data).

A policy cloned from demonstrations only ever saw the operator's states; in closed loop
its small errors compound into states no demonstration passed through (a charger held
a centimetre off, a grasp closing beside the can), and it has no example of what to do
there. Noise-injected demonstrations (DART, `make data --noisy`) cover the operator's
own neighbourhood; these cover the policy's: System 1 executes a training
demonstration's own plan (its seed, config and scene graphs) until a takeover tick,
then the scripted operator takes the robot from wherever the policy left it, finishes
the edge the policy was on and the rest of the plan, and its ticks are recorded as a
demonstration (the format of pipelines/vine_data/episode.py) that starts mid-episode.

The takeover tick is drawn uniformly over the demonstration's length (x1.2); a rollout
that ends before it (a failure, a stalled edge, every edge called done without success)
is run again and taken over within the `NEAR_END_TICKS` before it ended, where the
correction matters most; one that succeeded first gives no takeover. The recorded
episode's first edge began before its first frame (`first_tick`, and a negative subgoal
start), so the edge's progress feature is what System 1 saw there. Training reads only
the successful ones, as for every demonstration. Source episodes are training
demonstrations only (never the held-out tenth, never an evaluation seed), so held-out
metrics stay held out.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipelines.vine_data.episode import TickRecorder, keyframe
from services.controller.engine.checkpoint import LoadedPolicy
from services.controller.engine.dataset import demonstration_plan
from services.controller.engine.executor import (
    ExecutionOptions,
    ExecutionReport,
    Executor,
    LinkObservation,
)
from services.controller.engine.local_link import LocalLink
from sim.core.scripted.scripts import script_for
from sim.core.scripted.steps import run_steps
from sim.core.scripted.teleop import OperatorStyle, Teleoperator
from sim.core.tasks import load_task
from sim.core.tasks.base import ManipulationTask, State

NEAR_END_TICKS = 60
MIN_TAKEOVER_TICK = 8


class TakeoverReached(Exception):
    """The rollout reached its takeover tick: the executor stops there (and holds nothing)."""


class CappedLink(LocalLink):
    """A local link that executes up to `cap` ticks and then refuses to act, leaving the
    state exactly as the policy left it (no safe hold: the operator takes over)."""

    def __init__(self, task: ManipulationTask, state: State, cap: int | None) -> None:
        super().__init__(task, state)
        self.cap = cap

    async def act(self, actions: np.ndarray) -> LinkObservation:
        for action in np.asarray(actions, dtype=np.float64):
            if self.cap is not None and self.state.tick >= self.cap:
                raise TakeoverReached(self.state.tick)
            if self.state.outcome.done:
                break
            self.state = self.task.step(self.state, action)
        return self._observation()

    async def hold(self) -> None:
        if self.cap is None:
            await super().hold()


@dataclass
class Rollout:
    report: ExecutionReport
    link: CappedLink
    edge_index: int  # the edge under way at the end
    edge_start_tick: int
    edge_node: str  # the scene-graph text where that edge started (segmentation boxes)
    edge_poses: np.ndarray | None  # the object poses then
    edge_starts: list[int]  # the tick each started edge began at


def rollout(
    policy: LoadedPolicy,
    episode: dict[str, Any],
    options: ExecutionOptions,
    cap: int | None = None,
) -> Rollout:
    """System 1 on a demonstration's own plan, on its seed, stopped at tick `cap`."""
    task = load_task(episode["task"])
    state = task.reset(int(episode["seed"]), task.config(episode["config"]))
    link = CappedLink(task, state, cap)
    keyframes = episode["keyframes"]
    steps = demonstration_plan(episode)
    where: dict[str, Any] = {"index": 0, "tick": 0, "node": keyframes[0]["text"], "poses": None}
    starts: list[int] = []

    async def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "edge_started":
            where["index"], where["tick"] = event["index"], link.state.tick
            where["node"] = await link.scene("segmentation")  # as the demonstrations' keyframes
            where["poses"] = task.object_poses(link.state)
            starts.append(link.state.tick)

    executor = Executor(policy, link, options, on_event)
    report = asyncio.run(executor.run(episode["instruction"], steps))
    return Rollout(
        report,
        link,
        int(where["index"]),
        int(where["tick"]),
        str(where["node"]),
        where["poses"],
        starts,
    )


def _before_it_went_wrong(run: Rollout, rng: np.random.Generator) -> int | None:
    """A tick shortly before a rollout that ended short of success ended; None if it
    succeeded or ended within its first ticks."""
    end = run.link.state.tick
    if run.report.status == "success" or end <= MIN_TAKEOVER_TICK + 1:
        return None
    return int(rng.integers(max(MIN_TAKEOVER_TICK, end - NEAR_END_TICKS), end))


def record_takeover(
    policy: LoadedPolicy,
    episode: dict[str, Any],
    index: int,
    rng: np.random.Generator,
    options: ExecutionOptions,
    style: OperatorStyle,
) -> dict[str, Any] | None:
    """One takeover of a training demonstration's plan; None if there was nothing to take
    over (the rollout ended within its first ticks, or before the drawn tick)."""
    # Drawn over the demonstration's length (a rollout runs about as long, or stalls
    # longer); one that ended before its tick is taken over shortly before it went wrong.
    length = len(episode["action"])
    run = rollout(policy, episode, options, int(rng.integers(MIN_TAKEOVER_TICK, int(1.2 * length))))
    ended: dict[str, Any] | None = None  # the first rollout, when it ended before its tick
    if run.link.state.tick != run.link.cap or run.link.state.outcome.done:
        ended = {
            "status": run.report.status,
            "reason": run.report.reason,
            "ticks": run.link.state.tick,
        }
        retry = _before_it_went_wrong(run, rng)
        if retry is None:
            return None
        run = rollout(policy, episode, options, retry)
    cap = int(run.link.cap or 0)
    task = run.link.task
    state = run.link.state
    if state.outcome.done or state.tick != cap:
        return None  # the episode ended first (the same run as before, so rare)
    script = script_for(task, state, tuple(episode["path"]))
    labels = [s["label"] for s in episode["subgoals"]]
    if script.labels != labels:
        raise ValueError(f"the script's edges {script.labels} are not the plan's {labels}")

    recorder = TickRecorder(task, task.objects(state.config), state)

    k = run.edge_index
    node = {"tick": run.edge_start_tick, "edge": labels[k], "text": run.edge_node}
    keyframes: list[dict[str, Any]] = [node]

    def on_keyframe(now: State, label: str) -> None:
        keyframes.append(keyframe(task, now, label, "segmentation"))

    gripper_before = float(state.gripper)
    op = Teleoperator(task, state, rng, style, recorder, yaw=script.yaw, on_keyframe=on_keyframe)
    run_steps(op, script, first=k, begun=True)
    final = op.state
    if not len(recorder):
        return None
    keyframes.append(keyframe(task, final, None, "segmentation"))
    edges = [labels[k]] + [s.label for s in op.subgoals]
    starts = [run.edge_start_tick - cap] + [s.start - cap for s in op.subgoals]
    ends = [*starts[1:], final.tick - cap]
    return {
        "index": index,
        "task": episode["task"],
        "config": episode["config"],
        "split": episode["split"],
        "instruction": episode["instruction"],
        "path": list(episode["path"]),
        "seed": episode["seed"],
        "operator": episode["operator"],
        "sigma": style.position_sigma,
        "action_noise": style.action_noise,
        "outcome": {
            "status": final.outcome.status,
            "reason": final.outcome.reason,
            "tick": final.tick,
        },
        "objects": recorder.objects,
        **recorder.arrays(),
        "subgoals": [
            {"label": label, "start": s, "end": e}
            for label, s, e in zip(edges, starts, ends, strict=True)
        ],
        "keyframes": keyframes,
        # Frame 0 is tick `first_tick` of the run; the last gripper command before it
        "first_tick": cap,
        "initial_gripper": gripper_before,
        "first_edge_poses": run.edge_poses,
        "takeover": {
            "source_index": int(episode["index"]),
            "edge_index": k,
            "policy_edge_ticks": cap - run.edge_start_tick,
            "rollout_ended": ended,
        },
    }
