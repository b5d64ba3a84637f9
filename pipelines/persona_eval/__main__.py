"""`python -m pipelines.persona_eval` (`make eval-persona`): infuse the ten built-in personas
on the language model, play the scripted situations to each on two disjoint seed blocks,
and score the two proxies for the four Big-Five personas and the six characters, beside
the same with random behaviour databases. Writes results/persona_eval.json and
results/persona-eval/ (report.md, the databases, the infuser's answers for resuming).

The language model is the one at --llm-url (or LLM_BASE_URL); without either, the
platform's llm service if `make up` runs it, else an embedded one started for the run.

    .venv/bin/python -m pipelines.persona_eval                 # 20 seeds a block
    .venv/bin/python -m pipelines.persona_eval --seeds 4       # a quick look
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pipelines.llm_endpoint import language_model_url
from pipelines.persona_eval.accounts import account
from pipelines.persona_eval.proxies import (
    EmbeddingJudge,
    Identification,
    LanguageModelJudge,
    distinguishable,
    identification,
)
from pipelines.persona_eval.random_database import random_database
from pipelines.persona_eval.report import write_report
from pipelines.persona_eval.traces import SITUATIONS, Trace, play
from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.infuser import PersonaInfuser, Progress
from services.persona.engine.presets import Persona, preset_group
from services.persona.llm_choices import LLMChoiceModel
from shared.clients.llm import LLMClient
from sim.core.people.behaviours import StreamOptions

GROUPS = {"big_five": preset_group("big_five"), "characters": preset_group("character")}
TEST_BLOCK_OFFSET = 10_000
RANDOM_SEED_OFFSET = 7_000


def wilson(successes: int, n: int, z: float = 1.96) -> list[float]:
    if n == 0:
        return [0.0, 1.0]
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [round(max(0.0, centre - half), 4), round(min(1.0, centre + half), 4)]


async def infuse_all(
    model: LLMChoiceModel, out: Path, personas: Sequence[Persona]
) -> tuple[dict[str, BehaviourDatabase], dict[str, float]]:
    databases, seconds = {}, {}
    for persona in personas:
        answers_file = out / "answers" / f"{persona.name}.json"
        answers: dict[str, Any] = (
            json.loads(answers_file.read_text()) if answers_file.exists() else {}
        )
        answers_file.parent.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()

        async def progress(
            p: Progress, name: str = persona.name, file: Path = answers_file, got: Any = answers
        ) -> None:
            _write_json(file, got)
            print(f"\r  {name}: {p.stage} {p.done}/{p.total}", end="", flush=True)

        infuser = PersonaInfuser(model)
        database, _ = await infuser.infuse(persona.description, answers, progress)
        _write_json(answers_file, answers)
        seconds[persona.name] = time.perf_counter() - started
        print(f"  ({seconds[persona.name]:.0f} s)", flush=True)
        databases[persona.name] = database
        (out / "databases" / f"{persona.name}.json").write_text(
            json.dumps(database.to_json(), indent=1)
        )
    return databases, seconds


def _write_json(path: Path, value: Any) -> None:
    path.write_text(json.dumps(value))


def trials(
    databases: Sequence[BehaviourDatabase], seeds: Sequence[int], options: StreamOptions
) -> list[tuple[int, list[Trace]]]:
    """(persona index, its traces of every situation) for each persona and seed."""
    return [
        (label, [play(db, situation, seed, options) for situation in SITUATIONS])
        for label, db in enumerate(databases)
        for seed in seeds
    ]


def behaviour_stats(
    databases: Sequence[BehaviourDatabase], played: Sequence[tuple[int, list[Trace]]]
) -> list[dict[str, Any]]:
    stats = []
    for label, db in enumerate(databases):
        traces = [t for lab, trial in played if lab == label for t in trial]
        visited = {s.state for t in traces for s in t.segments}
        decisions = sum(t.decisions for t in traces)
        stats.append(
            {
                "states": len(db.states),
                "coverage": len(visited) / len(db.states),
                "repetitiveness": sum(t.repeats for t in traces) / max(decisions, 1),
                "decisions_per_episode": decisions / max(len(traces), 1),
                "distinct_next_states": len(set(db.transitions.values())),
            }
        )
    return stats


async def evaluate_group(
    personas: Sequence[Persona],
    databases: Sequence[BehaviourDatabase],
    seeds: int,
    options: StreamOptions,
    judges: dict[str, Any],
) -> dict[str, Any]:
    block_a = list(range(seeds))
    block_b = [TEST_BLOCK_OFFSET + s for s in range(seeds)]
    train, test = trials(databases, block_a, options), trials(databases, block_b, options)
    results: dict[str, Any] = {}
    found: dict[str, Identification] = {
        "distinguishable": distinguishable(train, test, len(personas))
    }
    accounts = [account(trial) for _, trial in test]
    truth = [label for label, _ in test]
    for name, judge in judges.items():
        picks = await judge.pick(accounts, personas)
        found[name] = identification(truth, picks, len(personas))
    labels = [p.name for p in personas]
    for name, ident in found.items():
        correct = round(ident.accuracy * ident.trials)
        results[name] = {**ident.as_json(labels), "ci95": wilson(correct, ident.trials)}
    results["behaviour"] = dict(zip(labels, behaviour_stats(databases, test), strict=True))
    results["example_accounts"] = {
        labels[label]: accounts[i] for i, (label, _) in enumerate(test) if i % seeds == 0
    }
    return results


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


async def run(args: argparse.Namespace, url: str) -> None:
    out: Path = args.out
    options = StreamOptions(fps=args.fps, duration_s=args.duration_s)
    async with LLMClient(url, timeout_s=300) as client:
        model = LLMChoiceModel(client, args.model)
        everyone = [p for group in GROUPS.values() for p in group]
        print(f"infusing {len(everyone)} personas on {url}", flush=True)
        databases, infusion_s = await infuse_all(model, out, everyone)
        judges = {
            "recognisable_llm": LanguageModelJudge(model),
            "recognisable_embedding": EmbeddingJudge(client, args.embedding_model),
        }
        report: dict[str, Any] = {
            "command": " ".join(["python -m pipelines.persona_eval", *sys.argv[1:]]),
            "commit": _commit(),
            "model": args.model,
            "seed_blocks": {
                "train": [0, args.seeds - 1],
                "test": [TEST_BLOCK_OFFSET, TEST_BLOCK_OFFSET + args.seeds - 1],
            },
            "situations": list(SITUATIONS),
            "episode": {"fps": args.fps, "duration_s": args.duration_s},
            "infusion_s": infusion_s,
        }
        for condition in ("persona_database", "random_database"):
            for group, personas in GROUPS.items():
                dbs = (
                    [databases[p.name] for p in personas]
                    if condition == "persona_database"
                    else [random_database(RANDOM_SEED_OFFSET + i) for i in range(len(personas))]
                )
                print(f"playing {condition} / {group}", flush=True)
                result = await evaluate_group(personas, dbs, args.seeds, options, judges)
                result["episodes"] = 2 * args.seeds * len(personas) * len(SITUATIONS)
                report.setdefault(condition, {})[group] = result
    for proxy in ("distinguishable", "recognisable_llm", "recognisable_embedding"):
        report[proxy] = {
            group: {
                k: report["persona_database"][group][proxy][k]
                for k in ("accuracy", "confusion", "ci95")
            }
            for group in GROUPS
        }
    report["random_database_summary"] = {
        proxy: {
            group: {
                k: report["random_database"][group][proxy][k]
                for k in ("accuracy", "confusion", "ci95")
            }
            for group in GROUPS
        }
        for proxy in ("distinguishable", "recognisable_llm", "recognisable_embedding")
    }
    target = args.json
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(report, indent=1))
    write_report(report, out / "report.md")
    print(f"wrote {target} and {out / 'report.md'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--llm-url", default=None, help="OpenAI-compatible /v1 base URL")
    parser.add_argument("--model", default="SmolLM2-135M-Instruct")
    parser.add_argument("--embedding-model", default=None)
    parser.add_argument("--seeds", type=int, default=20, help="seeds in each block")
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--duration-s", type=float, default=8.0)
    parser.add_argument("--out", type=Path, default=Path("results/persona-eval"))
    parser.add_argument("--json", type=Path, default=Path("results/persona_eval.json"))
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "databases").mkdir(exist_ok=True)
    with language_model_url(args.llm_url, "persona-eval") as url:
        asyncio.run(run(args, url))


if __name__ == "__main__":
    main()
