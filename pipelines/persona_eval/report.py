"""results/persona-eval/report.md: the identification table, the confusion matrices, the
behaviour statistics and one account per persona."""

from __future__ import annotations

from pathlib import Path
from typing import Any

PROXIES = ("distinguishable", "recognisable_llm", "recognisable_embedding")
GROUPS = ("characters", "big_five")
CHANCE = {"characters": 1 / 6, "big_five": 1 / 4}


def _accuracy(cell: dict[str, Any]) -> str:
    low, high = cell["ci95"]
    return f"{cell['accuracy']:.3f} [{low:.2f}, {high:.2f}]"


def _confusion(cell: dict[str, Any]) -> list[str]:
    labels = cell["labels"]
    lines = ["| true \\ picked | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for label, row in zip(labels, cell["confusion"], strict=True):
        lines.append(f"| {label} | " + " | ".join(str(v) for v in row) + " |")
    return lines


def write_report(report: dict[str, Any], path: Path) -> None:
    lines = [
        "# MASK without people: persona identification",
        "",
        f"Command: `{report['command']}` at commit `{report['commit']}`, model "
        f"`{report['model']}`. Seed blocks: train {report['seed_blocks']['train']}, test "
        f"{report['seed_blocks']['test']}; situations: {', '.join(report['situations'])}.",
        "Accuracy on the test block with a 95% Wilson interval; chance is 1/6 for the "
        "characters and 1/4 for the Big-Five personas.",
        "",
        "| proxy | group | persona databases | random databases | trials |",
        "|---|---|---|---|---|",
    ]
    for proxy in PROXIES:
        for group in GROUPS:
            ours = report["persona_database"][group][proxy]
            rand = report["random_database"][group][proxy]
            lines.append(
                f"| {proxy} | {group} | {_accuracy(ours)} | {_accuracy(rand)} | {ours['trials']} |"
            )
    lines += [
        "",
        "Infusion time per persona (s): "
        + ", ".join(f"{k} {v:.0f}" for k, v in report["infusion_s"].items()),
        "",
    ]
    for condition in ("persona_database", "random_database"):
        for group in GROUPS:
            for proxy in PROXIES:
                cell = report[condition][group][proxy]
                lines += ["", f"## {condition} / {group} / {proxy}", "", *_confusion(cell)]
    for group in GROUPS:
        lines += [
            "",
            f"## Behaviour of the persona databases: {group}",
            "",
            "| persona | states | coverage | repetitiveness | decisions per episode "
            "| distinct next states |",
            "|---|---|---|---|---|---|",
        ]
        for name, s in report["persona_database"][group]["behaviour"].items():
            lines.append(
                f"| {name} | {s['states']} | {s['coverage']:.2f} | {s['repetitiveness']:.2f} | "
                f"{s['decisions_per_episode']:.1f} | {s['distinct_next_states']} |"
            )
        lines += ["", f"Accounts the judges read ({group}, one per persona):", ""]
        for name, text in report["persona_database"][group]["example_accounts"].items():
            lines.append(f"- **{name}**: {text}")
    path.write_text("\n".join(lines) + "\n")
