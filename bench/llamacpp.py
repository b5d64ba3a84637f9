"""llama.cpp's Python bindings (`llama-cpp-python`) against the served transformers engine,
on CLARA's real prompts, in one run: the measurement behind not serving llama.cpp
(docs/benchmarks.md). It is not one of the server's engines.

The packaged GGUF (Q4_1) and the same weights written again as Q8_0 and BF16 (dequantized
and quantized here with the `gguf` package, cached under .cache/llm) each run in a process
of their own, as does the transformers engine (built as the server builds it); the
repetitions alternate between them so a loaded machine treats all alike; medians are
printed. Rows: prefill of one CLARA prompt, decoding one row, and CLARA's sampling call
(10 context-sampled prompts, 40 tokens, greedy, CLARA's stop strings): the bindings'
high-level API decodes one sequence at a time, with the prompt's KV reused where a prompt
shares a prefix with the one before; transformers batches the ten.

    .venv/bin/pip install llama-cpp-python==0.3.38   # builds llama.cpp: ~12 min on 2 cores
    .venv/bin/python bench/llamacpp.py [--repeats 3] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.llm import _clara_prompts, _rss_mb, _timed, _workloads
from services.clara.engine.pipeline import STOP
from services.llm.engine.runtime import load_engine
from shared.llm_weights import packaged_gguf
from shared.settings.llm import LLMServerSettings

QUANTIZATIONS = ("q4_1", "q8_0", "bf16")
VARIANTS = ("transformers", *(f"llama.cpp {q}" for q in QUANTIZATIONS))
ROWS = [
    ("prefill, one CLARA prompt (tokens/s)", "prefill", "{:.0f}"),
    ("decode, one row, 64 tokens (tokens/s)", "decode", "{:.1f}"),
    ("CLARA sampling: 10 prompts, 40 tokens (s)", "clara_sampling", "{:.2f}"),
    ("resident memory after load (MB, RSS delta)", "rss", "{:.0f}"),
    ("load (s)", "load", "{:.1f}"),
]


def requantized(quantization: str, cache_dir: Path) -> Path:
    """The packaged GGUF with every matrix stored as `quantization` (its metadata and
    vectors kept), written once into the cache; the packaged file itself for q4_1."""
    import numpy as np
    from gguf import GGMLQuantizationType, GGUFReader, GGUFValueType, GGUFWriter
    from gguf.quants import dequantize, quantize

    source = packaged_gguf()
    if quantization == "q4_1":
        return source
    target = cache_dir / f"{source.stem}.{quantization}.gguf"
    if target.is_file():
        return target
    kind = {"q8_0": GGMLQuantizationType.Q8_0, "bf16": GGMLQuantizationType.BF16}[quantization]
    reader = GGUFReader(source)

    def text(part: Any) -> str:
        return bytes(part).decode("utf-8", errors="surrogateescape")

    arch = text(reader.fields["general.architecture"].parts[-1])
    partial = target.with_suffix(".partial")
    writer = GGUFWriter(partial, arch)
    for name, field in reader.fields.items():
        if name.startswith("GGUF.") or name == "general.architecture":
            continue
        kinds = field.types
        if kinds[0] == GGUFValueType.ARRAY:
            parts = [field.parts[i] for i in field.data]
            values = [text(p) if kinds[1] == GGUFValueType.STRING else p.tolist()[0] for p in parts]
            writer.add_key_value(name, values, kinds[0], sub_type=kinds[1])
        else:
            part = field.parts[field.data[0]]
            value = text(part) if kinds[0] == GGUFValueType.STRING else part.tolist()[0]
            writer.add_key_value(name, value, kinds[0])
    for tensor in reader.tensors:
        shape = [int(x) for x in reversed(tensor.shape)]
        weights = dequantize(tensor.data, tensor.tensor_type).astype(np.float32).reshape(shape)
        if weights.ndim == 1:
            writer.add_tensor(tensor.name, weights)
        else:
            writer.add_tensor(tensor.name, quantize(weights, kind), raw_dtype=kind)
    writer.write_header_to_file()
    writer.write_kv_data_to_file()
    writer.write_tensors_to_file()
    writer.close()
    partial.rename(target)
    return target


def _llamacpp(quantization: str, threads: int, round_: int) -> dict[str, float]:
    from llama_cpp import Llama

    path = requantized(quantization, LLMServerSettings().cache_dir)
    before, started = _rss_mb(), time.perf_counter()
    llm = Llama(
        model_path=str(path),
        n_ctx=4096,
        n_threads=threads,
        n_threads_batch=threads,
        seed=round_ + 1,
        verbose=False,
    )
    out = {"load": time.perf_counter() - started, "rss": _rss_mb() - before}
    _llamacpp_round(llm, -1)  # a warm-up
    return out | _llamacpp_round(llm, round_)


def _llamacpp_round(llm: Any, round_: int) -> dict[str, float]:
    unique = f"Request {round_}.\n"
    prompts = _clara_prompts(round_)
    prefill = unique + prompts[0]

    def complete(prompt: str, max_tokens: int, stop: list[str] | None = None) -> None:
        llm.create_completion(prompt, max_tokens=max_tokens, temperature=0.0, stop=stop)

    def decode_64() -> None:  # 64 greedy tokens, however the model would end the text
        ids = llm.tokenize((unique + "Once upon a time").encode())
        for count, _ in enumerate(llm.generate(ids, temp=0.0, reset=True), start=1):
            if count == 64:
                return

    def clara_sampling() -> None:
        for prompt in prompts:
            complete(prompt, 40, list(STOP))

    tokens = len(llm.tokenize(prefill.encode()))
    return {
        "prefill": tokens / _timed(lambda: complete(prefill, 1)),
        "decode": 64 / _timed(decode_64),
        "clara_sampling": _timed(clara_sampling),
    }


def _transformers(threads: int, round_: int) -> dict[str, float]:
    """bench/llm.py's own workloads on the engine as served; the rows this table shows."""
    before, started = _rss_mb(), time.perf_counter()
    engine, scorer = load_engine(LLMServerSettings(engine="transformers", torch_threads=threads))
    out = {"load": time.perf_counter() - started, "rss": _rss_mb() - before}
    _workloads(engine, scorer, -1)
    measured = _workloads(engine, scorer, round_)
    return out | {key: measured[key] for key in ("prefill", "decode", "clara_sampling")}


def _child(variant: str, threads: int, round_: int) -> None:
    if variant == "transformers":
        out = _transformers(threads, round_)
    else:
        out = _llamacpp(variant.split()[1], threads, round_)
    print(json.dumps(out))


def _run_child(variant: str, threads: int, round_: int) -> dict[str, Any]:
    command = [sys.executable, __file__, "--child", variant, "--threads", str(threads)]
    done = subprocess.run(
        [*command, "--round", str(round_)], capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"{variant} failed:\n{done.stderr[-3000:]}")
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--child", choices=VARIANTS, help=argparse.SUPPRESS)
    parser.add_argument("--round", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child, args.threads, args.round)
        return
    import llama_cpp  # fail here, before any child, where the bindings are missing

    for q in QUANTIZATIONS:  # convert once, outside the timed runs
        requantized(q, LLMServerSettings().cache_dir)
    runs: dict[str, list[dict[str, Any]]] = {v: [] for v in VARIANTS}
    for round_ in range(args.repeats):
        for variant in VARIANTS:
            runs[variant].append(_run_child(variant, args.threads, round_))
    med = {
        v: {key: statistics.median(r[key] for r in rs) for _, key, _ in ROWS}
        for v, rs in runs.items()
    }
    print(
        f"SmolLM2-135M, {args.threads} threads, one engine per process, median of "
        f"{args.repeats} (each after a warm-up); llama-cpp-python {llama_cpp.__version__}"
    )
    print(f"  {'':<44}" + "".join(f"{v:>15}" for v in VARIANTS))
    for label, key, fmt in ROWS:
        print(f"  {label:<44}" + "".join(f"{fmt.format(med[v][key]):>15}" for v in VARIANTS))


if __name__ == "__main__":
    main()
