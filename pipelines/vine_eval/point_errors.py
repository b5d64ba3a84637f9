"""How far the edge geometry's points are from where the edge's object really ended up, on
held-out successful demonstrations: for each edge, the second argument's point (a socket)
and the goal point (the object in the next node), back-projected from the scene graph's
pixel centres onto planes of the given heights, against the object's position at the end
of the edge. This is the error System 1's geometry features carry (camera.py back-projects
onto the table plane, z = 0). `--goal-shifts` adds the goal points as System 1 sees them,
fitted on the training split: on the table plane plus a per-verb shift (FeatureSpec.
goal_shifts alone; rows `goal+shift`), and, as a System 1 trained now sees them, on the
verb's fitted plane plus the shift fitted there (FeatureSpec.goal_planes; rows
`goal+plane`, at the fitted height).

    python -m pipelines.vine_eval.point_errors --task plug_insertion --heights 0 0.03
    python -m pipelines.vine_eval.point_errors --task drawer_packing --goal-shifts
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from services.controller.engine.camera import edge_geometry, pixel_middle, scene_camera
from services.controller.engine.dataset import (
    fit_goal_planes,
    fit_goal_shifts,
    load_demonstrations,
    split_episodes,
)
from services.controller.engine.features import FeatureSpec
from shared.scene_text import node_centers, read_subgoal


def point_errors(
    task: str,
    episodes: Iterable[dict[str, Any]],
    heights: Sequence[float],
    goal_shifts: FeatureSpec | None = None,
    goal_planes: FeatureSpec | None = None,
) -> dict[tuple[str, str, float], list[float]]:
    """(verb, "second" | "goal", height) -> the errors (cm, in the table's plane) of every
    edge with that point whose object was matched; with `goal_shifts` (a spec holding
    them), also (verb, "goal+shift", 0.0): the shifted goal point the features carry; with
    `goal_planes` (a spec holding planes and the shifts on them), (verb, "goal+plane", z)."""
    camera = scene_camera(task)
    errors: dict[tuple[str, str, float], list[float]] = defaultdict(list)
    for episode in episodes:
        keyframes, poses = episode["keyframes"], episode["object_poses"]
        for k, subgoal in enumerate(episode["subgoals"]):
            edge = subgoal["label"]
            args = read_subgoal(edge).args
            node, after = keyframes[k]["text"], keyframes[k + 1]["text"]
            # the features' own matching of the edge's object; its points are redone below
            # on each plane (edge_geometry back-projects onto the table's only)
            geometry = edge_geometry(task, edge, node, after, list(poses[subgoal["start"]]))
            if not args or geometry.argument_object is None:
                continue
            end = poses[min(subgoal["end"], len(poses) - 1)][geometry.argument_object][:2]
            points = {
                "second": node_centers(node).get(args[1]) if len(args) > 1 else None,
                "goal": node_centers(after).get(args[0]),
            }
            verb = read_subgoal(edge).verb
            for kind, spec in (("goal+shift", goal_shifts), ("goal+plane", goal_planes)):
                shift = None if spec is None else spec.goal_shift(verb)
                if spec is None or shift is None or points["goal"] is None:
                    continue
                z = spec.goal_plane(verb)
                point = camera.backproject(pixel_middle(points["goal"]), z)[:2] + shift[:2]
                errors[(verb, kind, z)].append(float(np.linalg.norm(point - end) * 100.0))
            for kind, pixel in points.items():
                if pixel is None:
                    continue
                for z in heights:
                    point = camera.backproject(pixel_middle(pixel), z)[:2]
                    errors[(verb, kind, z)].append(float(np.linalg.norm(point - end) * 100.0))
    return dict(errors)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="plug_insertion")
    parser.add_argument("--data", type=Path, default=Path(".cache/datasets"))
    parser.add_argument("--heights", type=float, nargs="+", default=[0.0])
    parser.add_argument(
        "--goal-shifts", action="store_true", help="also the shifted goal points (fit on train)"
    )
    args = parser.parse_args()
    train, held_out = split_episodes(load_demonstrations(args.data / args.task))
    shifts = planes = None
    if args.goal_shifts:
        shifts = FeatureSpec(goal_shifts=fit_goal_shifts(train))
        fitted = fit_goal_planes(train)
        planes = FeatureSpec(goal_planes=fitted, goal_shifts=fit_goal_shifts(train, planes=fitted))
    successes = [e for e in held_out if e["outcome"]["status"] == "success"]
    print(f"{args.task}: {len(successes)} held-out successful demonstrations")
    print(f"  {'edge':<8}{'point':<11}{'z (m)':>7}{'n':>5}{'p50 (cm)':>10}{'p90 (cm)':>10}")
    found = point_errors(args.task, successes, args.heights, shifts, planes)
    for (verb, kind, z), values in sorted(found.items()):
        print(
            f"  {verb:<8}{kind:<11}{z:>7.3f}{len(values):>5}"
            f"{np.median(values):>10.2f}{np.percentile(values, 90):>10.2f}"
        )


if __name__ == "__main__":
    main()
