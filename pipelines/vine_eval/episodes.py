"""One evaluation episode: reset the task on an evaluation seed, plan (unless flat), execute
with System 1 in process, and record the outcome and the timings.

Methods (Table 3.1's rows, a registry): `flat` is the flow-matching policy without System 2,
conditioned on the instruction and the scene it starts in (its fixtures' and objects'
places), run until the episode ends; `flat-blind` its ablation on the instruction only;
`chain`, `tree` and `full` plan with that planner variant and execute with System 1;
`full+replan` adds the uncertainty-triggered switch to the next best branch (3.5.6).
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Any

from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from services.controller.engine.executor import ExecutionOptions, Executor, PlanStep
from services.controller.engine.local_link import LocalLink
from services.controller.engine.replanning import TreeBranches, plan_steps
from services.planner.engine.checkpoint import LoadedPlanner
from services.planner.engine.checkpoint import load_checkpoint as load_planner
from services.planner.engine.search.tree_search import SearchParams, search
from sim.core.tasks import load_task


@dataclass(frozen=True)
class Method:
    name: str
    policy: str  # controller checkpoint: subgoal | flat
    planner: str | None  # planner variant, or None for the flat policy
    replan: bool = False


METHODS = {
    m.name: m
    for m in (
        Method("flat", "flat", None),
        Method("flat-blind", "flat_blind", None),
        Method("chain", "subgoal", "chain"),
        Method("tree", "subgoal", "tree"),
        Method("full", "subgoal", "full"),
        Method("full+replan", "subgoal", "full", replan=True),
    )
}


DRAW_STRIDE = 100_000_000  # above every episode seed, so no two draws share a stream


@dataclass(frozen=True)
class EpisodeSpec:
    task: str
    split: str  # seen | unseen
    config: str
    seed: int
    method: str
    proposals: int = 3  # K: the planner's per-step expansion width
    beam: int = 3
    iterations: int = 8
    fill: bool = True  # SearchParams.fill: dead ends get the filter's consistent edges
    effects: str = "repair"  # SearchParams.effects: a child missing its edge's effects
    selection: str = "q"  # SearchParams.selection: the leaf the plan is traced from
    # Which draw of System 1's noise (the executor's random stream): 0 is seeded with the
    # episode's seed; another draw runs the same scene and plan with other chunks.
    draw: int = 0

    @property
    def key(self) -> str:
        search = f"K{self.proposals}" + ("" if self.fill else "-beam-only")
        search += "" if self.effects == "repair" else f"-effects-{self.effects}"
        search += "" if self.selection == "q" else f"-select-{self.selection}"
        search += f"-draw-{self.draw}" if self.draw else ""
        return f"{self.task}/{self.split}/{self.method}/{search}/{self.config}/{self.seed}"

    @property
    def execution_seed(self) -> int:
        return self.seed + DRAW_STRIDE * self.draw


@cache
def _policy(checkpoints: str, task: str, name: str) -> LoadedPolicy:
    return load_checkpoint(Path(checkpoints) / "controller" / f"{task}-{name}")


@cache
def _planner(checkpoints: str, task: str, variant: str) -> LoadedPlanner:
    return load_planner(Path(checkpoints) / "planner" / f"{task}-{variant}")


def run_episode(spec: EpisodeSpec, checkpoints: Path) -> dict[str, Any]:
    method = METHODS[spec.method]
    task = load_task(spec.task)
    state = task.reset(spec.seed, task.config(spec.config))
    link = LocalLink(task, state)
    policy = _policy(str(checkpoints), spec.task, method.policy)
    record: dict[str, Any] = {"key": spec.key, **spec.__dict__}
    options = ExecutionOptions(replan=method.replan, seed=spec.execution_seed)
    replanner = None
    if method.planner is None:
        steps = [PlanStep("", "")]
        # The flat policy runs until the episode itself ends (goal, failure or time out):
        # its done head, blind to progress, fires within a few hundred ticks on a state
        # that resembles an end, which would stop it long before it could have succeeded.
        options = replace(options, max_edge_ticks=task.max_ticks, min_edge_ticks=task.max_ticks)
        record.update(plan=[], plan_latency_s=0.0, plan_complete=None)
    else:
        planner = _planner(str(checkpoints), spec.task, method.planner)
        scene = link.scene_text("segmentation")  # what the planner was trained on
        params = SearchParams(
            beam=spec.beam,
            proposals=spec.proposals,
            iterations=spec.iterations,
            fill=spec.fill,
            effects=spec.effects,
            selection=spec.selection,
        )
        began = time.perf_counter()
        result = search(
            planner.search_model(),
            planner.grammar,
            state.config.instruction,
            scene,
            variant=method.planner,
            params=params,
        )
        record.update(
            plan=result.edges,
            plan_latency_s=round(time.perf_counter() - began, 3),
            plan_complete=result.complete,
            plan_effects=result.params["effects"],
            plan_nodes_missing_effects=sum(bool(n.effects_missed) for n in result.tree.nodes),
        )
        steps = plan_steps(result.plan)
        if method.replan:
            branches = TreeBranches(result.to_json()["tree"], result.edges)

            async def replanner(k: int, scene_now: str) -> list[PlanStep] | None:
                return branches.next_best(k)

    executor = Executor(policy, link, options, replanner=replanner)
    began = time.perf_counter()
    report = asyncio.run(executor.run(state.config.instruction, steps))
    final = link.state.outcome
    record.update(
        success=final.status == "success",
        outcome=final.status,
        reason=final.reason or report.reason,
        execution=report.status,
        edges_done=report.edges_done,
        ticks=link.state.tick,
        replans=report.replans,
        unverified_dones=report.unverified_dones,
        execution_s=round(time.perf_counter() - began, 2),
    )
    return record


def init_worker(threads: int) -> None:
    """Each evaluation process computes on `threads` cores (the pool holds one per core)."""
    import torch

    torch.set_num_threads(threads)


def run_in_worker(spec: EpisodeSpec, checkpoints: str) -> dict[str, Any]:
    return run_episode(spec, Path(checkpoints))
