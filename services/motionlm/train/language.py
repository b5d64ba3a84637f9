"""`python -m services.motionlm.train.language`: train MoLaM's language model, stage 2
(`align`, Table D.6 with LoRA) or stage 3 (`instruct`, Table D.7 and the conversations),
on a motion corpus's train split coded by the frozen tokenizer (stage 1).

    .venv/bin/python -m services.motionlm.train.language --stage align \\
        --data .cache/datasets/motion/synthetic --tokenizer .cache/checkpoints/motionlm/tokenizer \\
        --init packaged --out .cache/checkpoints/motionlm/align --budget-minutes 30 --threads 2
    .venv/bin/python -m services.motionlm.train.language --stage instruct \\
        --data .cache/datasets/motion/synthetic --tokenizer .cache/checkpoints/motionlm/tokenizer \\
        --init .cache/checkpoints/motionlm/align --out .cache/checkpoints/motionlm/molam \\
        --budget-minutes 30 --lora

By default (the packaged backbone or any base that can be rebuilt) both stages train LoRA
adapters and the new tokens' rows only and language/ holds a delta of a few MB (delta.py);
`--merged` is the seed's recipe (D.8: stage 2's tables in full, stage 3 every parameter
unless `--lora`), saved as the whole merged model; `--full` implies it.

`--out` ends up a bundle (`MotionLanguageEngine.load(out)`): tokenizer/, language/ and
bundle.json, beside the resumption state (training_state.*) and training_log.jsonl (the
command, the git commit, a loss per step). The corpus' codes are computed once and cached
in <out>/../motion_codes/ (one npz per split and tokenizer), shared by both stages. Run the
same command again to resume; `--budget-minutes` counts training time over resumptions.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import torch

from services.motionlm.engine.data.corpus import default_root, load_split
from services.motionlm.engine.language.backbone import (
    PACKAGED,
    LoraSettings,
    build_language_model,
)
from services.motionlm.engine.language.bundle import LANGUAGE_DIR, read_bundle_info, write_bundle
from services.motionlm.engine.language.corpus_codes import cached_codes, tokenizer_fingerprint
from services.motionlm.engine.language.training import (
    STAGES,
    LanguageTrainingConfig,
    train_language_model,
)
from services.motionlm.engine.language.training_examples import ExampleSource
from services.motionlm.engine.language.vocabulary import VOCABULARY_FILE, VocabularyConfig
from shared.cpu_features import PRECISIONS, resolve_precision
from shared.domain_errors import DomainError

REPO_ROOT = Path(__file__).resolve().parents[3]
CODES_DIR = "motion_codes"


def git_commit() -> str:
    def git(*args: str) -> str:
        done = subprocess.run(["git", *args], cwd=REPO_ROOT, capture_output=True, text=True)
        return done.stdout.strip() if done.returncode == 0 else ""

    commit = git("rev-parse", "HEAD") or "unknown"
    return commit + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def resolve_init(init: str) -> tuple[str, list[Any]]:
    """The backbone to start from and the stages it already went through: 'packaged', a
    bundle (its language/), a saved motion LM or a transformers folder."""
    if init == PACKAGED:
        return PACKAGED, []
    folder = Path(init)
    if (folder / LANGUAGE_DIR / VOCABULARY_FILE).is_file():
        return str(folder / LANGUAGE_DIR), list(read_bundle_info(folder).get("stages", []))
    return str(folder), []


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--stage", choices=sorted(STAGES), required=True)
    p.add_argument(
        "--data", type=Path, default=None, help="corpus root (default: make motion-data's)"
    )
    p.add_argument("--split", default="train")
    p.add_argument("--tokenizer", type=Path, required=True, help="a trained MotionTokenizer folder")
    p.add_argument("--init", default=PACKAGED, help="'packaged', a bundle or a model folder")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--budget-minutes", type=float, default=None)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--max-len", type=int, default=1024)
    p.add_argument("--batch", type=int, default=1, help="packed rows per micro-batch")
    p.add_argument("--accumulate", type=int, default=1)
    p.add_argument("--steps", type=int, default=None, help="schedule horizon (default: epochs)")
    p.add_argument("--epochs", type=float, default=1.0)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--checkpoint-every", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--precision",
        choices=["auto", *PRECISIONS],
        default="auto",
        help="bfloat16 autocast, or float32; auto (the default): bfloat16 where the CPU has "
        "bf16 units (AVX512-BF16, AMX), float32 where bf16 would be emulated and slow",
    )
    p.add_argument("--no-packing", action="store_true")
    adapter = p.add_mutually_exclusive_group()
    adapter.add_argument("--lora", dest="lora", action="store_true", default=None)
    adapter.add_argument("--full", dest="lora", action="store_false")
    form = p.add_mutually_exclusive_group()
    form.add_argument(
        "--delta",
        dest="delta",
        action="store_true",
        default=None,
        help="LoRA and the new rows only, saved as a delta (the default where it can be)",
    )
    form.add_argument(
        "--merged", dest="delta", action="store_false", help="the seed's recipe, saved merged"
    )
    p.add_argument("--lora-rank", type=int, default=8)
    p.add_argument(
        "--max-clips", type=int, default=None, help="the first N clips (and their conversations)"
    )
    return p.parse_args(argv)


def run(args: argparse.Namespace) -> dict[str, Any]:
    torch.set_num_threads(args.threads)
    split = load_split(args.data or default_root(), args.split)
    from services.motionlm.engine.tokenizer import MotionTokenizer

    tokenizer = MotionTokenizer.load(args.tokenizer)
    cache = Path(args.out).resolve().parent / CODES_DIR
    codes = cached_codes(cache, split, tokenizer_fingerprint(args.tokenizer), lambda: tokenizer)
    config = LanguageTrainingConfig(
        stage=args.stage,
        max_len=args.max_len,
        batch=args.batch,
        accumulate=args.accumulate,
        learning_rate=args.lr,
        epochs=args.epochs,
        steps=args.steps,
        lora=args.lora,
        delta=False if args.lora is False and args.delta is None else args.delta,
        lora_settings=LoraSettings(rank=args.lora_rank, alpha=2 * args.lora_rank),
        packing=not args.no_packing,
        bf16=resolve_precision(args.precision) == "bfloat16",
        checkpoint_every=args.checkpoint_every,
        seed=args.seed,
        budget_minutes=args.budget_minutes,
    )
    base, earlier = resolve_init(args.init)
    vocabulary = VocabularyConfig(tokenizer.config.codebook_size, tokenizer.config.depth)
    lm = build_language_model(base, vocabulary, seed=args.seed)
    clips = split.clips[: args.max_clips] if args.max_clips else split.clips
    kept = {c.clip_id for c in clips}
    conversations = [
        c
        for c in (split.conversations if config.recipe.instruct else [])
        if set(c.motion_ids) <= kept
    ]
    source = ExampleSource(clips, codes, conversations)
    command = shlex.join(
        [Path(sys.executable).name, "-m", "services.motionlm.train.language", *sys.argv[1:]]
    )
    commit = git_commit()
    result = train_language_model(lm, source, config, args.out, command=command, commit=commit)
    summary = {
        "stage": args.stage,
        "init": args.init,
        "steps": result.progress.step,
        "finished": result.progress.finished,
        "final_loss": result.progress.losses[-1] if result.progress.losses else None,
        "tokens_per_second": round(result.tokens_per_second, 1),
        "lora": config.uses_lora or lm.delta,
        "delta": lm.delta,
        "command": command,
        "commit": commit,
    }
    write_bundle(args.out, args.tokenizer, summary, earlier)
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        summary = run(args)
    except DomainError as error:
        print(f"error: {error.message}", file=sys.stderr)
        return 2
    print(" ".join(f"{k}={v}" for k, v in summary.items() if k != "command"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
