"""Training items and batches of System 2 (section 3.4.3, App. B).

Each transition gives one item: its trace (LM loss on e_k and n_{k+1}), the position where
V(n_k) is read, its first-exit reward and terminal flag, and, when it continues, the node
query of n_{k+1} whose V under the EMA target network bootstraps y_k. The last transition of
an episode adds a boundary item on the node it entered (App. B, Eq. B.3's boundary
conditions V = 1 on G and V = 0 on F): on success the trace `n_K <done>` (so the LM also
learns to say the goal is reached, section 3.4.3's e_k = <done>) with V(n_K) -> 1, on
failure the node alone (no LM target: what follows a failure is not a plan) with V -> 0.
Without these the value head would never see the goal or failure nodes that the world model
predicts during search.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import torch

from services.planner.engine.data.dataset import Transition
from services.planner.engine.text.sequences import TokenSequence, node_query, transition_sequence
from services.planner.engine.text.tokenizer import TokenCodec
from shared.scene_text import DONE_EDGE


@dataclass(frozen=True)
class TrainingItem:
    sequence: TokenSequence
    reward: float
    terminal: bool
    next_query: list[int] | None  # prompt of V_theta'(n_{k+1}); None when the step ends
    fixed_target: float | None = None  # a boundary item's V target


def build_items(
    transitions: Sequence[Transition], tok: TokenCodec, limit: int
) -> list[TrainingItem]:
    items = []
    for t in transitions:
        seq = transition_sequence(tok, t.context, t.node, t.edge, t.next_node, limit)
        nxt = None if t.terminal else node_query(tok, t.next_context, t.next_node, limit)
        items.append(TrainingItem(seq, t.reward, t.terminal, nxt))
        if not t.terminal:
            continue
        if t.outcome == "success":
            goal = transition_sequence(tok, t.next_context, t.next_node, DONE_EDGE, None, limit)
            items.append(TrainingItem(goal, 1.0, True, None, fixed_target=1.0))
        elif t.outcome == "failure":
            query = node_query(tok, t.next_context, t.next_node, limit)
            failed = TokenSequence(query, [False] * len(query), len(query) - 1)
            items.append(TrainingItem(failed, 0.0, True, None, fixed_target=0.0))
    return items


@dataclass
class Batch:
    ids: torch.Tensor  # (b, length), right-padded
    loss_mask: torch.Tensor  # (b, length) bool: LM targets
    value_positions: torch.Tensor  # (b,)
    rewards: torch.Tensor  # (b,)
    terminals: torch.Tensor  # (b,)
    fixed_targets: torch.Tensor  # (b,)
    fixed_mask: torch.Tensor  # (b,) bool
    next_ids: torch.Tensor  # (m, length'), the node queries of the continuing items
    next_rows: torch.Tensor  # (m,) their rows in the batch
    next_positions: torch.Tensor  # (m,) their last tokens

    def to(self, device: str | torch.device) -> Batch:
        return replace(self, **{f.name: getattr(self, f.name).to(device) for f in fields(self)})


def _padded(seqs: Sequence[list[int]], pad: int) -> torch.Tensor:
    out = torch.full((len(seqs), max((len(s) for s in seqs), default=1)), pad, dtype=torch.long)
    for i, s in enumerate(seqs):
        out[i, : len(s)] = torch.tensor(s, dtype=torch.long)
    return out


def collate(items: Sequence[TrainingItem], pad_id: int) -> Batch:
    seqs = [it.sequence for it in items]
    ids = _padded([s.ids for s in seqs], pad_id)
    mask = torch.zeros_like(ids, dtype=torch.bool)
    for i, s in enumerate(seqs):
        mask[i, : len(s.loss_mask)] = torch.tensor(s.loss_mask, dtype=torch.bool)
    continuing = [i for i, it in enumerate(items) if it.next_query is not None]
    queries = [items[i].next_query or [] for i in continuing]
    return Batch(
        ids=ids,
        loss_mask=mask,
        value_positions=torch.tensor([s.value_position for s in seqs]),
        rewards=torch.tensor([it.reward for it in items]),
        terminals=torch.tensor([it.terminal for it in items], dtype=torch.float32),
        fixed_targets=torch.tensor([it.fixed_target or 0.0 for it in items]),
        fixed_mask=torch.tensor([it.fixed_target is not None for it in items]),
        next_ids=_padded(queries, pad_id),
        next_rows=torch.tensor(continuing, dtype=torch.long),
        next_positions=torch.tensor([len(q) - 1 for q in queries], dtype=torch.long),
    )
