"""The evaluation tables (like Table 3.4) and the ROC plot, from the per-command records."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from pipelines.clara_eval.metrics import accuracy, auroc, bootstrap_ci, f1, roc_curve
from pipelines.clara_eval.text_checks import question_names_options, reason_names_missing

SCORES = {
    "entropy": "Entropy",
    "normalised_entropy": "Normalised entropy",
    "semantic_entropy": "Semantic entropy",
    "lexical_similarity": "Lexical similarity",
    "clara_sigma": "CLARA (paper)",
    "clara_sigma_grounded": "CLARA + grounding (ours)",
    "knowno": "KnowNo (1 - top option's p)",
}
ABLATIONS = {
    "clara_sigma_no_prefix": "w/o UAP.",
    "clara_sigma_no_context_sampling": "w/o CS.",
    "clara_sigma": "CLARA",
}
CLASSIFIERS = {
    "inner_monologue": "Inner Monologue (few-shot)",
    "clam": "CLAM (zero-shot)",
    "clara": "CLARA (paper)",
    "clara_grounded": "CLARA + grounding (ours)",
    "knowno": "KnowNo (conformal)",
}
COLOURS = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
]  # RGB


def _robots(records: Sequence[dict[str, Any]]) -> list[str]:
    return sorted({r["robot"] for r in records})


def score_auroc(records: Sequence[dict[str, Any]], score: str) -> float:
    rows = [r for r in records if score in r["scores"]]
    return auroc([r["scores"][score] for r in rows], [r["label"] != "clear" for r in rows])


def _fmt(value: float) -> str:
    return "n/a" if np.isnan(value) else f"{value:.3f}"


def with_ci(records: Sequence[dict[str, Any]], statistic: Any) -> str:
    """The statistic over all records and its 95% bootstrap interval over commands."""
    rows = list(records)
    value = statistic(rows)
    low, high = bootstrap_ci(lambda idx: statistic([rows[i] for i in idx]), len(rows))
    if np.isnan(value) or np.isnan(low):
        return _fmt(value)
    return f"{value:.3f} [{low:.2f}, {high:.2f}]"


def classifier_accuracy(rows: Sequence[dict[str, Any]], key: str) -> float:
    return accuracy([r[key]["label"] for r in rows], [r["label"] for r in rows])


def _names(record: dict[str, Any]) -> list[str]:
    scene = record.get("scene") or {}
    return [n for kind in ("objects", "people", "floorplan") for n in scene.get(kind, [])]


def text_checks(records: Sequence[dict[str, Any]]) -> list[str]:
    """The share of questions offering two scene options (labelled-ambiguous commands asked
    a question) and of reasons naming the missing action or object (labelled-infeasible
    commands given a reason); records without the scene (older runs) are skipped."""
    rows = [r for r in records if "scene" in r]
    if not rows:
        return []
    lines = [
        "### Questions and reasons (automatic checks, pipelines/clara_eval/text_checks.py)",
        "",
        "| | questions naming >= 2 scene options | reasons naming the missing action or object |",
        "|---|---|---|",
    ]
    for key in ("clara", "clara_grounded"):
        asked = [r for r in rows if r["label"] == "ambiguous" and r[key]["question"]]
        good_q = sum(question_names_options(r[key]["question"], _names(r)) for r in asked)
        told = [r for r in rows if r["label"] == "infeasible" and r[key]["explanation"]]
        good_r = sum(
            reason_names_missing(r[key]["explanation"], r["goal"], r["actions"], _names(r))
            for r in told
        )
        q = f"{good_q}/{len(asked)}" + (f" ({good_q / len(asked):.2f})" if asked else "")
        e = f"{good_r}/{len(told)}" + (f" ({good_r / len(told):.2f})" if told else "")
        lines.append(f"| {CLASSIFIERS[key]} | {q} | {e} |")
    return ["", *lines]


def _present(
    records: Sequence[dict[str, Any]], names: dict[str, str], scores: bool
) -> dict[str, str]:
    """The methods every record has (older runs lack the newer ones)."""
    return {
        key: name
        for key, name in names.items()
        if records and all(key in (r["scores"] if scores else r) for r in records)
    }


def tables(
    records: Sequence[dict[str, Any]],
    thresholds: dict[str, Any],
    knowno: dict[str, Any] | None = None,
) -> str:
    robots = _robots(records)
    classifiers = _present(records, CLASSIFIERS, scores=False)
    head = "| | all | " + " | ".join(robots) + " |\n|---|---|" + "---|" * len(robots) + "\n"
    by_robot = {robot: [r for r in records if r["robot"] == robot] for robot in robots}
    lines = [
        f"{len(records)} commands: "
        + ", ".join(
            f"{label} {sum(r['label'] == label for r in records)}"
            for label in ("clear", "ambiguous", "infeasible")
        ),
        "",
        "Column `all`: the value over every command, with its 95% bootstrap interval "
        "(1000 resamples of the commands).",
        "",
        "### Quantification: AUROC, clear vs uncertain (ambiguous + infeasible)",
        "",
        head.rstrip("\n"),
    ]
    for key, name in _present(records, SCORES, scores=True).items():
        whole = with_ci(records, lambda rows, k=key: score_auroc(rows, k))
        cells = [_fmt(score_auroc(by_robot[b], key)) for b in robots]
        lines.append(f"| {name} | {whole} | " + " | ".join(cells) + " |")
    lines += ["", "### Ablation of CLARA's uncertainty (AUROC)", "", head.rstrip("\n")]
    for key, name in ABLATIONS.items():
        if all(key in r["scores"] for r in records):
            whole = with_ci(records, lambda rows, k=key: score_auroc(rows, k))
            cells = [_fmt(score_auroc(by_robot[b], key)) for b in robots]
            lines.append(f"| {name} | {whole} | " + " | ".join(cells) + " |")
    lines += ["", "### Classification: three-way accuracy", "", head.rstrip("\n")]
    for key, name in classifiers.items():
        whole = with_ci(records, lambda rows, k=key: classifier_accuracy(rows, k))
        cells = [_fmt(classifier_accuracy(rows, key)) for rows in by_robot.values()]
        lines.append(f"| {name} | {whole} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "### Question F1 (a question asked = predicted ambiguous; truth = labelled ambiguous)",
        "",
        head.rstrip("\n"),
    ]
    for key, name in classifiers.items():
        scores = [
            f1(
                [r[key]["label"] == "ambiguous" for r in rows],
                [r["label"] == "ambiguous" for r in rows],
            )
            for rows in (records, *by_robot.values())
        ]
        lines.append(f"| {name} | " + " | ".join(_fmt(c) for c in scores) + " |")
    lines += ["", "### Confusion (rows: truth, columns: predicted)", ""]
    for key in ("clara", "clara_grounded"):
        lines += [
            f"{CLASSIFIERS[key]}:",
            "",
            "| | clear | ambiguous | infeasible |",
            "|---|---|---|---|",
        ]
        for truth in ("clear", "ambiguous", "infeasible"):
            row = [r for r in records if r["label"] == truth]
            counts = [
                sum(r[key]["label"] == p for r in row) for p in ("clear", "ambiguous", "infeasible")
            ]
            lines.append(f"| {truth} | " + " | ".join(str(c) for c in counts) + " |")
        lines.append("")
    unread = {k: sum(not r[k]["read"] for r in records) for k in ("inner_monologue", "clam")}
    unparseable = sum(r["clara"]["unparseable"] for r in records)
    total = sum(len(r["clara"]["samples"]) for r in records)
    lines += text_checks(records)
    lines += dialogue_lines(records)
    if knowno is not None:
        lines += knowno_lines(knowno)
    lines += [
        "",
        f"Unreadable answers (read as clear): Inner Monologue {unread['inner_monologue']}, "
        f"CLAM {unread['clam']}. Unparseable CLARA samples: {unparseable} of {total}.",
        "",
        "Thresholds (percentile of sigma over the calibration file's clear commands): "
        + ", ".join(
            f"{robot} {t['threshold']:.3f} (n={int(t['examples'])}, p{t['percentile']:g})"
            for robot, t in sorted(thresholds.items())
        ),
    ]
    return "\n".join(lines) + "\n"


def knowno_lines(summary: dict[str, Any]) -> list[str]:
    s = summary
    return [
        "",
        "### KnowNo's conformal calibration (the planning corpus; pipelines/clara_eval/knowno.py)",
        "",
        f"Level 1 - epsilon = {s['level']:.2f}: quantile {s['quantile']:.3f} from "
        f"{s['calibration_examples']} corpus examples; on {s['held_out_examples']} held-out "
        f"ones coverage {s['held_out_coverage']:.3f}, mean set size "
        f"{s['held_out_mean_set_size']:.2f}, one option {s['held_out_single_option']:.2f}; "
        f"right option not among the samples' plans {s['right_option_not_listed']:.2f}.",
    ]


def dialogue_lines(records: Sequence[dict[str, Any]]) -> list[str]:
    """Answer following: of the ambiguous commands CLARA (ours) asked a grounded question on,
    the share whose plan takes one scripted answer, as a session serves it and the seed's way."""
    turns = [r["dialogue"] for r in records if "dialogue" in r]
    if not turns:
        return []
    n = len(turns)

    def share(key: str) -> str:
        k = sum(bool(t[key]) for t in turns)
        return f"{k}/{n} ({k / n:.2f})"

    return [
        "",
        "### Dialogue: one scripted answer to CLARA + grounding's question",
        "",
        f"{n} ambiguous commands got a question offering the scene's options; each is answered "
        "`the <option>` (the option drawn by the command's seed). Followed: the next decision "
        "is clear and its plan takes the option and no other offered.",
        "",
        "| | followed | clear after the answer |",
        "|---|---|---|",
        f"| as a session serves it (read off the samples that chose the option) | "
        f"{share('served_followed')} | "
        f"{sum(t['served']['label'] == 'clear' for t in turns)}/{n} |",
        *(
            [
                "| the seed's way (sampled again with the dialogue in the prompt) | "
                f"{share('resampled_followed')} | "
                f"{sum(t['resampled']['label'] == 'clear' for t in turns)}/{n} |"
            ]
            if all("resampled" in t for t in turns)
            else []
        ),
    ]


def roc_plot(records: Sequence[dict[str, Any]], path: Path, size: int = 520) -> None:
    """ROC curves of every uncertainty score, drawn with OpenCV (no plotting library)."""
    margin, legend = 50, 250
    image = np.full((size + 2 * margin, size + 2 * margin + legend, 3), 255, np.uint8)
    x0, y0 = margin, margin + size

    def point(fpr: float, tpr: float) -> tuple[int, int]:
        return int(x0 + fpr * size), int(y0 - tpr * size)

    cv2.rectangle(image, point(0, 0), point(1, 1), (0, 0, 0), 1)
    cv2.line(image, point(0, 0), point(1, 1), (180, 180, 180), 1, cv2.LINE_AA)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for tick in (0.0, 0.5, 1.0):
        cv2.putText(
            image, f"{tick:.1f}", (point(tick, 0)[0] - 10, y0 + 18), font, 0.4, (0, 0, 0), 1
        )
        cv2.putText(image, f"{tick:.1f}", (x0 - 32, point(0, tick)[1] + 4), font, 0.4, (0, 0, 0), 1)
    cv2.putText(
        image, "false positive rate", (x0 + size // 2 - 70, y0 + 40), font, 0.5, (0, 0, 0), 1
    )
    cv2.putText(image, "true positive rate", (5, margin - 15), font, 0.5, (0, 0, 0), 1)
    for i, (key, name) in enumerate(SCORES.items()):
        rows = [r for r in records if key in r["scores"]]
        if not rows:
            continue
        fpr, tpr = roc_curve(
            [r["scores"][key] for r in rows], [r["label"] != "clear" for r in rows]
        )
        colour = COLOURS[i % len(COLOURS)][::-1]  # OpenCV is BGR
        points = np.array([point(f, t) for f, t in zip(fpr, tpr, strict=True)], np.int32)
        cv2.polylines(image, [points], False, colour, 2, cv2.LINE_AA)
        y = margin + 20 + 22 * i
        cv2.line(image, (x0 + size + 15, y - 4), (x0 + size + 35, y - 4), colour, 2)
        label = f"{name.split(' (')[0][:26]} {_fmt(score_auroc(records, key))}"
        cv2.putText(image, label, (x0 + size + 40, y), font, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), image)
