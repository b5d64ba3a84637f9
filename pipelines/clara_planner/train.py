"""Adapt the embedded LLM to CLARA's planning prompts (`make train-clara`).

    python -m pipelines.clara_planner.train --budget-minutes 30

LoRA on the packaged SmolLM2-135M (every attention and MLP projection), trained on the
corpus of `corpus.py` with the loss on the continuation only, within a wall-clock budget:
the run stops when the budget or the epochs are spent, whichever comes first. Resumable:
the adapter, the optimiser and the position in the corpus are saved every
`--save-every` steps under `<out>/state/`, and a rerun with the same `--out` goes on from
there (a finished run only writes its adapter again). The adapter is written to
`--adapter-out` (default `models/clara-planner/`, which the LLM server merges into its base
and serves as model `clara-planner`): peft's adapter files with `manifest.json`, the
settings, the steps, the held-out loss before and after, the commit.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import random
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from pipelines.clara_planner.corpus import Example, examples
from shared.atomic_files import write_json_atomic
from shared.cpu_features import cpu_has_bf16
from shared.llm_weights import cached_checkpoint, packaged_gguf
from shared.settings.llm import LLMServerSettings

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = REPO_ROOT / ".cache" / "checkpoints" / "clara-planner"
# The adapter the LLM server serves as model `clara-planner` (LLM_SERVER_ADAPTERS).
DEFAULT_ADAPTER = REPO_ROOT / "models" / "clara-planner"
LORA_TARGETS = ["q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"]
# The held-out corpus is drawn from its own seed: never a training example.
VALIDATION_SEED_OFFSET = 1_000_003


@dataclass(frozen=True)
class Encoded:
    input_ids: list[int]
    labels: list[int]  # -100 on the prompt: the loss is on the continuation only


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="training state (resumable)")
    p.add_argument("--adapter-out", type=Path, default=DEFAULT_ADAPTER, help="the trained adapter")
    p.add_argument("--examples", type=int, default=3000, help="training corpus size")
    p.add_argument("--val-examples", type=int, default=150)
    p.add_argument("--seed", type=int, default=0, help="corpus and initialisation seed")
    p.add_argument("--epochs", type=int, default=1)
    p.add_argument("--budget-minutes", type=float, default=45.0)
    p.add_argument("--batch", type=int, default=4, help="examples per step")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--lora-rank", type=int, default=16)
    p.add_argument("--max-tokens", type=int, default=768, help="longest example; longer are cut")
    p.add_argument("--save-every", type=int, default=25, help="steps between saved states")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--dtype", choices=("auto", "bfloat16", "float32"), default="auto")
    return p.parse_args(argv)


def git_commit() -> str:
    """HEAD, with "+changes" where tracked files differ from it: the code that ran is then
    not exactly the commit's."""

    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, cwd=REPO_ROOT, check=True
        ).stdout.strip()

    try:
        head = git("rev-parse", "HEAD")
        return head + ("+changes" if git("status", "--porcelain", "--untracked-files=no") else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def encode(tokenizer: Any, example: Example, max_tokens: int) -> Encoded:
    """Prompt and continuation tokenised apart, as the server sees them: it tokenises the
    prompt alone and generates from there."""
    prompt = tokenizer(example.prompt, add_special_tokens=False)["input_ids"]
    target = tokenizer(example.target, add_special_tokens=False)["input_ids"]
    prompt = prompt[-(max_tokens - len(target)) :]  # cut the oldest demonstrations first
    return Encoded(prompt + target, [-100] * len(prompt) + target)


def corpus_digest(rows: list[Encoded]) -> str:
    """The training rows' hash, in training order: a resumed run must go on over the same."""
    digest = hashlib.sha256()
    for row in rows:
        digest.update(json.dumps([row.input_ids, row.labels]).encode())
    return digest.hexdigest()


def split_tensors(row: Encoded) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The prompt but its last token (run without gradients, for its KV cache), then that
    token and the continuation (with them): the last prompt position predicts the first
    continuation token."""
    cut = next(i for i, label in enumerate(row.labels) if label != -100) - 1
    context = torch.tensor([row.input_ids[:cut]])
    tail = torch.tensor([row.input_ids[cut:]])
    labels = torch.tensor([[-100, *row.input_ids[cut + 1 :]]])
    return context, tail, labels


def _dtype(name: str) -> torch.dtype:
    if name == "auto":
        return torch.bfloat16 if cpu_has_bf16() else torch.float32
    return {"bfloat16": torch.bfloat16, "float32": torch.float32}[name]


def loss_on(model: Any, row: Encoded, dtype: torch.dtype) -> torch.Tensor:
    """The continuation's mean token loss. The prompt runs without gradients and only its
    KV cache is kept: a prompt is most of an example's tokens, and a forward pass costs a
    third of a forward and backward one. The LoRA weights still learn at every continuation
    position; only the keys and values of prompt positions are left as the base computes
    them."""
    context, tail, labels = split_tensors(row)
    with torch.autocast("cpu", dtype=dtype, enabled=dtype != torch.float32):
        with torch.no_grad():
            # Only the cache is wanted: the LM head over every prompt position (a 49k-word
            # vocabulary) would be a fifth of the pass.
            past = model(input_ids=context, use_cache=True, logits_to_keep=1).cache
        out = model(input_ids=tail, cache=past, labels=labels, use_cache=False)
    loss: torch.Tensor = out.loss.float()
    return loss


@torch.no_grad()
def validation_loss(model: Any, rows: list[Encoded], dtype: torch.dtype) -> float:
    """Token-weighted mean loss over the held-out continuations."""
    model.eval()
    total, tokens = 0.0, 0
    for row in rows:
        n = sum(1 for label in row.labels if label != -100)
        total += float(loss_on(model, row, dtype)) * n
        tokens += n
    model.train()
    return total / max(tokens, 1)


def run(args: argparse.Namespace) -> dict[str, Any]:
    from peft import LoraConfig, PeftModel, get_peft_model
    from transformers import AutoModelForCausalLM, AutoTokenizer

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    started = time.monotonic()
    commit = git_commit()  # the code that runs, not the one checked out when it ends
    settings = LLMServerSettings()
    base = cached_checkpoint(settings.gguf_path or packaged_gguf(), settings.cache_dir)
    tokenizer = AutoTokenizer.from_pretrained(base)
    dtype = _dtype(args.dtype)

    train_rows = [encode(tokenizer, e, args.max_tokens) for e in examples(args.seed, args.examples)]
    val_rows = [
        encode(tokenizer, e, args.max_tokens)
        for e in examples(args.seed + VALIDATION_SEED_OFFSET, args.val_examples)
    ]
    random.Random(args.seed).shuffle(train_rows)
    corpus = corpus_digest(train_rows)
    total_steps = math.ceil(len(train_rows) / args.batch) * args.epochs

    model: Any = AutoModelForCausalLM.from_pretrained(base, dtype=torch.float32)
    state_dir = args.out / "state"
    progress_file = state_dir / "progress.json"
    progress: dict[str, Any] = {
        "step": 0,
        "val_loss_base": None,
        "seconds": 0.0,
        "corpus": corpus,
    }
    if progress_file.is_file():
        progress = json.loads(progress_file.read_text())
        if progress.get("corpus") != corpus:
            raise SystemExit(
                f"{state_dir} was trained on another corpus (a changed corpus.py, seed or "
                "--examples): delete it or pass another --out to start afresh"
            )
        model = PeftModel.from_pretrained(model, state_dir / "adapter", is_trainable=True)
        print(f"resuming at step {progress['step']} of {total_steps}", flush=True)
    else:
        progress["val_loss_base"] = validation_loss(model, val_rows, dtype)
        config = LoraConfig(
            r=args.lora_rank,
            lora_alpha=2 * args.lora_rank,
            lora_dropout=0.05,
            target_modules=LORA_TARGETS,
            task_type="CAUSAL_LM",
        )
        model = get_peft_model(model, config)
    optimiser = torch.optim.AdamW(
        [p for p in model.parameters() if p.requires_grad], lr=args.lr, weight_decay=0.0
    )
    if (state_dir / "optimiser.pt").is_file():
        optimiser.load_state_dict(torch.load(state_dir / "optimiser.pt", weights_only=True))
    warmup = max(1, min(30, total_steps // 20))
    budget_s = args.budget_minutes * 60

    def lr_at(step: int, spent_s: float) -> float:
        """Warm-up, then a cosine over the run: over the steps, or over the budget where the
        budget ends it first, so a budgeted run ends on a small learning rate too."""
        if step < warmup:
            return float(args.lr * (step + 1) / warmup)
        done = min(1.0, max(step / max(total_steps, 1), spent_s / budget_s))
        return float(args.lr * 0.5 * (1 + math.cos(math.pi * done)))

    def save_state() -> None:
        partial = state_dir.with_name("state.partial")
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        model.save_pretrained(partial / "adapter")
        torch.save(optimiser.state_dict(), partial / "optimiser.pt")
        write_json_atomic(partial / "progress.json", progress)
        shutil.rmtree(state_dir, ignore_errors=True)
        partial.rename(state_dir)

    session_start = time.monotonic()
    spent_before = float(progress["seconds"])
    model.train()
    bar = tqdm(total=total_steps, initial=progress["step"], desc="adapting", unit="step")
    running = None
    while progress["step"] < total_steps:
        if spent_before + time.monotonic() - session_start > budget_s:
            print("budget spent: stopping", flush=True)
            break
        step = progress["step"]
        first = (step * args.batch) % len(train_rows)
        batch = train_rows[first : first + args.batch]
        for group in optimiser.param_groups:
            group["lr"] = lr_at(step, spent_before + time.monotonic() - session_start)
        loss = torch.zeros(())
        for row in batch:  # gradients accumulate over the step's examples
            example_loss = loss_on(model, row, dtype) / len(batch)
            example_loss.backward()
            loss += example_loss.detach()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimiser.step()
        optimiser.zero_grad(set_to_none=True)
        running = float(loss) if running is None else 0.9 * running + 0.1 * float(loss)
        progress["step"] = step + 1
        progress["seconds"] = spent_before + time.monotonic() - session_start
        bar.update(1)
        bar.set_postfix(loss=f"{running:.3f}")
        if progress["step"] % args.save_every == 0:
            save_state()
    bar.close()
    save_state()

    val_loss = validation_loss(model, val_rows, dtype)
    manifest = {
        "base": str(base.name),
        "commit": commit,
        "settings": {
            k: str(v.relative_to(REPO_ROOT) if v.is_relative_to(REPO_ROOT) else v)
            if isinstance(v, Path)
            else v
            for k, v in vars(args).items()
        },
        "steps": progress["step"],
        "total_steps": total_steps,
        "examples_seen": progress["step"] * args.batch,
        "train_seconds": round(progress["seconds"], 1),
        "corpus_sha256": corpus,
        "val_loss_base": progress["val_loss_base"],
        "val_loss": val_loss,
        "wall_seconds_this_run": round(time.monotonic() - started, 1),
    }
    write_adapter(model, base.name, args.adapter_out, manifest)
    return manifest


def write_adapter(model: Any, base_name: str, folder: Path, manifest: dict[str, Any]) -> None:
    """The LoRA tensors in float16 (half the bytes, ~10 MB at rank 16; the server merges
    them into its float32 or bfloat16 base), peft's adapter_config.json and the manifest,
    replacing `folder` whole once complete."""
    from peft import get_peft_model_state_dict
    from safetensors.torch import save_file

    partial = folder.with_name(folder.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    tensors = {
        k: v.detach().to(torch.float16).contiguous()
        for k, v in get_peft_model_state_dict(model).items()
    }
    save_file(tensors, str(partial / "adapter_model.safetensors"), metadata={"format": "pt"})
    config = model.peft_config["default"]
    config.base_model_name_or_path = base_name  # not the local cache path it was read from
    config.save_pretrained(str(partial))
    write_json_atomic(partial / "manifest.json", manifest)
    shutil.rmtree(folder, ignore_errors=True)
    partial.rename(folder)


def main(argv: list[str] | None = None) -> int:
    manifest = run(parse_args(argv))
    print(json.dumps({k: manifest[k] for k in ("steps", "val_loss_base", "val_loss")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
