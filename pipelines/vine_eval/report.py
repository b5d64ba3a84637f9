"""The evaluation's outputs from its records: `results/vine_eval.json` (task -> split ->
method -> success rate, episodes, mean plan latency), the Table 3.1-style markdown table,
and the K-scaling curve (Fig. 3.8) as a table and a PNG."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pipelines.vine_eval.episodes import METHODS


def _rate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    wins = sum(bool(r["success"]) for r in rows)
    p = wins / n if n else float("nan")
    return {
        "success_rate": round(p, 4),
        "successes": wins,
        "episodes": n,
        "stderr": round(math.sqrt(p * (1 - p) / n), 4) if n else None,
        "mean_plan_latency_s": round(sum(r["plan_latency_s"] for r in rows) / n, 3) if n else None,
        "mean_ticks": round(sum(r["ticks"] for r in rows) / n, 1) if n else None,
        "replans": sum(r.get("replans", 0) for r in rows),
        # where the chain breaks when nothing succeeds: plans reaching <done>, edges executed
        "plans_complete": sum(r.get("plan_complete") is True for r in rows),
        "mean_edges_done": round(sum(len(r.get("edges_done", [])) for r in rows) / n, 2)
        if n
        else None,
    }


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    table: dict[str, dict[str, dict[str, list[dict[str, Any]]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(list))
    )
    curve: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        if r["proposals"] == 3:
            table[r["task"]][r["split"]][r["method"]].append(r)
        if r["task"] == "plug_insertion" and r["split"] == "unseen" and r["method"] == "full":
            curve[r["proposals"]].append(r)
    return {
        "table": {
            task: {
                split: {m: _rate(rows) for m, rows in sorted(methods.items())}
                for split, methods in splits.items()
            }
            for task, splits in table.items()
        },
        "k_curve": [{"K": k, **_rate(rows)} for k, rows in sorted(curve.items())],
    }


def _markdown(summary: dict[str, Any]) -> str:
    lines = [
        "| method | "
        + " | ".join(
            f"{task} {split}" for task, splits in summary["table"].items() for split in splits
        )
        + " |"
    ]
    lines.append("|---" * (1 + sum(len(s) for s in summary["table"].values())) + "|")
    for method in METHODS:
        cells = []
        for splits in summary["table"].values():
            for methods in splits.values():
                m = methods.get(method)
                cells.append(
                    f"{m['success_rate']:.3f} ({m['successes']}/{m['episodes']})" if m else "-"
                )
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| task | split | method | plans complete | mean edges done | mean plan latency (s) |",
        "|---|---|---|---|---|---|",
    ]
    for task, splits in summary["table"].items():
        for split, methods in splits.items():
            for method in METHODS:
                m = methods.get(method)
                if m:
                    lines.append(
                        f"| {task} | {split} | {method} | {m['plans_complete']}/{m['episodes']} "
                        f"| {m['mean_edges_done']} | {m['mean_plan_latency_s']} |"
                    )
    lines += [
        "",
        "| K | success | episodes | plans complete | mean plan latency (s) |",
        "|---|---|---|---|---|",
    ]
    for point in summary["k_curve"]:
        lines.append(
            f"| {point['K']} | {point['success_rate']:.3f} | {point['episodes']} | "
            f"{point['plans_complete']}/{point['episodes']} | {point['mean_plan_latency_s']} |"
        )
    return "\n".join(lines) + "\n"


def _curve_png(points: list[dict[str, Any]], path: Path) -> None:
    if not points:
        return
    w, h, margin = 480, 320, 50
    image = np.full((h, w, 3), 255, np.uint8)
    ks = [p["K"] for p in points]
    latency_max = max(p["mean_plan_latency_s"] or 0 for p in points) or 1.0

    def xy(k: float, fraction: float) -> tuple[int, int]:
        x = margin + (k - min(ks)) / max(1, max(ks) - min(ks)) * (w - 2 * margin)
        return int(x), int(h - margin - fraction * (h - 2 * margin))

    cv2.rectangle(image, (margin, margin), (w - margin, h - margin), (0, 0, 0), 1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    series = [
        ([xy(p["K"], p["success_rate"]) for p in points], (200, 80, 0), "success rate (0..1)"),
        (
            [xy(p["K"], (p["mean_plan_latency_s"] or 0) / latency_max) for p in points],
            (0, 0, 200),
            f"plan latency (0..{latency_max:.1f} s)",
        ),
        (
            [xy(p["K"], p["plans_complete"] / max(1, p["episodes"])) for p in points],
            (0, 150, 0),
            "plans reaching <done> (0..1)",
        ),
    ]
    for i, (pts, colour, label) in enumerate(series):
        cv2.polylines(image, [np.array(pts, np.int32)], False, colour, 2, cv2.LINE_AA)
        for pt in pts:
            cv2.circle(image, pt, 3, colour, -1)
        cv2.putText(image, label, (margin + 5, 20 + 15 * i), font, 0.45, colour, 1, cv2.LINE_AA)
    for k in ks:
        cv2.putText(image, f"K={k}", (xy(k, 0)[0] - 12, h - margin + 18), font, 0.4, (0, 0, 0), 1)
    cv2.imwrite(str(path), image)


def write_results(
    records: list[dict[str, Any]], out: Path, summary_path: Path | None = None
) -> str:
    """The summary JSON (default `<out>/../vine_eval.json`), `<out>/report.md`, the K curve."""
    summary = summarise(records)
    summary_path = summary_path or out.parent / "vine_eval.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    markdown = _markdown(summary)
    (out / "report.md").write_text(markdown)
    _curve_png(summary["k_curve"], out / "k_curve.png")
    return markdown
