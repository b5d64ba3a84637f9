"""Closed-loop execution of a plan by System 1 (section 3.4.4, inference), over any robot
link: the simulator's WebSocket stream in the service, the task in-process in evaluation.

For each pair (e_k, n_{k+1}) of the selected plan: read the scene where the edge starts,
then repeatedly sample a chunk, execute its first `execute_steps` actions, and advance
k <- k + 1{p_done >= kappa_done} on the observation that comes back. With replanning on,
the uncertainty monitor (section 3.5.6) watches the within-chunk variance across samples
and, when it trips, asks the replanner for the next best branch of the tree from the current
node. An execution always ends in a reported state with the arm held: completed (every edge
done), success/failure (the episode ended), stalled (an edge ran out of ticks), aborted, or
error (the link failed).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch

from services.controller.engine.checkpoint import NOISE_SCALE, LoadedPolicy
from services.controller.engine.features import Condition, RobotState
from services.controller.engine.subgoal_text import edge_effects
from services.controller.engine.uncertainty import UncertaintyMonitor


@dataclass(frozen=True)
class LinkObservation:
    state: RobotState
    tick: int
    status: str  # running | success | failure (the episode's outcome)
    reason: str = ""


class RobotLink(Protocol):
    async def observe(self) -> LinkObservation: ...

    async def scene(self) -> str:
        """The scene-graph text of the current state."""
        ...

    async def act(self, actions: np.ndarray) -> LinkObservation:
        """Execute (n, 8) actions tick by tick; the observation after the last one."""
        ...

    async def hold(self) -> None:
        """Safe hold: the arm keeps its measured joint positions."""
        ...


@dataclass(frozen=True)
class PlanStep:
    edge: str
    next_node: str  # the planner's predicted scene after the edge ("" for the flat policy)


Replanner = Callable[[int, str], Awaitable[list[PlanStep] | None]]
EventSink = Callable[[dict[str, Any]], Awaitable[None]]


@dataclass(frozen=True)
class ExecutionOptions:
    kappa_done: float = 0.5
    execute_steps: int = 8  # actions of each chunk executed before the next query
    flow_steps: int = 10
    # sigma0 of the executed chunk's Gaussian start: 1 samples the learned distribution;
    # below 1 draws nearer its mode. Held-out plug demonstration plans (demo_plans.py):
    # 5/17 succeeded at 1.0, 8/17 at 0.3, 9/17 at 0 (a gripper that opens on one unlucky
    # sample drops its charger). The uncertainty monitor's samples keep std 1.
    noise_scale: float = NOISE_SCALE
    samples: int = 1  # chunks sampled per query (>= 2 for the uncertainty monitor)
    replan: bool = False
    uncertainty_threshold: float | None = None  # default: the checkpoint's
    patience: int = 2
    max_replans: int = 2
    max_edge_ticks: int = 400
    min_edge_ticks: int = 0  # p_done is not accepted before an edge has run this long
    # p_done is accepted only once the scene shows the edge's effects on its object as the
    # next node predicts them (`gripper grasped x`, `x inside strip socket 0`): a head that
    # fires on a state it never saw would otherwise move on from a grasp that closed on air.
    verify_done: bool = True
    settle_ticks: int = 15  # held after the last edge, so the physics can judge the outcome
    seed: int = 0  # of the flow's start noise: the same seed, scene and plan -> the same run


@dataclass
class ExecutionReport:
    status: str  # completed | success | failure | stalled | aborted | error
    reason: str
    edges_done: list[str] = field(default_factory=list)
    ticks: int = 0
    queries: int = 0
    replans: int = 0
    query_ms: list[float] = field(default_factory=list)
    outcome: str = "running"  # the episode's outcome at the end
    unverified_dones: int = 0  # p_done >= kappa while the scene did not show the effects


async def _no_events(event: dict[str, Any]) -> None:
    return None


class Executor:
    def __init__(
        self,
        policy: LoadedPolicy,
        link: RobotLink,
        options: ExecutionOptions | None = None,
        events: EventSink | None = None,
        replanner: Replanner | None = None,
    ) -> None:
        self.policy = policy
        self.link = link
        self.options = options or ExecutionOptions()
        self.events = events or _no_events
        self.replanner = replanner
        self.abort_requested = asyncio.Event()
        self.generator = torch.Generator().manual_seed(self.options.seed)

    def abort(self) -> None:
        self.abort_requested.set()

    async def run(self, instruction: str, steps: Sequence[PlanStep]) -> ExecutionReport:
        report = ExecutionReport(status="running", reason="")
        try:
            await self._run(instruction, list(steps), report)
        except asyncio.CancelledError:
            report.status, report.reason = "aborted", "cancelled"
            await self._hold_quietly()
            raise
        except Exception as exc:  # the link failed: report it, hold if we still can
            report.status, report.reason = "error", f"{type(exc).__name__}: {exc}"
            await self._hold_quietly()
        await self.events({"type": "finished", **_summary(report)})
        return report

    async def _hold_quietly(self) -> None:
        try:
            await self.link.hold()
        except Exception:
            pass

    async def _run(self, instruction: str, steps: list[PlanStep], report: ExecutionReport) -> None:
        opts = self.options
        threshold = opts.uncertainty_threshold
        if threshold is None:
            threshold = self.policy.uncertainty_threshold
        samples = max(opts.samples, 2) if opts.replan else opts.samples
        observation = await self.link.observe()
        k = 0
        while k < len(steps):
            step = steps[k]
            node = await self.link.scene()
            condition = Condition(instruction, step.edge, node, step.next_node)
            effects = edge_effects(step.edge, node, step.next_node)
            await self.events({"type": "edge_started", "index": k, "edge": step.edge})
            monitor = UncertaintyMonitor(threshold, opts.patience)
            start_tick = observation.tick
            where = self.policy.edge_geometry(condition, observation.state)
            advanced = False
            while not advanced:
                if self.abort_requested.is_set():
                    await self.link.hold()
                    report.status, report.reason = "aborted", "stopped by request"
                    report.ticks = observation.tick
                    return
                began = time.perf_counter()
                state = where.on(observation.state, observation.tick - start_tick)
                prediction = await asyncio.to_thread(
                    self.policy.predict,
                    state,
                    condition,
                    samples=samples,
                    steps=opts.flow_steps,
                    noise_scale=opts.noise_scale,
                    generator=self.generator,
                )
                report.query_ms.append((time.perf_counter() - began) * 1000)
                report.queries += 1
                observation = await self.link.act(prediction.actions[: opts.execute_steps])
                report.ticks = observation.tick
                if observation.status != "running":
                    report.outcome = observation.status
                    report.status, report.reason = observation.status, observation.reason
                    await self.link.hold()
                    return
                state = where.on(observation.state, observation.tick - start_tick)
                p_done = await asyncio.to_thread(self.policy.done_probability, state, condition)
                await self.events(
                    {
                        "type": "chunk",
                        "index": k,
                        "tick": observation.tick,
                        "p_done": round(p_done, 4),
                        "variance": round(prediction.variance, 5),
                    }
                )
                ran = observation.tick - start_tick
                if p_done >= opts.kappa_done and ran >= opts.min_edge_ticks:
                    if not opts.verify_done or effects.hold_in(await self.link.scene()):
                        advanced = True
                        break
                    report.unverified_dones += 1
                if (
                    opts.replan
                    and self.replanner is not None
                    and report.replans < opts.max_replans
                    and monitor.update(prediction.variance)
                ):
                    alternative = await self.replanner(k, await self.link.scene())
                    report.replans += 1
                    if alternative:
                        await self.events(
                            {
                                "type": "replanned",
                                "index": k,
                                "variance": round(prediction.variance, 5),
                                "edges": [s.edge for s in alternative],
                            }
                        )
                        steps = steps[:k] + alternative
                        break  # restart edge k of the new branch from the current scene
                if observation.tick - start_tick >= opts.max_edge_ticks:
                    await self.link.hold()
                    report.status = "stalled"
                    report.reason = f"edge {step.edge!r} not done after {opts.max_edge_ticks} ticks"
                    return
            if advanced:
                report.edges_done.append(step.edge)
                await self.events({"type": "edge_done", "index": k, "edge": step.edge})
                k += 1
        await self.link.hold()
        for _ in range(0, opts.settle_ticks, opts.execute_steps):
            observation = await self.link.act(_hold_actions(observation, opts.execute_steps))
            if observation.status != "running":
                break
        report.ticks = observation.tick
        report.outcome = observation.status
        if observation.status == "running":
            report.status, report.reason = "completed", "every edge done; the episode goes on"
        else:
            report.status, report.reason = observation.status, observation.reason


def _hold_actions(observation: LinkObservation, n: int) -> np.ndarray:
    row = np.append(observation.state.qpos, observation.state.gripper)
    return np.repeat(row[None], n, axis=0)


def _summary(report: ExecutionReport) -> dict[str, Any]:
    q = np.asarray(report.query_ms) if report.query_ms else np.zeros(1)
    return {
        "status": report.status,
        "reason": report.reason,
        "outcome": report.outcome,
        "edges_done": report.edges_done,
        "ticks": report.ticks,
        "queries": report.queries,
        "replans": report.replans,
        "unverified_dones": report.unverified_dones,
        "query_ms_p50": round(float(np.percentile(q, 50)), 3),
        "query_ms_p99": round(float(np.percentile(q, 99)), 3),
    }
