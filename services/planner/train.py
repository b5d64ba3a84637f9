"""`python -m services.planner.train`: train System 2 for every task and variant on the
demonstration datasets (`make data`), one checkpoint folder per (task, variant), and
print the held-out metrics side by side. Finished checkpoints are kept (delete the folder
to retrain); an interrupted run resumes where it stopped.

    .venv/bin/python -m services.planner.train                    # all tasks, all variants
    .venv/bin/python -m services.planner.train --task plug_insertion --variant full --steps 400

The pretrained backbone (a causal LM with LoRA adapters, engine/model/pretrained.py)
is for a machine with the compute; give it its own folder:

    .venv/bin/python -m services.planner.train --backbone pretrained-lora --pretrained smollm2 \
        --device cuda --out .cache/checkpoints-lora/planner
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
from pathlib import Path
from typing import Any

import torch

from services.planner.engine.data.dataset import Transition
from services.planner.engine.model.backbones import BACKBONES, TINY
from services.planner.engine.training.training import TrainingConfig, train_planner
from services.planner.engine.variants import VARIANTS
from shared.atomic_files import write_json_atomic
from shared.file_digest import file_sha256

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA_DIR = Path(os.environ.get("HRI_DATA_DIR", REPO_ROOT / ".cache" / "datasets"))
CHECKPOINT_DIR = (
    Path(os.environ.get("HRI_CHECKPOINT_DIR", REPO_ROOT / ".cache" / "checkpoints")) / "planner"
)
TASKS = ("plug_insertion", "drawer_packing")


def _provenance(data: Path) -> dict[str, Any]:
    """What the manifest needs to reproduce the run: the command, the data file and the
    dataset's own manifest (its seeds and counts), as written by `make data`."""
    dataset_manifest = data.parent / "manifest.json"
    return {
        "command": shlex.join(
            [Path(sys.executable).name, "-m", "services.planner.train", *sys.argv[1:]]
        ),
        "data": {"path": str(data), "sha256": file_sha256(data)},
        "dataset": json.loads(dataset_manifest.read_text()) if dataset_manifest.exists() else None,
    }


def _training_split(data: Path, out: Path) -> list[Transition]:
    """A kept checkpoint's own training transitions (its manifest's split and variant)."""
    from services.planner.engine.data.dataset import (
        read_transitions,
        split_episodes,
        successful_only,
    )
    from services.planner.engine.variants import get_variant

    training = json.loads((out / "manifest.json").read_text())["training"]
    train, _ = split_episodes(
        read_transitions(data), training["holdout_fraction"], training["seed"]
    )
    if not get_variant(training["variant"]).train_on_failures:
        train = successful_only(train)
    return train


def refresh_grammar(data: Path, out: Path) -> None:
    """Rebuild a kept checkpoint's grammar.json (forms, constants, preconditions) from its own
    training split; the weights do not depend on it."""
    from services.planner.engine.checkpoint import GRAMMAR
    from services.planner.engine.data.dataset import end_scenes, grammar_examples, shortest_success
    from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar

    train = _training_split(data, out)
    grammar = SubgoalGrammar.from_examples(
        grammar_examples(train), shortest_success(train), *end_scenes(train)
    )
    (out / GRAMMAR).write_text(json.dumps(grammar.to_json(), indent=2))
    print(f"{out}: grammar rebuilt ({sum(map(len, grammar.requires.values()))} preconditions)")


def add_drafter(data: Path, out: Path) -> None:
    """Write a kept checkpoint's drafter.json from its own training split (checkpoints from
    before drafters decode a token per forward; the weights do not depend on it)."""
    from services.planner.engine.checkpoint import save_drafter
    from services.planner.engine.model.drafter import build_drafter
    from services.planner.engine.text.tokenizer import PlannerTokenizer

    drafter = build_drafter(
        _training_split(data, out), PlannerTokenizer.load(out / "tokenizer.json")
    )
    save_drafter(out, drafter)
    print(f"{out}: drafter written ({len(drafter.table)} contexts)")


def _finished(checkpoint: Path) -> bool:
    """A checkpoint whose training ran to the end (its manifest carries the provenance)."""
    manifest = checkpoint / "manifest.json"
    return manifest.exists() and "provenance" in json.loads(manifest.read_text())


def _kind(checkpoint: Path) -> str:
    backbone = json.loads((checkpoint / "manifest.json").read_text()).get("backbone", {})
    return str(backbone.get("kind", TINY))


def _trained_twin(task: str, variant: str, root: Path, kind: str = "tiny") -> Path | None:
    """A finished checkpoint of an earlier variant with the same training recipe (data and
    losses). Chain and Tree both learn from the success traces with the LM loss alone and
    differ only in how they search; trained on the same seed their weights are byte for byte
    the same (checked), so the second is a copy, not another twelve minutes of training."""
    from services.planner.engine.variants import get_variant

    recipe = get_variant(variant)
    for name, other in VARIANTS.items():
        if name == variant:
            return None
        same = (other.train_on_failures, other.value_loss) == (
            recipe.train_on_failures,
            recipe.value_loss,
        )
        source = root / f"{task}-{name}"
        if same and _finished(source) and _kind(source) == kind:
            return source
    return None


def _share_weights(source: Path, out: Path, variant: str) -> dict[str, Any]:
    from services.planner.engine.checkpoint import DRAFTER, GRAMMAR, MANIFEST, TOKENIZER, WEIGHTS

    out.mkdir(parents=True, exist_ok=True)
    for name in (WEIGHTS, TOKENIZER, GRAMMAR, DRAFTER):
        if (source / name).exists():
            shutil.copyfile(source / name, out / name)
    manifest = json.loads((source / MANIFEST).read_text())
    manifest["variant"] = variant
    manifest["training"] = {**manifest.get("training", {}), "variant": variant}
    manifest["weights_of"] = source.name  # the same recipe, trained once
    write_json_atomic(out / MANIFEST, manifest)
    print(f"{out.name}: the weights of {source.name} (the same training recipe)")
    return dict(manifest.get("metrics", {}))


def train_one(task: str, variant: str, args: argparse.Namespace) -> dict[str, Any]:
    data = args.data / task / "sys2.jsonl"
    if not data.exists():
        raise SystemExit(f"no {data}: run `make data` first")
    out = args.out / f"{task}-{variant}"
    manifest_path = out / "manifest.json"
    if _finished(out) and _kind(out) != args.backbone:
        raise SystemExit(
            f"{out} holds a {_kind(out)} planner, not {args.backbone}: pass another --out"
        )
    if _finished(out):
        if args.refresh_grammar:
            refresh_grammar(data, out)
        if not (out / "drafter.json").exists():
            add_drafter(data, out)
        print(f"{task}/{variant}: kept {out} (delete it to retrain)")
        return dict(json.loads(manifest_path.read_text()).get("metrics", {}))
    twin = _trained_twin(task, variant, args.out, args.backbone)
    if twin is not None:
        return _share_weights(twin, out, variant)
    config = TrainingConfig(
        variant=variant,
        steps=args.steps,
        seed=args.seed,
        backbone_kind=args.backbone,
        pretrained=args.pretrained,
        lora_rank=args.lora_rank,
        device=args.device,
        name_dropout=args.name_dropout,
        value_weight=args.value_weight,
        **({"batch_size": args.batch_size} if args.batch_size else {}),
    )
    print(f"{task}/{variant}: training into {out}", flush=True)
    result = train_planner(data, out, config)
    manifest = json.loads(manifest_path.read_text())
    manifest["provenance"] = _provenance(data)
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    return result.metrics


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--task", choices=[*TASKS, "all"], default="all")
    parser.add_argument("--variant", choices=[*VARIANTS, "all"], default="all")
    parser.add_argument("--steps", type=int, default=None, help="override the epochs")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--out", type=Path, default=CHECKPOINT_DIR)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--backbone", choices=list(BACKBONES), default=TINY)
    parser.add_argument(
        "--pretrained",
        default="smollm2",
        help="pretrained-lora: 'smollm2' (packaged) or a local transformers checkpoint folder",
    )
    parser.add_argument("--lora-rank", type=int, default=8)
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--device", default="cpu", help="where training runs (cpu, cuda, ...)")
    parser.add_argument(
        "--name-dropout",
        type=float,
        default=TrainingConfig.name_dropout,
        help="rate at which a name word is swapped for a placeholder (novel_names.py)",
    )
    parser.add_argument(
        "--value-weight",
        type=float,
        default=TrainingConfig.value_weight,
        help="lambda of L_LM + lambda L_val: the value loss is far smaller than the LM's",
    )
    parser.add_argument(
        "--refresh-grammar",
        action="store_true",
        help="rebuild grammar.json of kept checkpoints (after a grammar change; no retraining)",
    )
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    tasks = TASKS if args.task == "all" else (args.task,)
    variants = tuple(VARIANTS) if args.variant == "all" else (args.variant,)
    rows = [(t, v, train_one(t, v, args)) for t in tasks for v in variants]
    header = ("task", "variant", "steps", "lm", "held-out lm", "value acc", "s")
    print("\n{:<16}{:<8}{:>7}{:>8}{:>13}{:>11}{:>8}".format(*header))
    for task, variant, m in rows:
        held = m.get("heldout", {})
        value = held.get("value_accuracy")
        print(
            f"{task:<16}{variant:<8}{m.get('steps', 0):>7}{m.get('train_lm_loss') or 0:>8.3f}"
            f"{held.get('lm_loss') or 0:>13.3f}{'-' if value is None else f'{value:.3f}':>11}"
            f"{m.get('seconds', 0):>8.0f}"
        )


if __name__ == "__main__":
    main()
