"""System 1 alone: each held-out successful demonstration's own plan (its edges and the scene
graphs it passed through), executed closed loop on the demonstration's own seed and config.

Planning cannot be the cause of a failure here, so this isolates System 1: per edge it
records how long the edge ran against the demonstration, and which of the relations of the
demonstrated next node hold in the scene when System 1 declared the edge done (a grasp that
closed on air, an insertion that missed the socket). Held-out means the checkpoint's own
split (every 10th episode), never training episodes.

`--planner-nodes DIR` keeps the demonstration's edges but conditions System 1 on the next
nodes a planner's world model writes for them, as the search would (each child predicted
from the previous predicted one, then checked against the edge's learned effects), instead
of the recorded ones. The same edges, seeds and System 1 with either set of nodes separate
a planner's nodes from its choice of edges. Each record says whether the planner trained
on the episode (`planner_held_out`) and how far it wrote each edge's object from the
recorded next node (`node_error_px`, the larger axis).

`--trace FILE` also writes every tick of every episode (the edge under way, the gripper
command, the end effector and the objects' positions) as one JSON line per episode, and
each record names the edge an unfinished run ended in (`ended_in`) and, where the gripper
last opened, the tick, edge and end-effector height (`last_release`): where a can was let
go on the drawer's wall rather than its floor, or a charger above its socket.

    python -m pipelines.vine_eval.demo_plans --task plug_insertion [--limit 11]
    python -m pipelines.vine_eval.demo_plans --task drawer_packing --limit 20 --trace F
    python -m pipelines.vine_eval.demo_plans \
        --planner-nodes .cache/checkpoints/planner/plug_insertion-chain
"""

from __future__ import annotations

import argparse
import asyncio
import json
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from services.controller.engine.checkpoint import LoadedPolicy, load_checkpoint
from services.controller.engine.dataset import (
    demonstration_plan,
    load_demonstrations,
    split_episodes,
)
from services.controller.engine.executor import (
    ExecutionOptions,
    Executor,
    LinkObservation,
    PlanStep,
)
from services.controller.engine.local_link import LocalLink
from services.controller.policy_registry import PolicyRegistry
from services.planner.engine.checkpoint import LoadedPlanner
from services.planner.engine.checkpoint import load_checkpoint as load_planner
from services.planner.engine.data.dataset import read_transitions
from services.planner.engine.data.dataset import split_episodes as planner_split
from services.planner.engine.grammar.child_effects import EFFECT_POLICIES, get_effect_policy
from services.planner.engine.text.sequences import PlanContext
from shared.scene_text import node_centers, normalized_relation_lines, parse_edge
from shared.settings.controller import ControllerSettings
from sim.core.tasks import load_task
from sim.core.tasks.base import ManipulationTask, State


def planner_steps(planner: LoadedPlanner, episode: dict[str, Any], effects: str) -> list[PlanStep]:
    """The demonstration's edges with the planner's chained next nodes: each child from the
    previous child and the edges so far, as `tree_search._expand` writes them."""
    model = planner.search_model()
    policy = get_effect_policy(effects)
    instruction, scene = episode["instruction"], episode["keyframes"][0]["text"]
    node = scene
    history: list[str] = []
    steps: list[PlanStep] = []
    for subgoal in episode["subgoals"]:
        edge = subgoal["label"]
        [child] = model.predict_nodes(
            [(PlanContext(instruction, scene, tuple(history)), node, edge)]
        )
        verdict = policy(planner.grammar, edge, node, child)
        node = verdict.scene if verdict.scene is not None else child
        history.append(edge)
        steps.append(PlanStep(edge, node))
    return steps


def node_error_px(edge: str, written: str, recorded: str) -> int | None:
    """How far `written` puts the edge's first argument from `recorded` (larger axis)."""
    parsed = parse_edge(edge)
    if parsed is None or not parsed[1]:
        return None
    name = parsed[1][0]
    wrote, went = node_centers(written).get(name), node_centers(recorded).get(name)
    if wrote is None or went is None:
        return None
    return max(abs(wrote[0] - went[0]), abs(wrote[1] - went[1]))


class TracingLink(LocalLink):
    """A LocalLink that keeps every tick: the edge under way, the gripper command, the end
    effector and each object's position (m, rounded to 0.1 mm)."""

    def __init__(self, task: ManipulationTask, state: State) -> None:
        super().__init__(task, state)
        self.edge = -1
        self.ticks: list[dict[str, Any]] = []

    async def act(self, actions: np.ndarray) -> LinkObservation:
        observation = self._observation()
        for action in np.asarray(actions, dtype=np.float64):
            if self.state.outcome.done:
                break
            observation = await super().act(action[None])
            obs = self.task.observe(self.state)
            self.ticks.append(
                {
                    "tick": self.state.tick,
                    "edge": self.edge,
                    "gripper": float(action[-1]),
                    "eef": _rounded(obs["eef_pos"]),
                    "objects": {name: _rounded(pose[:3]) for name, pose in obs["objects"].items()},
                }
            )
        return observation


def _rounded(values: Any) -> list[float]:
    return [round(float(v), 4) for v in values]


def last_release(ticks: list[dict[str, Any]], edges: list[str]) -> dict[str, Any] | None:
    """Where the gripper command last went from closed to open: tick, edge, eef height."""
    for before, after in zip(reversed(ticks[:-1]), reversed(ticks[1:]), strict=True):
        if before["gripper"] >= 0.5 > after["gripper"] and after["edge"] >= 0:
            return {"tick": after["tick"], "edge": edges[after["edge"]], "eef_z": after["eef"][2]}
    return None


def run_demo_plan(
    policy: LoadedPolicy,
    episode: dict[str, Any],
    options: ExecutionOptions,
    steps: list[PlanStep] | None = None,
    trace: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Execute `steps` (default: the demonstration's own plan) on the episode's seed; with
    `trace` (a list), append its ticks (TracingLink) to it."""
    task = load_task(episode["task"])
    state = task.reset(int(episode["seed"]), task.config(episode["config"]))
    link = TracingLink(task, state)
    keyframes, subgoals = episode["keyframes"], episode["subgoals"]
    steps = steps or demonstration_plan(episode)
    edges: list[dict[str, Any]] = []
    started = {"tick": 0}

    async def on_event(event: dict[str, Any]) -> None:
        if event["type"] == "edge_started":
            started["tick"] = link.state.tick
            link.edge = event["index"]
        elif event["type"] == "edge_done":
            k = event["index"]
            expected = normalized_relation_lines(keyframes[k + 1]["text"])
            held = expected & normalized_relation_lines(await link.scene())
            demo = subgoals[k]
            edges.append(
                {
                    "edge": event["edge"],
                    "ticks": link.state.tick - started["tick"],
                    "demo_ticks": demo["end"] - demo["start"],
                    "relations_held": f"{len(held)}/{len(expected)}",
                    "missing": sorted(expected - held),
                    "node_error_px": node_error_px(
                        event["edge"], steps[k].next_node, keyframes[k + 1]["text"]
                    ),
                }
            )

    executor = Executor(policy, link, replace(options, seed=int(episode["seed"])), on_event)
    report = asyncio.run(executor.run(episode["instruction"], steps))
    if trace is not None:
        trace.extend(link.ticks)
    labels = [step.edge for step in steps]
    return {
        "index": episode["index"],
        "config": episode["config"],
        "seed": episode["seed"],
        "execution": report.status,
        "outcome": link.state.outcome.status,
        "reason": link.state.outcome.reason or report.reason,
        "ticks": link.state.tick,
        "demo_ticks": len(episode["action"]),
        "edges": edges,
        "ended_in": labels[len(edges)] if len(edges) < len(labels) else None,
        "last_release": last_release(link.ticks, labels),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="plug_insertion")
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--data", type=Path, default=Path(".cache/datasets"))
    parser.add_argument("--limit", type=int, default=11)
    parser.add_argument("--kappa", type=float, default=0.5)
    parser.add_argument(
        "--no-verify", action="store_true", help="accept p_done without the scene's say-so"
    )
    parser.add_argument("--noise-scale", type=float, default=0.3, help="sigma0 of the flow")
    parser.add_argument("--execute-steps", type=int, default=8, help="actions run per chunk")
    parser.add_argument("--flow-steps", type=int, default=10, help="Euler steps of the flow")
    parser.add_argument("--config", default=None, help="only episodes of this config")
    parser.add_argument("--out", type=Path, default=None, help="JSONL of the records")
    parser.add_argument(
        "--trace", type=Path, default=None, help="JSONL of every episode's ticks (TracingLink)"
    )
    parser.add_argument(
        "--planner-nodes",
        type=Path,
        default=None,
        help="a planner checkpoint whose world model writes the next nodes",
    )
    parser.add_argument(
        "--effects",
        choices=list(EFFECT_POLICIES),
        default="repair",
        help="what is done with a written node missing its edge's effects (as the search)",
    )
    args = parser.parse_args()
    checkpoint = args.checkpoint
    if checkpoint is None:  # the service's search path: make train's output, then committed
        registry = PolicyRegistry(ControllerSettings().checkpoint_dirs)
        registry.require(args.task, "subgoal")
        checkpoint = registry.folders[(args.task, "subgoal")]
    policy = load_checkpoint(checkpoint)
    _, held_out = split_episodes(load_demonstrations(args.data / args.task))
    held_out = [
        e
        for e in held_out
        if e["outcome"]["status"] == "success" and args.config in (None, e["config"])
    ][: args.limit]
    options = ExecutionOptions(
        kappa_done=args.kappa,
        verify_done=not args.no_verify,
        noise_scale=args.noise_scale,
        execute_steps=args.execute_steps,
        flow_steps=args.flow_steps,
    )
    planner, planner_held = None, set()
    if args.planner_nodes is not None:
        planner = load_planner(args.planner_nodes)
        training = planner.manifest["training"]
        transitions = read_transitions(args.data / args.task / "sys2.jsonl")
        planner_held = {
            t.episode
            for t in planner_split(transitions, training["holdout_fraction"], training["seed"])[1]
        }
    successes = 0
    records: list[dict[str, Any]] = []
    out = args.out.open("w") if args.out else None
    traces = args.trace.open("w") if args.trace else None
    for episode in held_out:
        steps = None if planner is None else planner_steps(planner, episode, args.effects)
        ticks: list[dict[str, Any]] = []
        record = run_demo_plan(policy, episode, options, steps, ticks)
        if traces:
            traces.write(json.dumps({"index": episode["index"], "ticks": ticks}) + "\n")
        record["nodes"] = "recorded" if planner is None else str(args.planner_nodes)
        if planner is not None:
            record["planner_held_out"] = episode["index"] in planner_held
        successes += record["outcome"] == "success"
        records.append(record)
        line = json.dumps(record)
        print(line, flush=True)
        if out:
            out.write(line + "\n")
    print(f"{checkpoint}: {successes}/{len(held_out)} held-out demonstration plans succeeded")
    for (verb, reason), count in failure_phases(records).items():
        print(f"  {count:3d} ended in {verb}: {reason}")


def failure_phases(records: list[dict[str, Any]]) -> dict[tuple[str, str], int]:
    """(verb of the edge a failed run ended in, its reason with tick counts dropped) ->
    how many, most first: which phase of the task System 1 fails in."""
    counts: dict[tuple[str, str], int] = {}
    for record in records:
        if record["outcome"] == "success":
            continue
        ended = record.get("ended_in") or ""
        verb = ended.split("(", 1)[0] if ended else "(every edge done)"
        reason = re.sub(r"edge '.*' not done after \d+ ticks", "stalled", record["reason"])
        counts[(verb, reason)] = counts.get((verb, reason), 0) + 1
    return dict(sorted(counts.items(), key=lambda item: (-item[1], item[0])))


if __name__ == "__main__":
    main()
