"""The token layout of System 2's traces, shared by training and search so that both read
the same contexts (section 3.4.3). The world model writes the next node as the lines that
change (scene_delta.py), and the search applies them to the parent.

    prefix(l, s0, z) = <bos> instruction <sep> s0 <sep> (<edge> e_0) ... (<edge> e_{k-1})
    node query       = prefix <node> n_k <edge>                  V(n_k) is read at this <edge>
    transition       = node query  e_k <node> delta(n_k -> n_{k+1}) <eos>
    done (goal)      = node query  <done> <eos>

The seed conditions on the instruction l, the initial scene s0 and the context z_{0:k-1};
here z keeps the edges taken so far and the current node (the context update z' = [z, e, n]
of App. B, with the older nodes dropped to keep sequences short: a scene graph is ~120
tokens). The order is Algorithm 1's (propose an edge from n_p, then predict the child node),
and the LM loss covers both factors of section 3.4.3's L_LM: the edge given the node and the
next node given (node, edge), each with its terminator. When a sequence would not fit the
context window, the oldest edges of the history go first, then s0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from services.planner.engine.text.scene_delta import scene_delta
from services.planner.engine.text.tokenizer import TokenCodec
from shared.scene_text import DONE_EDGE

EDGE_ALLOWANCE = 24  # tokens kept free for an edge when fitting a prefix


@dataclass(frozen=True)
class PlanContext:
    """What a node is conditioned on besides its own scene graph: l, s0 and the edges so far."""

    instruction: str
    scene: str
    history: tuple[str, ...] = ()

    def then(self, edge: str) -> PlanContext:
        return PlanContext(self.instruction, self.scene, (*self.history, edge))


@dataclass(frozen=True)
class TokenSequence:
    ids: list[int]
    loss_mask: list[bool]  # True where the token is a training target of the LM loss
    value_position: int  # index of the <edge> after the node: where V(n_k) is read


class ContextOverflow(ValueError):
    """A scene graph (node) too long for the planner's context: the caller's input, not a bug."""


def _prefix(tok: TokenCodec, ctx: PlanContext, history: tuple[str, ...], scene: bool) -> list[int]:
    ids = [tok.bos_id, *tok.encode(ctx.instruction), tok.sep_id]
    if scene:
        ids += tok.encode(ctx.scene)
    ids.append(tok.sep_id)
    for edge in history:
        ids += [tok.edge_id, *tok.encode(edge)]
    return ids


def fitted_prefix(
    tok: TokenCodec, ctx: PlanContext, node_ids: Sequence[int], limit: int
) -> list[int]:
    """The prefix of a node: the longest (oldest edges dropped first, then s0) that leaves
    room for the node, an edge and a next node as long as this one. It depends on the
    context and the node only, so training traces, edge proposals, the world model's
    prompt and V(n) all see the same prefix of the same node."""
    tail = 2 * len(node_ids) + EDGE_ALLOWANCE + 4
    history = ctx.history
    for keep_scene in (True, False):
        for start in range(len(history) + 1):
            ids = _prefix(tok, ctx, history[start:], keep_scene)
            if len(ids) + tail <= limit:
                return ids
    minimal = _prefix(tok, ctx, (), False)
    if len(minimal) + len(node_ids) + 2 > limit:
        raise ContextOverflow(
            f"a node of {len(node_ids)} tokens does not fit a context of {limit} tokens; "
            "raise the model's context_length"
        )
    return minimal


def node_query(tok: TokenCodec, ctx: PlanContext, node: str, limit: int) -> list[int]:
    """`prefix <node> n <edge>`: the prompt of edge proposals and of V(n)."""
    node_ids = tok.encode(node)
    return [*fitted_prefix(tok, ctx, node_ids, limit), tok.node_id, *node_ids, tok.edge_id]


def child_query(tok: TokenCodec, ctx: PlanContext, node: str, edge: str, limit: int) -> list[int]:
    """`prefix <node> n <edge> e <node>`: the prompt of the world model's next node."""
    return [*node_query(tok, ctx, node, limit), *tok.encode(edge), tok.node_id]


def transition_sequence(
    tok: TokenCodec, ctx: PlanContext, node: str, edge: str, next_node: str | None, limit: int
) -> TokenSequence:
    """One training trace. `next_node=None` with `edge=<done>` is the goal row: the node
    reached the goal and the LM learns to say so. A trace longer than the context loses
    its last tokens."""
    edge_ids = tok.encode(edge)
    if next_node is None:
        if edge != DONE_EDGE:
            raise ValueError("only the done edge has no next node")
        targets = [*edge_ids, tok.eos_id]
    else:
        delta = tok.encode(scene_delta(node, next_node))
        targets = [*edge_ids, tok.node_id, *delta, tok.eos_id]
    query = node_query(tok, ctx, node, limit)
    ids = (query + targets)[:limit]
    mask = ([False] * len(query) + [True] * len(targets))[:limit]
    return TokenSequence(ids, mask, value_position=len(query) - 1)
