"""System 2's two backbones side by side: the tiny default and a pretrained causal LM with
LoRA adapters (services/planner/engine/pretrained.py), on the same batch of D_sys2 traces:
trained parameters, the first LM loss (before any step: what the LM's embeddings bring),
one training step (forward, backward, AdamW) and one V forward over the batch's node
queries.

    .venv/bin/python bench/planner_backbones.py [--task plug_insertion] [--batch 4] \\
        [--pretrained smollm2] [--device cpu] [--threads 2]

Needs the datasets (`make data`). The tiny model is untrained here (its first loss is about
ln(vocabulary)); the figures are about cost, not quality.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import torch
from _processes import LOG_DIR  # noqa: F401  (puts the repository on sys.path)

from services.planner.engine.backbones import PlannerNetwork
from services.planner.engine.dataset import read_transitions
from services.planner.engine.model import BackboneConfig, TinyCausalPlanner, parameter_count
from services.planner.engine.objective import LossWeights, planner_losses
from services.planner.engine.pretrained import LoraConfig, PretrainedLoraPlanner
from services.planner.engine.tokenizer import PlannerTokenizer
from services.planner.engine.training_data import Batch, build_items, collate
from services.planner.train import DATA_DIR


def _measure(net: PlannerNetwork, batch: Batch, repeats: int) -> tuple[float, float, float]:
    """The first LM loss, then the best of `repeats` training steps and V forwards (s)."""
    target = copy.deepcopy(net).requires_grad_(False)
    optimizer = torch.optim.AdamW(net.parameters(), lr=1e-4)
    with torch.no_grad():
        first = planner_losses(net, target, batch, LossWeights()).lm.item()
    steps, forwards = [], []
    for _ in range(repeats):
        started = time.perf_counter()
        losses = planner_losses(net, target, batch, LossWeights())
        optimizer.zero_grad()
        losses.total.backward()
        optimizer.step()
        steps.append(time.perf_counter() - started)
        started = time.perf_counter()
        with torch.no_grad():
            net(batch.next_ids)
        forwards.append(time.perf_counter() - started)
    return first, min(steps), min(forwards)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="plug_insertion")
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--pretrained", default="smollm2")
    parser.add_argument("--rank", type=int, default=8)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    data = args.data / args.task / "sys2.jsonl"
    transitions = read_transitions(data)
    tok = PlannerTokenizer.from_sys2_file(data)
    items = build_items(transitions[: 4 * args.batch], tok, 512)[: args.batch]
    batch = collate(items, tok.pad_id).to(args.device)
    torch.manual_seed(0)
    networks: dict[str, PlannerNetwork] = {
        "tiny": TinyCausalPlanner(BackboneConfig(len(tok))),
        f"{args.pretrained}+lora{args.rank}": PretrainedLoraPlanner.build(
            LoraConfig(base=args.pretrained, rank=args.rank), tok
        ),
    }
    print(f"{args.task}: batch of {len(items)} traces, {batch.ids.shape[1]} tokens, {args.device}")
    header = ("backbone", "trained params", "first LM loss", "train step", "V fwd")
    print("{:<20}{:>16}{:>15}{:>12}{:>9}".format(*header))
    for name, net in networks.items():
        first, train_s, value_s = _measure(net.to(args.device), batch, args.repeats)
        print(
            f"{name:<20}{parameter_count(net):>16,}{first:>15.3f}{train_s:>11.2f}s{value_s:>8.2f}s"
        )


if __name__ == "__main__":
    main()
