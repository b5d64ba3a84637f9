"""`python -m pipelines.persona_eval.ship`: the built-in personas' behaviour databases, from
the infuser's answers an evaluation run stored (results/persona-eval/answers/), written to
models/persona/ with their version, for the persona service to load at start. Rebuilding
from stored answers asks the language model nothing: it is the same database the run used."""

from __future__ import annotations

import argparse
import asyncio
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from services.persona.engine.infuser import PersonaInfuser
from services.persona.engine.presets import BUILTIN_PERSONAS
from services.persona.shipped_databases import SHIPPED_DIR, shipped_record
from services.persona.stores import database_version


class IncompleteAnswers(RuntimeError):
    pass


class NoModel:
    """Stands where the language model would: every answer must be stored already."""

    async def label_scores(self, prefix: str, labels: Sequence[str]) -> list[float] | None:
        raise IncompleteAnswers("an answer is missing from the stored answers")

    async def complete(self, prompt: str, max_tokens: int, seed: int) -> str:
        raise IncompleteAnswers("an answer is missing from the stored answers")


async def ship(answers_dir: Path, out: Path, model: str, method: str) -> list[str]:
    written = []
    for persona in BUILTIN_PERSONAS:
        source = answers_dir / f"{persona.name}.json"
        if not source.exists():
            continue
        answers: dict[str, Any] = json.loads(source.read_text())
        try:
            database, motions = await PersonaInfuser(NoModel()).infuse(persona.description, answers)
        except IncompleteAnswers:
            print(f"{persona.name}: its answers are not complete yet; skipped")
            continue
        record = shipped_record(
            persona.name, model, database_version(persona, model), method, database, motions
        )
        (out / f"{persona.name}.json").write_text(json.dumps(record, indent=1) + "\n")
        written.append(persona.name)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--answers", type=Path, default=Path("results/persona-eval/answers"))
    parser.add_argument("--out", type=Path, default=SHIPPED_DIR)
    parser.add_argument("--model", default="SmolLM2-135M-Instruct")
    parser.add_argument("--method", default="logprob")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    names = asyncio.run(ship(args.answers, args.out, args.model, args.method))
    print(f"wrote {len(names)} databases to {args.out}: {', '.join(names)}")


if __name__ == "__main__":
    main()
