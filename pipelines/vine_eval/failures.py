"""Where evaluation episodes fail: in the planner's plan or in System 1's execution of it.

    .venv/bin/python -m pipelines.vine_eval.failures --records results/<run>/records.jsonl \
        [--method full] [--split unseen] [--group config] [--out failures.md]

Each failed episode of a records file (pipelines/vine_eval) gets one cause, found by a
counterfactual rather than read off the execution: the plan is handed to the scripted
operator that recorded the demonstrations (its most precise operator, without noise), from
the same reset. If that operator fails with the plan too, the plan is at fault; if it
succeeds, the plan was good and System 1's execution is.

- planner, `incomplete plan`: the plan does not reach <done>;
- planner, `unscripted plan`: a complete plan no demonstration script writes (sockets out
  of sequence, a charger left out), so no operator can replay it;
- planner, `the operator fails it too`: a demonstrated pattern (an insertion order, a
  drawer strategy) that fails in this scene even when executed precisely;
- System 1, what its execution did: `stalled in <verb>` (an edge not done in time), the
  episode's own failure (`left outside a socket`, `fell off the table`, ...; names left
  out), or `every edge done, no success`.

Flat policies have no plan: every failure is the policy's, by what happened. Grouped by
config by default (each unseen config of plug insertion is one unseen split: novel
placement, strip colour, charger shape).
"""

from __future__ import annotations

import argparse
import json
import re
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipelines.vine_data.plans import OPERATOR_SIGMAS, demonstration_paths
from shared.scene_text import read_subgoal
from sim.core.scripted.scripts import run_script, script_for
from sim.core.scripted.teleop import OperatorStyle
from sim.core.tasks import load_task

PLANNER, SYSTEM1, POLICY = "planner", "System 1", "policy"


@dataclass(frozen=True)
class Cause:
    who: str  # planner | System 1 | policy (a flat policy: no plan to blame)
    what: str


def execution_cause(record: dict[str, Any]) -> str:
    """What an execution that failed did, without the episode's names."""
    if record.get("execution") == "stalled":
        plan, done = record.get("plan") or [], record.get("edges_done") or []
        edge = plan[len(done)] if len(done) < len(plan) else ""
        verb = read_subgoal(edge).verb if edge else "the episode"
        return f"stalled in {verb}"
    if record.get("execution") == "completed":
        return "every edge done, no success"
    if record.get("execution") == "error":
        return "error"
    reason = str(record.get("reason", "")) or str(record.get("outcome", ""))
    reason = re.sub(r"^the [a-z ]*?(charger|can|box|bottle|target)\b", "the object", reason)
    return re.sub(r"\d+(\.\d+)?", "N", reason)


def scripted_path(record: dict[str, Any]) -> tuple[str, ...] | None:
    """The demonstration path (an insertion order, a strategy) whose script writes exactly
    the record's plan in its scene; None if none does."""
    task = load_task(record["task"])
    state = task.reset(int(record["seed"]), task.config(record["config"]))
    for path in demonstration_paths(record["task"])(state.config):
        if list(script_for(task, state, path).labels) == list(record["plan"]):
            return path
    return None


def operator_succeeds(record: dict[str, Any], path: tuple[str, ...], runs: int = 2) -> bool:
    """Whether the demonstrations' most precise operator, without noise, succeeds with `path`
    from the record's reset in any of `runs` runs (its timing jitter drawn anew each)."""
    task = load_task(record["task"])
    style = OperatorStyle(position_sigma=OPERATOR_SIGMAS[record["task"]][0], speed_jitter=0.25)
    for run in range(runs):
        state = task.reset(int(record["seed"]), task.config(record["config"]))
        rng = np.random.default_rng([int(record["seed"]), run])
        if run_script(task, state, path, rng, style).state.outcome.status == "success":
            return True
    return False


def failure_cause(record: dict[str, Any], runs: int = 2) -> Cause:
    if not record.get("plan") and record.get("plan_complete") is None:  # a flat policy
        return Cause(POLICY, execution_cause(record))
    if not record.get("plan_complete"):
        return Cause(PLANNER, "incomplete plan")
    path = scripted_path(record)
    if path is None:
        return Cause(PLANNER, "unscripted plan")
    if not operator_succeeds(record, path, runs):
        return Cause(PLANNER, "the operator fails it too")
    return Cause(SYSTEM1, execution_cause(record))


def breakdown(
    records: Iterable[dict[str, Any]], group: str = "config", runs: int = 2
) -> dict[str, Any]:
    """Per group: episodes, successes, failures by (who, what)."""
    groups: dict[str, dict[str, Any]] = defaultdict(
        lambda: {"episodes": 0, "successes": 0, "causes": Counter()}
    )
    for record in records:
        cell = groups[str(record[group])]
        cell["episodes"] += 1
        if record["success"]:
            cell["successes"] += 1
        else:
            cause = failure_cause(record, runs)
            cell["causes"][(cause.who, cause.what)] += 1
    return {
        name: {
            "episodes": cell["episodes"],
            "successes": cell["successes"],
            "failures": [
                {"who": who, "what": what, "episodes": n}
                for (who, what), n in sorted(cell["causes"].items(), key=lambda kv: -kv[1])
            ],
        }
        for name, cell in sorted(groups.items())
    }


def markdown(table: dict[str, Any], title: str) -> str:
    lines = [f"## {title}", "", "| group | episodes | successes | failures: who | what | n |"]
    lines.append("|---|---|---|---|---|---|")
    for name, cell in table.items():
        failures = cell["failures"] or [{"who": "-", "what": "-", "episodes": 0}]
        totals: Counter[str] = Counter()
        for f in cell["failures"]:
            totals[f["who"]] += f["episodes"]
        for i, f in enumerate(failures):
            head = f"| {name} | {cell['episodes']} | {cell['successes']} " if i == 0 else "| | | "
            lines.append(f"{head}| {f['who']} | {f['what']} | {f['episodes']} |")
        if totals:
            split = ", ".join(f"{who} {n}" for who, n in sorted(totals.items()))
            lines.append(f"| | | | **by whom** | {split} | |")
    return "\n".join(lines) + "\n"


def read_records(path: Path, methods: Sequence[str], splits: Sequence[str]) -> list[dict]:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [
        r
        for r in rows
        if (not methods or r["method"] in methods)
        and (not splits or r["split"] in splits)
        and r.get("proposals", 3) == 3
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--records", type=Path, required=True)
    parser.add_argument("--method", nargs="*", default=["full"], help="methods (none: all)")
    parser.add_argument("--split", nargs="*", default=[], help="seen / unseen (none: both)")
    parser.add_argument("--group", default="config", choices=["config", "split", "method"])
    parser.add_argument("--runs", type=int, default=2, help="operator runs per plan")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    records = read_records(args.records, args.method, args.split)
    if not records:
        raise SystemExit(f"no records of {args.method or 'any method'} in {args.records}")
    by_method: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_method[r["method"]].append(r)
    text = ""
    for method, rows in sorted(by_method.items()):
        table = breakdown(rows, args.group, args.runs)
        text += markdown(table, f"{method}: failures by {args.group}") + "\n"
    print(text, end="")
    if args.out is not None:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
