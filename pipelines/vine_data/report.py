"""Per-path success rates of a demonstration set, like Figs. B.1/B.2: a table (markdown and
JSON) and a plotted tree whose nodes are path prefixes, coloured by success (red high, blue
low)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from sim.core.tasks import load_task


def family(episode: dict[str, Any]) -> str:
    params = load_task(episode["task"]).config(episode["config"]).params
    if episode["task"] == "plug_insertion":
        return f"{params['sockets']} sockets, flap {params['flap']}"
    return f"distractor {params['distractor']}, target {params['target']}"


def tree_path(episode: dict[str, Any]) -> tuple[str, ...]:
    if episode["task"] == "drawer_packing":
        params = load_task(episode["task"]).config(episode["config"]).params
        return (params["distractor"], episode["path"][0])
    return tuple(episode["path"])


def path_table(episodes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    cells: dict[tuple[str, str], list[bool]] = defaultdict(list)
    for e in episodes:
        cells[(family(e), " -> ".join(e["path"]))].append(e["outcome"]["status"] == "success")
    return [
        {
            "family": f,
            "path": p,
            "episodes": len(v),
            "successes": int(sum(v)),
            "success_rate": round(float(np.mean(v)), 3),
        }
        for (f, p), v in sorted(cells.items())
    ]


def _colour(rate: float) -> tuple[int, int, int]:
    # BGR: blue (low) to red (high).
    return int(255 * (1 - rate)), 40, int(255 * rate)


def draw_tree(episodes: list[dict[str, Any]], title: str, path: Path) -> None:
    outcomes: dict[tuple[str, ...], list[bool]] = defaultdict(list)
    for e in episodes:
        full = tree_path(e)
        for depth in range(len(full) + 1):
            outcomes[full[:depth]].append(e["outcome"]["status"] == "success")
    leaves = sorted(
        p for p in outcomes if not any(q[: len(p)] == p and len(q) > len(p) for q in outcomes)
    )
    depth = max(len(p) for p in outcomes)
    width, height = max(640, 110 * len(leaves)), 120 + 110 * depth
    image = np.full((height, width, 3), 255, np.uint8)
    x_of: dict[tuple[str, ...], float] = {}
    for i, leaf in enumerate(leaves):
        x_of[leaf] = (i + 0.5) * width / len(leaves)
    for d in range(depth - 1, -1, -1):
        for p in [q for q in outcomes if len(q) == d]:
            children = [x_of[c] for c in x_of if len(c) == d + 1 and c[:d] == p]
            x_of.setdefault(p, float(np.mean(children)) if children else width / 2)
    y = lambda d: 70 + 110 * d  # noqa: E731
    for p, x in x_of.items():
        if p:
            cv2.line(
                image, (int(x_of[p[:-1]]), y(len(p) - 1)), (int(x), y(len(p))), (160, 160, 160), 2
            )
    for p, x in x_of.items():
        rate = float(np.mean(outcomes[p]))
        centre = (int(x), y(len(p)))
        cv2.circle(image, centre, 18, _colour(rate), -1)
        label = p[-1] if p else "start"
        cv2.putText(
            image,
            label[:12],
            (centre[0] - 40, centre[1] - 24),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.42,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        cv2.putText(
            image,
            f"{rate:.2f} ({len(outcomes[p])})",
            (centre[0] - 34, centre[1] + 36),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            (30, 30, 30),
            1,
            cv2.LINE_AA,
        )
    cv2.putText(image, title, (10, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), image)


def write_report(out: Path, episodes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = path_table(episodes)
    (out / "report.json").write_text(json.dumps(rows, indent=2))
    total = len(episodes)
    successes = sum(e["outcome"]["status"] == "success" for e in episodes)
    lines = [
        f"# Demonstrations: {episodes[0]['task']}",
        "",
        f"{total} episodes, {successes} successes ({successes / total:.1%}).",
        "",
        "| family | path | episodes | success rate |",
        "| --- | --- | --- | --- |",
    ]
    lines += [
        f"| {r['family']} | {r['path']} | {r['episodes']} | {r['success_rate']:.2f} |" for r in rows
    ]
    reasons: dict[str, int] = defaultdict(int)
    for e in episodes:
        if e["outcome"]["status"] == "failure":
            reasons[e["outcome"]["reason"].split(" at ")[0]] += 1
    lines += ["", "Failure reasons:", ""] + [
        f"- {r}: {n}" for r, n in sorted(reasons.items(), key=lambda x: -x[1])
    ]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    by_family: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for e in episodes:
        by_family[family(e)].append(e)
    for name, group in by_family.items():
        slug = name.replace(", ", "_").replace(" ", "-")
        draw_tree(group, f"{episodes[0]['task']}: {name}", out / f"tree_{slug}.png")
    return rows
