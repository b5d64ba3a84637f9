"""Two or more runs of the evaluation side by side, on the commands they share:

    python -m pipelines.clara_eval.compare base=results/clara-eval-base/records.jsonl \\
        adapted=results/clara-eval/records.jsonl --out results/clara-eval/comparison.md

For every classifier its three-way accuracy and for every score its AUROC, each run with
its 95% bootstrap interval over the commands, and the paired difference of each run from
the first (one bootstrap over the shared commands, so the same resample scores both runs);
then the confusion of CLARA + grounding and the automatic checks of questions and reasons.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pipelines.clara_eval.dataset import LABELS
from pipelines.clara_eval.metrics import bootstrap_ci
from pipelines.clara_eval.report import (
    ABLATIONS,
    CLASSIFIERS,
    SCORES,
    classifier_accuracy,
    score_auroc,
    text_checks,
    with_ci,
)

Records = list[dict[str, Any]]
Statistic = Callable[[Records], float]


def load_records(path: Path) -> dict[str, dict[str, Any]]:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["index"]: r for r in rows}


def shared_commands(runs: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    keys = set.intersection(*(set(r) for r in runs.values()))
    return sorted(keys, key=lambda k: (len(k), k))


def _paired(first: Records, other: Records, statistic: Statistic) -> str:
    """other - first, with the interval of one bootstrap over the shared commands."""
    value = statistic(other) - statistic(first)
    low, high = bootstrap_ci(
        lambda idx: statistic([other[i] for i in idx]) - statistic([first[i] for i in idx]),
        len(first),
    )
    if np.isnan(value):
        return "n/a"
    return f"{value:+.3f} [{low:+.2f}, {high:+.2f}]"


def table(
    title: str, rows_by_run: dict[str, Records], statistics: dict[str, Statistic]
) -> list[str]:
    names = list(rows_by_run)
    first = rows_by_run[names[0]]
    header = ["", *names, *(f"{n} - {names[0]}" for n in names[1:])]
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    for label, statistic in statistics.items():
        cells = [with_ci(rows, statistic) for rows in rows_by_run.values()]
        cells += [_paired(first, rows_by_run[n], statistic) for n in names[1:]]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def confusion(rows_by_run: dict[str, Records], key: str = "clara_grounded") -> list[str]:
    lines = [f"### Confusion of {CLASSIFIERS[key]} (rows: truth, columns: predicted)", ""]
    for name, rows in rows_by_run.items():
        lines += [f"{name}:", "", "| | " + " | ".join(LABELS) + " |", "|---" * 4 + "|"]
        for truth in LABELS:
            counts = [
                sum(1 for r in rows if r["label"] == truth and r[key]["label"] == p) for p in LABELS
            ]
            lines.append(f"| {truth} | " + " | ".join(str(c) for c in counts) + " |")
        lines.append("")
    return lines


def comparison(runs: dict[str, dict[str, dict[str, Any]]]) -> str:
    keys = shared_commands(runs)
    rows_by_run = {name: [records[k] for k in keys] for name, records in runs.items()}
    counts = {
        label: sum(1 for k in keys if runs[next(iter(runs))][k]["label"] == label)
        for label in LABELS
    }
    accuracy: dict[str, Statistic] = {
        label: partial(classifier_accuracy, key=key)
        for key, label in CLASSIFIERS.items()
        if all(key in r for rows in rows_by_run.values() for r in rows)
    }
    scores: dict[str, Statistic] = {
        label: partial(score_auroc, score=key)
        for key, label in {
            **SCORES,
            **{k: v for k, v in ABLATIONS.items() if k not in SCORES},
        }.items()
        if all(key in r["scores"] for rows in rows_by_run.values() for r in rows)
    }
    lines = [
        f"{len(keys)} commands shared by every run ("
        + ", ".join(f"{counts[label]} {label}" for label in LABELS)
        + "); intervals: 95% bootstrap over the commands (1000 resamples).",
        "",
        *table("Three-way accuracy", rows_by_run, accuracy),
        *table("AUROC, clear vs uncertain", rows_by_run, scores),
        *confusion(rows_by_run),
    ]
    for name, rows in rows_by_run.items():
        checks = text_checks(rows)
        if checks:
            lines += [checks[1] + f" ({name})", *checks[2:], ""]
    return "\n".join(lines)


def _parse_run(text: str) -> tuple[str, Path]:
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"expected NAME=records.jsonl, got {text!r}")
    return name, Path(path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("runs", nargs="+", type=_parse_run, help="NAME=records.jsonl")
    parser.add_argument("--out", type=Path, default=None, help="write the tables here too")
    args = parser.parse_args(argv)
    if len(args.runs) < 2:
        parser.error("give at least two runs")
    runs = {name: load_records(path) for name, path in args.runs}
    if not shared_commands(runs):
        parser.error("the runs share no command")
    text = comparison(runs)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
