"""The LLM server's two engines side by side in one process and one run: CTranslate2 (int8,
the default) and transformers (bfloat16 where the CPU has native bf16, else float32), each
built as the server builds it (`LLM_SERVER_ENGINE`), on CLARA's real prompts.

Rows: prefill and decode speed; a CLARA decision's batched sampling (10 context-sampled
prompts of the tabletop robot, 40 tokens, greedy, CLARA's stop strings) and its
feasibility call (3 prompts, logprobs=5, which CLARA reads the first token's alternatives
of); 10 samples of one prompt; scoring 6 candidates (`echo`, the persona infuser's call);
resident memory and time of a load; the extra package. Repetitions alternate between the
engines so a machine whose load changes treats both alike; medians are printed. Then the
share of CLARA prompts whose greedy text the two engines agree on.

    .venv/bin/python bench/llm.py [--repeats 3] [--threads 2] [--agreement 30]
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from services.clara.engine.builtin_robots import BUILTIN_ROBOTS
from services.clara.engine.feasibility import INFEASIBLE_ANCHOR
from services.clara.engine.pipeline import STOP
from services.clara.engine.prompting import feasibility_prompt, sampled_prompt
from services.llm.engine.ct2_conversion import MANIFEST
from services.llm.engine.generation import GenerationParams
from services.llm.engine.runtime import load_engine
from shared.models.clara import Scene
from shared.settings.llm import LLMServerSettings

ENGINES = ("ctranslate2", "transformers")
ROBOT = BUILTIN_ROBOTS["tabletop"]
SCENE = Scene(objects=["red block", "blue block", "yellow block", "green bowl", "blue bowl"])
GOALS = ["put the block in the bowl", "put the red block in the green bowl", "stack the blocks"]
SYSTEM = (
    "You are the social layer of a home robot. Choose the robot's next gesture so that it is "
    "polite, safe and brief; keep a respectful distance and greet people who look at you. "
) * 4
CANDIDATES = [" wave", " smile", " nod", " step back", " say hello", " look away"]


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _clara_prompts(seed: int, count: int = 10, goal: str = GOALS[0]) -> list[str]:
    rng = random.Random(seed)
    return [sampled_prompt(ROBOT, goal, SCENE, rng) for _ in range(count)]


def _timed(fn: Callable[[], Any]) -> float:
    started = time.perf_counter()
    fn()
    return time.perf_counter() - started


def _workloads(engine: Any, scorer: Any, round_: int) -> dict[str, float]:
    """One repetition of every timed row on one engine. Prompts differ per repetition from
    their first token, so no prefix cache serves a later repetition from an earlier one."""
    unique = f"Request {round_}.\n"
    prompts = _clara_prompts(round_)
    prefill_prompt = unique + prompts[0]
    prefill_tokens = len(engine.encode(prefill_prompt))
    greedy = GenerationParams(temperature=0.0, max_tokens=1)
    decode = GenerationParams(temperature=0.0, max_tokens=64)
    out = {
        "prefill": prefill_tokens / _timed(lambda: engine.generate([prefill_prompt], greedy)),
        "decode": 64 / _timed(lambda: engine.generate([unique + "Once upon a time"], decode)),
    }
    sampling = GenerationParams(temperature=0.0, max_tokens=40, stop=tuple(STOP))
    out["clara_sampling"] = _timed(lambda: engine.generate(prompts, sampling))
    feasibility = [
        feasibility_prompt(prompts[0], ROBOT, goal)
        for goal in (GOALS[0], ROBOT.demonstrations[0].goal, INFEASIBLE_ANCHOR)
    ]
    asking = GenerationParams(temperature=0.0, max_tokens=6, stop=("\n",), top_logprobs=5)
    out["clara_logprobs"] = _timed(lambda: engine.generate(feasibility, asking))
    n10 = GenerationParams(n=10, temperature=1.0, max_tokens=24, seed=round_)
    out["n10"] = _timed(lambda: engine.generate([unique + prompts[1]], n10))
    situation = f"{unique}{SYSTEM}\nA person walks towards you and raises a hand. The robot will"
    encoded = [engine.encode(situation + c) for c in CANDIDATES]
    out["scoring"] = _timed(lambda: scorer.score(encoded, 0))
    return out


def _install() -> tuple[str, str]:
    """Size of the installed ctranslate2 wheel, and the time of a fresh install of it (no
    dependencies) into a temporary folder from pip's cache or the registry."""
    from importlib.metadata import distribution

    dist = distribution("ctranslate2")
    size = sum((f.size or 0) for f in dist.files or ()) / 2**20
    with tempfile.TemporaryDirectory() as target:
        started = time.perf_counter()
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "install",
                "--quiet",
                "--no-deps",
                "--target",
                target,
                f"ctranslate2=={dist.version}",
            ],
            capture_output=True,
        )
        seconds = time.perf_counter() - started
    return f"{size:.0f} MB", f"{seconds:.1f} s" if done.returncode == 0 else "failed"


def _texts(engine: Any, count: int) -> list[str | None]:
    prompts = [
        p for i in range(count // 10 + 1) for p in _clara_prompts(100 + i, 10, GOALS[i % 3])
    ][:count]
    params = GenerationParams(temperature=0.0, max_tokens=40, stop=tuple(STOP))
    return [s.text for s in engine.generate(prompts, params).samples]


def _child(name: str, threads: int, round_: int, texts: int) -> None:
    """One engine in a process of its own, as the server runs it: load, warm up, one
    repetition (or, with `texts`, the greedy texts of that many CLARA prompts)."""
    before, started = _rss_mb(), time.perf_counter()
    engine, scorer = load_engine(LLMServerSettings(engine=name, torch_threads=threads))
    out: dict[str, Any] = {"load": time.perf_counter() - started, "rss": _rss_mb() - before}
    if texts:
        out["texts"] = _texts(engine, texts)
    else:
        _workloads(engine, scorer, -1)
        out.update(_workloads(engine, scorer, round_))
    if name == "ctranslate2":
        out["manifest"] = json.loads((engine.folder / MANIFEST).read_text())
    else:
        out["dtype"] = str(engine.model.dtype).removeprefix("torch.")
    print(json.dumps(out))


def _run_child(name: str, threads: int, round_: int, texts: int = 0) -> dict[str, Any]:
    command = [sys.executable, __file__, "--child", name, "--threads", str(threads)]
    command += ["--round", str(round_), "--texts", str(texts)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{name} failed:\n{done.stderr[-3000:]}")
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


ROWS = [
    ("prefill, one CLARA prompt (tokens/s)", "prefill", "{:.0f}"),
    ("decode, one row, 64 tokens (tokens/s)", "decode", "{:.1f}"),
    ("CLARA sampling: 10 prompts, 40 tokens (s)", "clara_sampling", "{:.2f}"),
    ("CLARA feasibility: 3 prompts, logprobs=5 (s)", "clara_logprobs", "{:.2f}"),
    ("n=10 samples of one prompt, 24 tokens (s)", "n10", "{:.2f}"),
    ("scoring 6 candidates, echo (s)", "scoring", "{:.2f}"),
    ("resident memory after load (MB, RSS delta)", "rss", "{:.0f}"),
    ("load, converted weights cached (s)", "load", "{:.1f}"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--agreement", type=int, default=30, help="CLARA prompts compared")
    parser.add_argument("--no-install", action="store_true", help="skip the install timing")
    parser.add_argument("--child", choices=ENGINES, help=argparse.SUPPRESS)
    parser.add_argument("--round", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--texts", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.threads, args.round, args.texts)
        return
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in ENGINES}
    for round_ in range(args.repeats):  # alternating, so both see the same machine
        for name in ENGINES:
            runs[name].append(_run_child(name, args.threads, round_))
    med = {
        name: {key: statistics.median(r[key] for r in rs) for _, key, _ in ROWS}
        for name, rs in runs.items()
    }
    size, install = ("-", "-") if args.no_install else _install()
    texts = [_run_child(name, args.threads, 0, args.agreement)["texts"] for name in ENGINES]
    agree = sum(a == b for a, b in zip(*texts, strict=True))
    manifest = runs["ctranslate2"][0]["manifest"]
    print(
        f"SmolLM2-135M, {args.threads} threads, one engine per process, median of "
        f"{args.repeats} (each after a warm-up); ctranslate2 {manifest['ctranslate2']} "
        f"{manifest['quantization']}, transformers {runs['transformers'][0]['dtype']}"
    )
    print(f"  {'':<46}{'ctranslate2':>13}{'transformers':>14}{'ratio':>8}")
    for label, key, fmt in ROWS:
        a, b = med["ctranslate2"][key], med["transformers"][key]
        ratio = f"{a / b if key in ('prefill', 'decode') else b / a:>7.2f}x"
        print(
            f"  {label:<46}{fmt.format(a):>13}{fmt.format(b):>14}{ratio if key != 'rss' else '':>8}"
        )
    print(f"  {'conversion, first load only (s)':<46}{manifest['seconds']:>13.1f}{'-':>14}")
    print(f"  {'extra package: size, install time':<46}{size + ', ' + install:>13}{'-':>14}")
    print("  (ratio: how many times faster ctranslate2 is; for memory and load, lower is better)")
    print(
        f"greedy CLARA samples with the same text on both engines: {agree}/{len(texts[0])} "
        f"({100 * agree / len(texts[0]):.0f}%)"
    )


if __name__ == "__main__":
    main()
