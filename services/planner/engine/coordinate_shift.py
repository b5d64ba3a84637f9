"""Coordinate-shift augmentation of System 2's training transitions.

A scene-graph text places every node in the camera image: `small charger at (130, 62) box
[121 55 139 70]`. The plug insertion task's training scenes put the dock in one place, so
the planner saw its chargers only at the few pixel positions around it, and those numbers
are all its word-level vocabulary held. On the unseen-placement split (the dock moved by
0.27 m) the positions are numbers it never read or wrote: the LM's root proposal lost its
closing parenthesis (`grasp(small charger`) and the world model never closed the gripper
in a child (the ninth session's evaluation, docs/vine-eval.md).

So each training transition is moved, every epoch, by one random pixel offset (du, dv)
applied to every position and box of its texts (s0, the node, the next node): the
relations (`inside`, `grasped`, `left of`) do not change under a common shift, and so the
transition stays a true one of a scene placed elsewhere. With `rate` < 1 only that share of
the transitions is moved in a draw, and the rest keep the recorded positions: System 1 aims
at the positions the world model writes (the inserted charger's), and a planner trained on
shifted transitions only wrote them 16.5 px off (median, held-out plug inserts) against 1 px
without the shift. The offset is bounded by
`max_shift` and by the image (no coordinate leaves the `width` x `height` camera image, 320 x
240 as sim/scene_graph builds it), and the vocabulary holds every number of the image
(`number_texts`) so that a shifted scene reads as whole
numbers, as the simulator's does. Redrawn from (seed, epoch): a resumed run sees the same.
"""

from __future__ import annotations

import random
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

from services.planner.engine.dataset import Transition
from services.planner.engine.scene_delta import canonical

_POINT = re.compile(r" at \((-?\d+), (-?\d+)\)")
_BOX = re.compile(r" box \[(-?\d+) (-?\d+) (-?\d+) (-?\d+)\]")


def positions(text: str) -> tuple[list[int], list[int]]:
    """Every u and every v of a scene-graph text's positions and boxes."""
    us: list[int] = []
    vs: list[int] = []
    for m in _POINT.finditer(text):
        us.append(int(m.group(1)))
        vs.append(int(m.group(2)))
    for m in _BOX.finditer(text):
        us += [int(m.group(1)), int(m.group(3))]
        vs += [int(m.group(2)), int(m.group(4))]
    return us, vs


def shift_text(text: str, du: int, dv: int) -> str:
    """`text` with every position and box moved by (du, dv) pixels; names (`strip socket 0`)
    and relations are left as they are."""
    text = _POINT.sub(lambda m: f" at ({int(m.group(1)) + du}, {int(m.group(2)) + dv})", text)
    return _BOX.sub(
        lambda m: (
            f" box [{int(m.group(1)) + du} {int(m.group(2)) + dv} "
            f"{int(m.group(3)) + du} {int(m.group(4)) + dv}]"
        ),
        text,
    )


def number_texts(size: int) -> str:
    """Every whole number below `size`, each with and without a leading space, for the
    tokenizer: positions read `(130, 62)`, `[121 55 ...`."""
    return "\n".join(f"{n} {n}" for n in range(size))


def _offset(values: Sequence[int], size: int, max_shift: int, rng: random.Random) -> int:
    low, high = max(-max_shift, -min(values)), min(max_shift, size - 1 - max(values))
    return rng.randint(low, high) if low <= high else 0


@dataclass(frozen=True)
class CoordinateShift:
    max_shift: int  # pixels on each axis; 0 turns the augmentation off
    width: int = 320  # the camera image the positions are in (sim/scene_graph/builder.py)
    height: int = 240
    rate: float = 1.0  # the share of transitions moved in a draw; the rest stay as recorded

    def draw(self, texts: Iterable[str], rng: random.Random) -> tuple[int, int]:
        """An offset, uniform over what keeps every coordinate of `texts` in the image and
        within `max_shift` on each axis."""
        us: list[int] = []
        vs: list[int] = []
        for text in texts:
            u, v = positions(text)
            us += u
            vs += v
        if self.max_shift <= 0 or not us:
            return 0, 0
        du = _offset(us, self.width, self.max_shift, rng)
        return du, _offset(vs, self.height, self.max_shift, rng)

    def apply(self, transitions: Sequence[Transition], seed: int) -> list[Transition]:
        """One draw over `transitions`: each moved by its own offset, its texts together."""
        if self.max_shift <= 0:
            return list(transitions)
        rng = random.Random(seed)
        out = []
        for t in transitions:
            du, dv = self.draw((t.scene, t.node, t.next_node), rng)
            if rng.random() >= self.rate:
                out.append(t)
                continue
            out.append(
                replace(
                    t,
                    scene=canonical(shift_text(t.scene, du, dv)),
                    node=canonical(shift_text(t.node, du, dv)),
                    next_node=canonical(shift_text(t.next_node, du, dv)),
                )
            )
        return out
