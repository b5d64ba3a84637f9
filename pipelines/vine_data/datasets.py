"""The two training sets built from recorded demonstrations.

D_sys2 (the planner, section 3.4.3): one JSON line per subgoal transition
(node_k, edge_k, node_k+1) with the instruction, the edge history and, at the episode's
last transition, its first exit (success or failure), from successes *and* failures.
D_sys1 (the controller, section 3.4.4): every control frame, written as a LeRobotDataset
(see lerobot_format.py) annotated with the active edge, the next node and the done flag.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def sys2_transitions(episode: dict[str, Any]) -> list[dict[str, Any]]:
    keyframes = episode["keyframes"]
    subgoals = episode["subgoals"]
    rows = []
    for k, subgoal in enumerate(subgoals):
        terminal = k == len(subgoals) - 1
        rows.append(
            {
                "episode": episode["index"],
                "step": k,
                "task": episode["task"],
                "config": episode["config"],
                "split": episode["split"],
                "instruction": episode["instruction"],
                "path": episode["path"],
                "history": [s["label"] for s in subgoals[:k]],
                "node": keyframes[k]["text"],
                "edge": subgoal["label"],
                "next_node": keyframes[k + 1]["text"],
                "node_graph": keyframes[k]["graph"],
                "next_node_graph": keyframes[k + 1]["graph"],
                "terminal": terminal,
                "outcome": episode["outcome"]["status"] if terminal else "running",
                "episode_outcome": episode["outcome"]["status"],
            }
        )
    return rows


def write_sys2(path: Path, episodes: Iterable[dict[str, Any]]) -> int:
    path.parent.mkdir(parents=True, exist_ok=True)
    count = 0
    with path.open("w") as f:
        for episode in episodes:
            for row in sys2_transitions(episode):
                f.write(json.dumps(row, separators=(",", ":")) + "\n")
                count += 1
    return count


def read_sys2(path: Path) -> list[dict[str, Any]]:
    with path.open() as f:
        return [json.loads(line) for line in f if line.strip()]
