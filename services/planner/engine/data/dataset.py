"""D_sys2 as the planner reads it (section 3.4.3): one transition (n_k, e_k, n_{k+1}) per JSON
line, as `pipelines/vine_data/datasets.py` writes them, grouped back into episodes.

The first-exit labels of section 3.4.3 / App. B come from the last transition of each
episode: entering the goal set G (outcome "success") gives r_k = 1 and term_k = 1, entering
the failure set F (outcome "failure") r_k = 0 and term_k = 1; every other transition
continues (r_k = 0, term_k = 0). Both successful and failed episodes are kept; the Chain and
Tree variants drop the failures (section 3.5, Table 3.1's "Failure Data" column).
"""

from __future__ import annotations

import json
import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from services.planner.engine.text.scene_delta import canonical, scene_delta
from services.planner.engine.text.sequences import PlanContext
from shared.scene_text import DONE_EDGE

EpisodeKey = tuple[str, int]  # (task, episode index): a file may hold several tasks


@dataclass(frozen=True)
class Transition:
    task: str
    episode: int
    step: int
    split: str  # seen | unseen
    instruction: str
    scene: str  # s0: the scene-graph text of the episode's first node
    history: tuple[str, ...]
    node: str
    edge: str
    next_node: str
    terminal: bool
    outcome: str  # success | failure | running
    episode_outcome: str

    @property
    def key(self) -> EpisodeKey:
        return (self.task, self.episode)

    @property
    def reward(self) -> float:
        """The entrance reward r_k = 1{n_{k+1} in G} of App. B."""
        return 1.0 if self.terminal and self.outcome == "success" else 0.0

    @property
    def context(self) -> PlanContext:
        return PlanContext(self.instruction, self.scene, self.history)

    @property
    def next_context(self) -> PlanContext:
        return self.context.then(self.edge)

    @property
    def succeeded(self) -> bool:
        return self.episode_outcome == "success"


def transitions_from_rows(rows: Iterable[dict[str, Any]]) -> list[Transition]:
    """Rows to transitions, each with its episode's s0 (the node of its earliest step)."""
    rows = list(rows)
    first: dict[EpisodeKey, tuple[int, str]] = {}
    for row in rows:
        key = (str(row["task"]), int(row["episode"]))
        if key not in first or row["step"] < first[key][0]:
            first[key] = (int(row["step"]), canonical(str(row["node"])))
    out = []
    for row in rows:
        key = (str(row["task"]), int(row["episode"]))
        if row["edge"] == DONE_EDGE:
            raise ValueError(f"episode {key}: {DONE_EDGE} is reserved for the planner")
        out.append(
            Transition(
                task=key[0],
                episode=key[1],
                step=int(row["step"]),
                split=str(row.get("split", "seen")),
                instruction=str(row["instruction"]),
                scene=first[key][1],
                history=tuple(row.get("history", ())),
                node=canonical(str(row["node"])),
                edge=str(row["edge"]),
                next_node=canonical(str(row["next_node"])),
                terminal=bool(row["terminal"]),
                outcome=str(row["outcome"]),
                episode_outcome=str(row["episode_outcome"]),
            )
        )
    out.sort(key=lambda t: (t.task, t.episode, t.step))
    return out


def read_transitions(path: Path) -> list[Transition]:
    with path.open() as f:
        return transitions_from_rows(json.loads(line) for line in f if line.strip())


def split_episodes(
    transitions: Sequence[Transition], holdout_fraction: float, seed: int
) -> tuple[list[Transition], list[Transition]]:
    """(train, held out) by whole episodes, so no held-out transition shares an episode with
    a trained one. Episodes of the `unseen` split are always held out (section 3.5 tests on
    them); of the seen ones a `holdout_fraction`, drawn with `seed`."""
    if not 0.0 <= holdout_fraction < 1.0:
        raise ValueError(f"holdout_fraction must be in [0, 1), got {holdout_fraction}")
    seen = sorted({t.key for t in transitions if t.split != "unseen"})
    random.Random(seed).shuffle(seen)
    held = set(seen[: round(holdout_fraction * len(seen))])
    held |= {t.key for t in transitions if t.split == "unseen"}
    train = [t for t in transitions if t.key not in held]
    heldout = [t for t in transitions if t.key in held]
    return train, heldout


def successful_only(transitions: Iterable[Transition]) -> list[Transition]:
    return [t for t in transitions if t.succeeded]


def grammar_examples(transitions: Iterable[Transition]) -> list[tuple[str, str, str, bool]]:
    """(edge, scene it left, scene it led to, whether it entered failure): what
    subgoal_grammar learns its forms, preconditions and effects from."""
    return [(t.edge, t.node, t.next_node, t.outcome == "failure") for t in transitions]


def shortest_success(transitions: Iterable[Transition]) -> int:
    """The fewest edges of a successful episode among `transitions` (0 when none is)."""
    lengths: dict[EpisodeKey, int] = {}
    for t in transitions:
        if t.episode_outcome == "success":
            lengths[t.key] = max(lengths.get(t.key, 0), t.step + 1)
    return min(lengths.values(), default=0)


def end_scenes(transitions: Iterable[Transition]) -> tuple[list[str], list[str]]:
    """The first scene of every episode, and the last of every successful one."""
    starts: dict[EpisodeKey, str] = {}
    goals: dict[EpisodeKey, str] = {}
    for t in transitions:
        starts.setdefault(t.key, t.scene)
        if t.terminal and t.outcome == "success":
            goals[t.key] = t.next_node
    return list(starts.values()), list(goals.values())


def text_rows(transitions: Iterable[Transition]) -> list[dict[str, Any]]:
    """The text fields the tokenizer's vocabulary is built from."""
    return [
        {
            "instruction": t.instruction,
            "node": t.node,
            "next_node": t.next_node,
            "delta": scene_delta(t.node, t.next_node),  # what the world model writes
            "edge": t.edge,
        }
        for t in transitions
    ]
