"""`python -m pipelines.clara_eval`: calibrate on the calibration file, evaluate CLARA
and every baseline on the test file, write records, tables and the ROC plot.

The language model is the one at --llm-url (or LLM_BASE_URL); without either, the
platform's own llm service if `make up` runs it, else an embedded one started for the run,
whose adapted planner (`clara-planner`) CLARA uses unless --llm-model names another.

    .venv/bin/python -m pipelines.clara_eval --out results/clara-eval
    .venv/bin/python -m pipelines.clara_eval --limit 12   # a quick look
    .venv/bin/python -m pipelines.clara_eval --robots plug_insertion drawer_packing \
        --calibrate-only --write-thresholds   # new robots' thresholds, the others kept
    .venv/bin/python -m pipelines.clara_eval --llm-model SmolLM2-135M-Instruct  # the base
    .venv/bin/python -m pipelines.clara_eval --llm-gguf PATH  # another model, served alone
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import sys
from functools import partial
from pathlib import Path
from typing import Any

import httpx

from pipelines.clara_eval import dataset, knowno
from pipelines.clara_eval.harness import (
    HarnessOptions,
    augment_record,
    calibrate,
    evaluate_command,
)
from pipelines.clara_eval.memo_model import MemoModel
from pipelines.clara_eval.report import roc_plot, tables
from pipelines.llm_endpoint import language_model_url
from services.clara.engine.builtin_robots import BUILTIN_ROBOTS, CALIBRATION_FILE
from services.clara.engine.language_model import OpenAICompatibleModel
from services.clara.engine.pipeline import Clara
from shared.atomic_files import write_text_atomic
from shared.clients.llm import LLMClient
from shared.settings.llm import CLARA_PLANNER

THRESHOLDS_FILE = CALIBRATION_FILE


def _bar(prefix: str) -> Any:
    def show(done: int, total: int, info: dict[str, Any]) -> None:
        print(f"\r{prefix} {done}/{total}", end="" if done < total else "\n", flush=True)

    return show


async def run(args: argparse.Namespace, url: str) -> None:
    options = HarnessOptions(
        samples=args.samples,
        percentile=args.percentile,
        ablations=args.ablations,
        resample=not args.no_resample,
    )
    # Rows are validated against every built-in robot, then narrowed to --robots.
    robots = set(args.robots or BUILTIN_ROBOTS)
    test = [c for c in dataset.load(args.test, set(BUILTIN_ROBOTS)) if c.robot in robots]
    test = test[:: args.test_stride][: args.limit]
    calibration = [
        c for c in dataset.load(args.calibration, set(BUILTIN_ROBOTS)) if c.robot in robots
    ]
    if args.calibration_stride > 1:
        calibration = [
            c
            for robot in sorted(robots)
            for c in [c for c in calibration if c.robot == robot][:: args.calibration_stride]
        ]
    out: Path = args.out
    await asyncio.to_thread(out.mkdir, parents=True, exist_ok=True)
    records_path = out / "records.jsonl"
    async with LLMClient(url, timeout_s=600) as client:
        model = MemoModel(OpenAICompatibleModel(client, args.llm_model))
        thresholds_path = out / "thresholds.json"
        if (args.resume or args.augment) and thresholds_path.exists():
            thresholds = json.loads(thresholds_path.read_text())
        else:
            thresholds = await calibrate(
                Clara(model), calibration, options, _bar("calibrating on clear commands")
            )
            thresholds_path.write_text(json.dumps(thresholds, indent=1))
        if args.calibrate_only:
            print(json.dumps(thresholds, indent=1))
            if args.write_thresholds:
                await _write_thresholds(url, args.llm_model, thresholds)
            return
        knowno_summary = await _knowno(args, model, options, out / "knowno.json")
        quantile = knowno_summary["quantile"] if knowno_summary else None
        values = {robot: t["threshold"] for robot, t in thresholds.items()}
        if args.augment:
            done = await _augment(model, test, records_path, options, quantile)
            test = [c for c in test if c.index in done]
        else:
            done = await _evaluate(
                model, test, records_path, values, options, quantile, args.resume
            )
    records = [done[c.index] for c in test]
    report = tables(records, thresholds, knowno_summary)
    (out / "report.md").write_text(report)
    roc_plot(records, out / "roc.png")
    print(report)
    print(f"records, report.md and roc.png in {out}")
    if args.write_thresholds:
        await _write_thresholds(url, args.llm_model, thresholds)


def _read_records(path: Path) -> dict[str, dict[str, Any]]:
    if not path.exists():
        return {}
    records = (json.loads(line) for line in path.read_text().splitlines() if line.strip())
    return {r["index"]: r for r in records}


async def _evaluate(
    model: MemoModel,
    test: list[dataset.LabelledCommand],
    records_path: Path,
    thresholds: dict[str, float],
    options: HarnessOptions,
    quantile: float | None,
    resume: bool,
) -> dict[str, dict[str, Any]]:
    """Every method on every command, one record per line as it is done."""
    done = await asyncio.to_thread(_read_records, records_path) if resume else {}
    if not resume:
        await asyncio.to_thread(records_path.write_text, "")
    with records_path.open("a") as sink:
        for i, command in enumerate(test):
            if command.index not in done:
                record = await evaluate_command(
                    model, command, thresholds, options, seed=i, knowno_quantile=quantile
                )
                sink.write(json.dumps(record) + "\n")
                sink.flush()
                done[command.index] = record
            seconds = done[command.index]["seconds"]
            print(f"\revaluating {i + 1}/{len(test)} ({seconds:.1f} s)", end="", flush=True)
    print()
    return done


async def _augment(
    model: MemoModel,
    test: list[dataset.LabelledCommand],
    records_path: Path,
    options: HarnessOptions,
    quantile: float | None,
) -> dict[str, dict[str, Any]]:
    """The methods the stored records lack, on their stored samples; the file is rewritten
    whole (atomically) every ten commands, so an interrupted run goes on where it stopped."""
    done = await asyncio.to_thread(_read_records, records_path)
    if not done:
        raise SystemExit(f"--augment: no records in {records_path}")

    def save() -> None:
        write_text_atomic(records_path, "".join(json.dumps(r) + "\n" for r in done.values()))

    stored = [c for c in test if c.index in done]
    for i, command in enumerate(stored):
        await augment_record(model, done[command.index], command, options, i, quantile)
        if (i + 1) % 10 == 0:
            await asyncio.to_thread(save)
        print(f"\raugmenting {i + 1}/{len(stored)}", end="", flush=True)
    await asyncio.to_thread(save)
    print()
    return done


def _count(show: Any, done: int, total: int) -> None:
    show(done, total, {})


async def _knowno(
    args: argparse.Namespace, model: MemoModel, options: HarnessOptions, path: Path
) -> dict[str, Any] | None:
    """KnowNo's conformal quantile from one corpus draw, its coverage on another (kept in
    `path`, reused by --resume); None with --knowno-examples 0."""
    if args.knowno_examples <= 0:
        return None
    if (args.resume or args.augment) and await asyncio.to_thread(path.exists):
        summary: dict[str, Any] = json.loads(await asyncio.to_thread(path.read_text))
        return summary
    draws = []
    for name, seed in (
        ("calibration", knowno.CALIBRATION_SEED),
        ("held-out", knowno.COVERAGE_SEED),
    ):
        show = _bar(f"KnowNo {name} on the planning corpus")
        draws.append(
            await knowno.corpus_choices(
                model,
                options.clara(),
                seed,
                args.knowno_examples,
                partial(_count, show),
            )
        )
    summary = knowno.calibration_summary(draws[0], draws[1], args.knowno_level)
    await asyncio.to_thread(path.write_text, json.dumps(summary, indent=1))
    return summary


async def _write_thresholds(url: str, model: str | None, thresholds: dict[str, Any]) -> None:
    """Into the built-in defaults: the robots calibrated now replace their entries, the
    others keep theirs when the model is the same one (another model starts afresh)."""
    model = model or ((await _model_ids(url)) or ["unknown"])[0]
    stored = json.loads(THRESHOLDS_FILE.read_text()) if THRESHOLDS_FILE.exists() else {}
    robots = stored.get("robots", {}) if stored.get("model") == model else {}
    robots = dict(sorted({**robots, **thresholds}.items()))
    THRESHOLDS_FILE.write_text(json.dumps({"model": model, "robots": robots}, indent=1) + "\n")
    print(f"calibrated thresholds written to {THRESHOLDS_FILE}")


async def _model_ids(url: str) -> list[str]:
    async with httpx.AsyncClient(timeout=10) as client:
        response = await client.get(f"{url}/models")
        return [m["id"] for m in response.json().get("data", [])]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--test", type=Path, default=dataset.TEST_FILE)
    parser.add_argument("--calibration", type=Path, default=dataset.CALIBRATION_FILE)
    parser.add_argument("--out", type=Path, default=Path("results/clara-eval"))
    parser.add_argument("--llm-url", default=None, help="OpenAI-compatible /v1 base URL")
    parser.add_argument(
        "--llm-checkpoint",
        type=Path,
        default=None,
        help="serve this transformers checkpoint (e.g. `make train-clara`'s <out>/model) "
        "from an embedded llm service for the run",
    )
    parser.add_argument(
        "--llm-gguf",
        type=Path,
        default=None,
        help="serve this GGUF file (e.g. Gemma 3 270M's, docs/clara.md) from an embedded llm "
        "service for the run, under its file's stem as model id",
    )
    parser.add_argument(
        "--llm-model",
        default=None,
        help=f"completion model id (default: {CLARA_PLANNER} on an embedded llm service, the "
        "server's default at --llm-url)",
    )
    parser.add_argument("--limit", type=int, default=None, help="first N test commands")
    parser.add_argument("--samples", type=int, default=10, help="H")
    parser.add_argument(
        "--test-stride",
        type=int,
        default=1,
        help="every k-th test command (2: one of each pair, still balanced by label)",
    )
    parser.add_argument(
        "--calibration-stride",
        type=int,
        default=1,
        help="every k-th calibration command per robot (3: one of each seed scene's three)",
    )
    parser.add_argument("--percentile", type=float, default=80.0)
    parser.add_argument(
        "--ablations", action="store_true", help="also w/o UAP. (one more H-sample batch each)"
    )
    parser.add_argument(
        "--knowno-examples",
        type=int,
        default=60,
        help="KnowNo's corpus examples, for its calibration and again for its coverage (0: off)",
    )
    parser.add_argument(
        "--no-resample",
        action="store_true",
        help="the dialogue turn only as a session serves it, not also sampled again the "
        "seed's way (one H-sample batch less per ambiguous command asked)",
    )
    parser.add_argument("--knowno-level", type=float, default=0.85, help="1 - epsilon")
    parser.add_argument("--resume", action="store_true", help="keep records already written")
    parser.add_argument(
        "--augment",
        action="store_true",
        help="add the methods the records in --out lack (KnowNo, the dialogue turn) from their "
        "stored samples, keeping their thresholds; the first decisions are not sampled again",
    )
    parser.add_argument(
        "--write-thresholds", action="store_true", help="store them as the built-in defaults"
    )
    parser.add_argument(
        "--robots", nargs="+", choices=sorted(BUILTIN_ROBOTS), default=None,
        help="only these built-in robots (default: all)",
    )  # fmt: skip
    parser.add_argument(
        "--calibrate-only", action="store_true", help="set the thresholds, evaluate nothing"
    )
    args = parser.parse_args()
    # SIGTERM unwinds like Ctrl-C, so an embedded llm service started here is stopped too.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        own = [
            f
            for f, v in (("--llm-checkpoint", args.llm_checkpoint), ("--llm-gguf", args.llm_gguf))
            if v
        ]
        if len(own) > 1 or (own and args.llm_url is not None):
            parser.error(f"{own[0]} serves its own model: drop --llm-url and keep one of them")
        if args.llm_gguf is not None:
            if not args.llm_gguf.is_file():
                parser.error(f"--llm-gguf {args.llm_gguf} is not a file")
            args.llm_model = args.llm_model or args.llm_gguf.stem
        foreign = args.llm_url or os.environ.get("LLM_BASE_URL")
        if args.llm_model is None and not foreign and not own:
            args.llm_model = CLARA_PLANNER
        with language_model_url(
            args.llm_url, "clara-eval", args.llm_checkpoint, args.llm_gguf
        ) as url:
            asyncio.run(run(args, url))
    except dataset.DatasetError as error:
        parser.exit(2, f"error: {error}\n")


if __name__ == "__main__":
    main()
