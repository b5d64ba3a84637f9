"""The scene graph: a gripper node (its 3D pose projected into the image), object nodes
with boxes in image pixels, and relations between nodes. Two serializations: JSON (the wire
form) and a stable text form that a language model reads (sorted, one fact per line)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class Entity:
    """Something a task names in its scene graph: an object (a body) or a fixture (a point)."""

    name: str
    kind: str  # object | fixture
    body: str | None = None
    point: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Node:
    name: str  # semantic name: "gripper", "small charger", "strip socket 0"
    kind: str  # gripper | object | fixture
    center: tuple[int, int]  # pixel (u, v)
    box: tuple[int, int, int, int] | None = None  # x0, y0, x1, y1 of the visible pixels
    visible: bool = True
    state: str | None = None  # e.g. the gripper's open/closed


@dataclass(frozen=True, order=True)
class Relation:
    subject: str
    predicate: str  # on, inside, left_of, right_of, blocking, grasped
    object: str


@dataclass(frozen=True)
class SceneGraph:
    camera: str
    width: int
    height: int
    nodes: tuple[Node, ...]
    relations: tuple[Relation, ...] = field(default_factory=tuple)
    box_source: str = "segmentation"  # or "projection" when no segmentation was rendered

    def to_json(self) -> dict[str, Any]:
        return {
            "camera": self.camera,
            "width": self.width,
            "height": self.height,
            "box_source": self.box_source,
            "nodes": [asdict(n) for n in sorted(self.nodes, key=lambda n: n.name)],
            "relations": [asdict(r) for r in sorted(self.relations)],
        }

    def to_text(self) -> str:
        """The form a planner's language model reads: stable order, no floats."""
        lines = []
        for node in sorted(self.nodes, key=lambda n: (n.kind != "gripper", n.name)):
            where = f"at ({node.center[0]}, {node.center[1]})"
            box = f" box [{' '.join(map(str, node.box))}]" if node.box else ""
            state = f" {node.state}" if node.state else ""
            hidden = "" if node.visible else " (occluded)"
            lines.append(f"{node.name}{state} {where}{box}{hidden}")
        lines += [
            f"{r.subject} {r.predicate.replace('_', ' ')} {r.object}"
            for r in sorted(self.relations)
        ]
        return "\n".join(lines)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SceneGraph:
        nodes = tuple(
            Node(
                name=n["name"],
                kind=n["kind"],
                center=tuple(n["center"]),
                box=tuple(n["box"]) if n.get("box") else None,
                visible=n.get("visible", True),
                state=n.get("state"),
            )
            for n in data["nodes"]
        )
        relations = tuple(Relation(**r) for r in data["relations"])
        return cls(
            camera=data["camera"],
            width=data["width"],
            height=data["height"],
            nodes=nodes,
            relations=relations,
            box_source=data.get("box_source", "segmentation"),
        )
