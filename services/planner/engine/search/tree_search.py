"""Algorithm 1, "VINE: Batched Tree Search with Learned V" (section 3.4.3).

    1  T = {n_0}; N = W = Q = 0 everywhere
    2  for t = 1..T:
    3    F <- frontier leaves; S <- top-B of F by Q
    4    for n_p in S:
    5      propose k edges (beam search); S(n_p, e) = alpha Q(n_p) + (1 - alpha) P(e | n_p);
           keep tops
    6    for kept (n_p, e): create child n_c (greedy); predict V(n_c) (batched)
    7    for path nodes n_a to n_c: W(n_a) += V(n_c); N(n_a) += 1; Q(n_a) = W(n_a) / N(n_a)
    8  return the plan traced from argmax_{n in F} Q(n)

Choices where the seed is silent, all in SearchParams:
- Proposals: the beam holds max(k * `overgenerate`, `min_beam`) edges (so a greedy chain
  still has alternatives when its best edge fails the filter); those failing the syntactic or
  scene-graph check (subgoal_grammar) are dropped, then the k most probable are proposed.
  With `fill` (the default), a node none of whose beam proposals passes gets the k most
  probable edges the filter allows instead (`SubgoalGrammar.consistent_edges`, each scored
  by the LM: `score_edges`), marked `source: grammar`. The beam's most probable token
  sequences are what the LM writes best, and off its training scenes (an unseen dock
  placement) they can all be inconsistent while the edge that is wanted sits just below
  them: the node was a dead end, which ends a greedy chain (most unseen plug insertion Chain
  searches did, before the fill). Only dead ends are filled:
  topping up every node short of k doubled a Full search's time on held-out scenes and
  changed none of its plans' outcomes there (pipelines/planner_probe.py).
- Children that miss their edge's learned effects (`effects`, child_effects.py): `repair`
  (the default) rewrites them to hold the effects, `fail` reads them as failures (V = 0,
  not expanded), `prune` drops them, `off` keeps them as predicted. The world model had
  written an insert's child without the charger in its socket, and the search planned the
  same insert again.
- "Keep tops": within one parent alpha Q(n_p) is a constant, so S only ranks across parents;
  the `keep` best pairs of the batch by S are kept (default B * k, i.e. all of them).
- Frontier: leaves that are not terminal (reached through <done>), not dead ends (no
  proposal passed the filter) and above `max_depth` are expanded; the final argmax runs
  over all leaves, ties going to complete plans, then deeper ones, then the earlier node.
- Which leaf is best (`selection`, plan_selection.py): `q` (the default) is line 8's
  argmax Q; `weakest` takes the leaf whose path's least V is highest, since a plan is no
  likelier to succeed than from any node it passes through. Only the pick differs. Under
  LM confidence (Tree, Chain) a complete plan comes before one that stops short: a
  confidence does not say whether the rest can be done.
- A <done> child keeps its parent's scene and is terminal; under the learned V it gets the
  parent's V scaled by how the LM rates <done> there against its best proposal,
  min(1, P(<done> | n) / max_e P(e | n)): the LM learns <done> only on goal nodes, where it
  is the best edge and the scale is 1 (and V is trained to 1, App. B's boundary condition),
  while elsewhere a <done> that only made the top k is worth little. With the parent's V
  alone, stopping ties with going on wherever V is flat along a successful path (gamma near
  1), and a retrained plug planner ended 2-socket plans after one charger. Under LM
  confidence a <done> child gets the confidence of its path.
Variants (variants.py): chain forces B = k = keep = 1 (a greedy chain); tree scores leaves by
LM confidence; full by the learned V.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

from services.planner.engine.grammar.child_effects import ChildVerdict, get_effect_policy
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.search.plan_selection import get_selection, ranked_leaves
from services.planner.engine.search.search_model import SearchModel
from services.planner.engine.search.search_tree import (
    RejectedEdge,
    SearchResult,
    SearchTree,
    TreeEdge,
    TreeNode,
)
from services.planner.engine.text.scene_delta import canonical
from services.planner.engine.text.sequences import PlanContext
from services.planner.engine.variants import Variant, get_variant
from shared.scene_text import DONE_EDGE


@dataclass(frozen=True)
class SearchParams:
    beam: int = 3  # B
    proposals: int = 3  # k
    alpha: float = 0.5
    iterations: int = 8  # T
    keep: int | None = None  # pairs kept per iteration by S (default B * k)
    overgenerate: int = 2  # beam width = k * overgenerate, before the consistency filter
    min_beam: int = 4  # ... and at least this
    max_depth: int = 16
    fill: bool = True  # a dead end gets the k most probable edges the filter allows
    effects: str = "repair"  # a child missing its edge's effects: repair|fail|prune|off
    selection: str = "q"  # the leaf the plan is traced from: q (line 8) | weakest

    def __post_init__(self) -> None:
        for name in ("beam", "proposals", "iterations", "overgenerate", "max_depth", "min_beam"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 0.0 <= self.alpha <= 1.0:
            raise ValueError(f"alpha must be in [0, 1], got {self.alpha}")
        if self.keep is not None and self.keep < 1:
            raise ValueError(f"keep must be at least 1, got {self.keep}")
        get_effect_policy(self.effects)
        get_selection(self.selection)

    def for_variant(self, variant: Variant) -> SearchParams:
        return replace(self, beam=1, proposals=1, keep=1) if variant.greedy else self


@dataclass(frozen=True)
class _Candidate:
    parent: TreeNode
    text: str
    probability: float
    score: float
    source: str = "beam"


def search(
    model: SearchModel,
    grammar: SubgoalGrammar,
    instruction: str,
    scene: str,
    *,
    variant: str | Variant = "full",
    params: SearchParams | None = None,
    initial_scene: str | None = None,
    history: Sequence[str] = (),
) -> SearchResult:
    """Plan from `scene` (the current node). When re-planning mid-episode, pass the episode's
    `initial_scene` (s0) and the edges already executed as `history`."""
    spec = get_variant(variant) if isinstance(variant, str) else variant
    p = (params or SearchParams()).for_variant(spec)
    scene = canonical(scene)  # the line order the world model's deltas apply in
    initial_scene = canonical(initial_scene) if initial_scene is not None else None
    base = PlanContext(instruction, initial_scene if initial_scene is not None else scene)
    root_history = list(history)
    root_value = (
        1.0 if spec.leaf_score == "confidence" else _values(model, base, [(root_history, scene)])[0]
    )
    tree = SearchTree([TreeNode(0, None, 0, scene, root_history, root_value)])
    keep = p.keep or p.beam * p.proposals
    for _ in range(p.iterations):
        selected = _select(tree, p)
        if not selected:
            break
        tree.iterations += 1
        candidates = _propose(model, grammar, base, tree, selected, p)
        kept = sorted(candidates, key=lambda c: (-c.score, c.parent.id))[:keep]
        for child in _expand(model, grammar, base, tree, kept, spec, p):
            _backup(tree, child)
    return _result(tree, spec, p)


def _select(tree: SearchTree, p: SearchParams) -> list[TreeNode]:
    """Line 3: the top-B expandable frontier leaves by Q."""
    frontier = [
        n for n in tree.leaves() if not (n.terminal or n.dead_end) and n.depth < p.max_depth
    ]
    return sorted(frontier, key=lambda n: (-n.q, n.id))[: p.beam]


def _propose(
    model: SearchModel,
    grammar: SubgoalGrammar,
    base: PlanContext,
    tree: SearchTree,
    selected: list[TreeNode],
    p: SearchParams,
) -> list[_Candidate]:
    """Line 5: k consistent proposals of each selected n_p with their S (one batched call)."""
    width = max(p.proposals * p.overgenerate, p.min_beam)
    contexts = [
        (PlanContext(base.instruction, base.scene, tuple(parent.history)), parent.scene)
        for parent in selected
    ]
    kept: list[list[_Candidate]] = []
    for parent, proposals in zip(selected, model.propose_edges(contexts, width), strict=True):
        mine: list[_Candidate] = []
        for proposal in proposals:
            reason = grammar.check(proposal.text, parent.scene, len(parent.history))
            if reason is not None:
                tree.rejected.append(
                    RejectedEdge(parent.id, proposal.text, proposal.probability, reason)
                )
            elif len(mine) < p.proposals:
                mine.append(_candidate(parent, proposal.text, proposal.probability, p))
        kept.append(mine)
    if p.fill:
        _fill(model, grammar, contexts, selected, kept, p)
    for parent, mine in zip(selected, kept, strict=True):
        parent.dead_end = not mine
    return [c for mine in kept for c in mine]


def _candidate(
    parent: TreeNode, text: str, probability: float, p: SearchParams, source: str = "beam"
) -> _Candidate:
    score = p.alpha * parent.q + (1.0 - p.alpha) * probability
    return _Candidate(parent, text, probability, score, source)


def _fill(
    model: SearchModel,
    grammar: SubgoalGrammar,
    contexts: list[tuple[PlanContext, str]],
    selected: list[TreeNode],
    kept: list[list[_Candidate]],
    p: SearchParams,
) -> None:
    """Give the nodes left without a proposal the k most probable edges the filter allows
    there (all of them scored in one batch)."""
    allowed = {
        i: grammar.consistent_edges(selected[i].scene, len(selected[i].history))
        for i, mine in enumerate(kept)
        if not mine
    }
    asked = [i for i, edges in allowed.items() if edges]
    scored = model.score_edges([(*contexts[i], allowed[i]) for i in asked]) if asked else []
    for i, probabilities in zip(asked, scored, strict=True):
        ranked = sorted(zip(allowed[i], probabilities, strict=True), key=lambda ep: (-ep[1], ep[0]))
        for text, probability in ranked[: p.proposals]:
            kept[i].append(_candidate(selected[i], text, probability, p, "grammar"))


def _expand(
    model: SearchModel,
    grammar: SubgoalGrammar,
    base: PlanContext,
    tree: SearchTree,
    kept: list[_Candidate],
    spec: Variant,
    p: SearchParams,
) -> list[TreeNode]:
    """Line 6: the children of the kept pairs (greedy next nodes, checked against their
    edges' effects) and their V, batched."""
    policy = get_effect_policy(p.effects)
    moving = [c for c in kept if c.text != DONE_EDGE]
    predicted = iter(
        model.predict_nodes(
            [
                (
                    PlanContext(base.instruction, base.scene, tuple(c.parent.history)),
                    c.parent.scene,
                    c.text,
                )
                for c in moving
            ]
        )
    )
    children = []
    failed: set[int] = set()
    for c in kept:
        done = c.text == DONE_EDGE
        verdict = (
            ChildVerdict(c.parent.scene)
            if done
            else policy(grammar, c.text, c.parent.scene, next(predicted))
        )
        if verdict.scene is None:
            reason = "effect: the predicted child has " + "; ".join(verdict.errors)
            tree.rejected.append(RejectedEdge(c.parent.id, c.text, c.probability, reason))
            continue
        node = TreeNode(
            len(tree.nodes),
            c.parent.id,
            c.parent.depth + 1,
            verdict.scene,
            [*c.parent.history, c.text],
            0.0,
            terminal=done,
            dead_end=verdict.failed,
            effects_missed=list(verdict.errors),
            corrected=list(verdict.corrected),
        )
        tree.nodes.append(node)
        if verdict.failed:
            failed.add(node.id)
        c.parent.children.append(node.id)
        tree.edges.append(TreeEdge(c.parent.id, node.id, c.text, c.probability, c.score, c.source))
        children.append(node)
    for c in kept:  # every child dropped: nothing left to expand from this parent
        c.parent.dead_end = c.parent.dead_end or not c.parent.children
    for node, value in zip(children, _leaf_values(model, base, tree, children, spec), strict=True):
        node.value = 0.0 if node.id in failed else value  # entering F: V = 0 (App. B)
    return children


def _leaf_values(
    model: SearchModel, base: PlanContext, tree: SearchTree, children: list[TreeNode], spec: Variant
) -> list[float]:
    if spec.leaf_score == "confidence":
        return [_confidence(tree, node) for node in children]
    fresh = [n for n in children if not n.terminal]
    values = dict(
        zip(
            (n.id for n in fresh),
            _values(model, base, [(n.history, n.scene) for n in fresh]),
            strict=True,
        )
    )
    return [
        tree.nodes[n.parent].value * _done_scale(tree, n)
        if n.terminal and n.parent is not None
        else values[n.id]
        for n in children
    ]


def _done_scale(tree: SearchTree, done: TreeNode) -> float:
    """P(<done> | n) against the most probable edge proposed from n (1 where <done> leads)."""
    siblings = [e.probability for e in tree.edges if e.parent == done.parent]
    best = max(siblings, default=0.0)
    return min(1.0, tree.edge_into(done.id).probability / best) if best > 0 else 0.0


def _values(
    model: SearchModel, base: PlanContext, nodes: list[tuple[list[str], str]]
) -> list[float]:
    if not nodes:
        return []
    return model.values(
        [(PlanContext(base.instruction, base.scene, tuple(h)), s) for h, s in nodes]
    )


def _confidence(tree: SearchTree, node: TreeNode) -> float:
    """Geometric mean of P(e | n) along the path (variants.py: the Tree variant's score)."""
    logs = [math.log(max(tree.edge_into(n.id).probability, 1e-12)) for n in tree.path(node.id)[1:]]
    return math.exp(sum(logs) / len(logs)) if logs else 1.0


def _backup(tree: SearchTree, child: TreeNode) -> None:
    """Line 7: W += V(n_c), N += 1, Q = W / N on every node from the root to n_c."""
    for node in tree.path(child.id):
        node.total += child.value
        node.visits += 1
        node.q = node.total / node.visits


def _result(tree: SearchTree, spec: Variant, p: SearchParams) -> SearchResult:
    """Line 8: the plan traced from the best leaf (plan_selection.py says which is best).
    Every leaf keeps its rank, so replanning can take the next best by the same rule."""
    ranked = ranked_leaves(tree, p.selection, complete_first=spec.leaf_score == "confidence")
    for rank, leaf in enumerate(ranked):
        leaf.rank = rank
    best = ranked[0]
    path = tree.path(best.id)
    if best.terminal:
        path = path[:-1]
    plan: list[str] = [path[0].scene]
    for node in path[1:]:
        plan += [tree.edge_into(node.id).text, node.scene]
    return SearchResult(
        plan, plan[1::2], best.terminal, best.id, best.q, spec.name, asdict(p), tree
    )
