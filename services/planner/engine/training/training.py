"""Train System 2 on D_sys2 (section 3.4.3; variants of section 3.5, Table 3.1).

    from pathlib import Path
    from services.planner.engine.training.training import TrainingConfig, train_planner
    result = train_planner(Path(".cache/datasets/plug_insertion/sys2.jsonl"),
                           Path(".cache/planner/plug-full"), TrainingConfig(variant="full"))
    result.metrics["heldout"]["value_accuracy"]

Episodes are split into train and held-out first (dataset.split_episodes); Chain and Tree
then keep the successful training episodes only and train the LM alone, Full trains on all
of them with L_LM + lambda L_val and an EMA target network. Full's LM (edge proposals and
world model) learns from the failed traces too: section 3.4.3 takes L_LM over all of D_sys2,
and proposing what failed is harmless once V can rank it low. The run is deterministic given
`seed` (model init, episode split and batch order all derive from it) and resumable: the
state is written every `checkpoint_every` steps and a second call with the same directory,
data and config continues from there. The final checkpoint (checkpoint.py) holds the
weights, tokenizer, grammar and a manifest with the config and metrics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch

from services.planner.engine import checkpoint as ckpt
from services.planner.engine.data.dataset import (
    Transition,
    read_transitions,
    split_episodes,
    successful_only,
)
from services.planner.engine.data.novel_names import NameDropout, replace_names, vocabulary_knows
from services.planner.engine.model.drafter import build_drafter
from services.planner.engine.model.tiny import parameter_count
from services.planner.engine.text.tokenizer import PlannerTokenizer
from services.planner.engine.training.evaluation import heldout_metrics
from services.planner.engine.training.expectile_loss import ema_update
from services.planner.engine.training.objective import Losses, LossWeights, planner_losses
from services.planner.engine.training.training_config import TrainingConfig
from services.planner.engine.training.training_data import Batch, TrainingItem, build_items, collate
from services.planner.engine.training.training_state import TrainingRun, save_run, start_run
from services.planner.engine.variants import get_variant

__all__ = ["TrainingConfig", "TrainingResult", "train_planner"]


@dataclass
class TrainingResult:
    directory: Path
    metrics: dict[str, Any] = field(default_factory=dict)


def _batch_indices(n: int, batch_size: int, seed: int, step: int) -> list[int]:
    """The batch of `step`: epochs are fresh permutations seeded by (seed, epoch)."""
    epoch, i = divmod(step, math.ceil(n / batch_size))
    order = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 1_000_003 + epoch))
    return order[i * batch_size : (i + 1) * batch_size].tolist()


class EpochItems:
    """The training items of each epoch: the transitions under that epoch's name-dropout
    draw (novel_names.py), seeded by (seed, epoch) so a resumed run sees the same ones."""

    def __init__(
        self, train: Sequence[Transition], tok: PlannerTokenizer, config: TrainingConfig
    ) -> None:
        self.train, self.tok, self.config = train, tok, config
        knows = vocabulary_knows(tok.vocabulary)
        rate = config.name_dropout if knows is not None else 0.0
        self.dropout = NameDropout.from_scenes({t.scene for t in train}, rate)
        self._epoch, self._items = -1, build_items(train, tok, config.context_length)

    def __len__(self) -> int:
        return len(self._items)  # a draw changes texts, it never adds or drops an item

    def epoch(self, epoch: int) -> list[TrainingItem]:
        if epoch != self._epoch and self.dropout.words:
            drawn = replace_names(self.train, self.dropout, self.config.seed * 7919 + epoch)
            self._items = build_items(drawn, self.tok, self.config.context_length)
        self._epoch = epoch
        return self._items


def _learning_rate(config: TrainingConfig, step: int, total: int) -> float:
    warm = min(1.0, (step + 1) / max(1, config.warmup_steps))
    return config.learning_rate * warm * (0.1 + 0.45 * (1.0 + math.cos(math.pi * step / total)))


def _progress(total: int, initial: int, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, desc="planner", unit="step")


def _train_step(
    run: TrainingRun, batch: Batch, config: TrainingConfig, weights: LossWeights, total: int
) -> Losses:
    for group in run.optimizer.param_groups:
        group["lr"] = _learning_rate(config, run.step, total)
    losses = planner_losses(run.model, run.target, batch, weights)
    run.optimizer.zero_grad(set_to_none=True)
    losses.total.backward()
    torch.nn.utils.clip_grad_norm_(run.model.parameters(), config.grad_clip)
    run.optimizer.step()
    if run.target is not None:
        ema_update(run.target, run.model, config.ema_decay)  # theta' <- EMA of theta
    run.step += 1
    run.history["lm"].append(losses.lm.detach().item())
    run.history["value"].append(losses.value.detach().item())
    return losses


def train_planner(
    data: Path | Sequence[Transition],
    out_dir: Path,
    config: TrainingConfig | None = None,
    *,
    progress: bool = True,
) -> TrainingResult:
    config = config or TrainingConfig()
    started = time.perf_counter()
    variant = get_variant(config.variant)
    transitions = read_transitions(data) if isinstance(data, Path) else list(data)
    train, heldout = split_episodes(transitions, config.holdout_fraction, config.seed)
    if not variant.train_on_failures:
        train = successful_only(train)
    if not train:
        raise ValueError("no training transitions left after the held-out split and variant filter")
    out_dir.mkdir(parents=True, exist_ok=True)
    run = start_run(out_dir, config, train)
    items = EpochItems(train, run.tok, config)
    total, resumed_at = config.total_steps(len(items)), run.step
    per_epoch = math.ceil(len(items) / config.batch_size)
    weights = LossWeights(config.value_weight, config.gamma, config.tau_e)
    bar = _progress(total, run.step, progress)
    run.model.train()
    while run.step < total:
        chosen = _batch_indices(len(items), config.batch_size, config.seed, run.step)
        epoch_items = items.epoch(run.step // per_epoch)
        batch = collate([epoch_items[i] for i in chosen], run.tok.pad_id).to(config.device)
        _train_step(run, batch, config, weights, total)
        lm, value = run.history["lm"][-1], run.history["value"][-1]
        if bar is not None:
            bar.update()
            bar.set_postfix(lm=f"{lm:.3f}", value=f"{value:.4f}")
        elif progress and run.step % config.log_every == 0:
            print(f"planner step {run.step}/{total} lm={lm:.3f} value={value:.4f}")
        if run.step % config.checkpoint_every == 0 or run.step == total:
            save_run(out_dir, run)
    if bar is not None:
        bar.close()
    run.model.to("cpu")  # held-out metrics and the checkpoint are computed on the CPU
    return _finish(
        out_dir,
        config,
        run,
        train,
        heldout,
        items=items,
        resumed_at=resumed_at,
        started=started,
    )


def _finish(
    out: Path,
    config: TrainingConfig,
    run: TrainingRun,
    train: Sequence[Transition],
    heldout: Sequence[Transition],
    *,
    items: EpochItems,
    resumed_at: int,
    started: float,
) -> TrainingResult:
    window = max(1, config.log_every)
    lm, value = run.history["lm"][-window:], run.history["value"][-window:]
    metrics = {
        "variant": config.variant,
        "steps": run.step,
        "resumed_at": resumed_at,
        "train_episodes": len({t.key for t in train}),
        "train_items": len(items),
        "parameters": parameter_count(run.model),
        "vocabulary": len(run.tok),
        "name_dropout_words": sorted(items.dropout.words),
        "train_lm_loss": sum(lm) / len(lm) if lm else None,
        "train_value_loss": sum(value) / len(value) if value else None,
        "first_lm_loss": run.history["lm"][0] if run.history["lm"] else None,
        "heldout": heldout_metrics(run.model, run.tok, heldout, get_variant(config.variant)),
        "seconds": round(time.perf_counter() - started, 2),
    }
    extra = {"training": asdict(config), "metrics": metrics}
    drafter = build_drafter(train, run.tok)
    ckpt.save_checkpoint(
        out, run.model, run.tok, run.grammar, variant=config.variant, drafter=drafter, extra=extra
    )
    return TrainingResult(out, metrics)
