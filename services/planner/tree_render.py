"""The search tree drawn as SVG (no plotting library): nodes by depth in columns, each with
its V and Q, edges labelled with their subgoal and P(e|n), the chosen path in bold."""

from __future__ import annotations

from html import escape

from shared.models.planner import PlanPublic

COLUMN, ROW, BOX_W, BOX_H = 230, 54, 150, 36


def _colour(value: float) -> str:
    red, green = int(220 * (1 - value)), int(180 * value)
    return f"rgb({red},{green},60)"


def render_tree_svg(plan: PlanPublic) -> str:
    nodes = plan.tree.nodes
    by_depth: dict[int, list[int]] = {}
    for node in nodes:
        by_depth.setdefault(node.depth, []).append(node.id)
    place = {
        nid: (20 + depth * COLUMN, 40 + row * ROW)
        for depth, ids in by_depth.items()
        for row, nid in enumerate(ids)
    }
    on_path = _path_ids(plan)
    width = 40 + (max(by_depth) + 1) * COLUMN
    height = 60 + max(len(ids) for ids in by_depth.values()) * ROW
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        'font-family="sans-serif" font-size="10">',
        f'<text x="10" y="18" font-size="12">{escape(plan.instruction)} '
        f"({plan.task}, {plan.variant}, value {plan.value:.2f})</text>",
    ]
    for edge in plan.tree.edges:
        (x1, y1), (x2, y2) = place[edge.parent], place[edge.child]
        bold = edge.parent in on_path and edge.child in on_path
        parts.append(
            f'<line x1="{x1 + BOX_W}" y1="{y1 + BOX_H / 2}" x2="{x2}" y2="{y2 + BOX_H / 2}" '
            f'stroke="{"#222" if bold else "#aaa"}" stroke-width="{3 if bold else 1}"/>'
        )
        parts.append(
            f'<text x="{(x1 + BOX_W + x2) / 2 - 35}" y="{(y1 + y2) / 2 + BOX_H / 2 - 4}">'
            f"{escape(edge.text[:28])} {edge.probability:.2f}</text>"
        )
    for node in nodes:
        x, y = place[node.id]
        label = "done" if node.terminal else ("dead end" if node.dead_end else f"n{node.id}")
        parts.append(
            f'<rect x="{x}" y="{y}" width="{BOX_W}" height="{BOX_H}" rx="6" '
            f'fill="{_colour(node.value)}" fill-opacity="0.25" stroke="{_colour(node.value)}" '
            f'stroke-width="{3 if node.id in on_path else 1}">'
            f"<title>{escape(node.scene)}</title></rect>"
        )
        parts.append(
            f'<text x="{x + 6}" y="{y + 15}">{label}  V {node.value:.2f}</text>'
            f'<text x="{x + 6}" y="{y + 29}">Q {node.q:.2f}  N {node.visits}</text>'
        )
    parts.append("</svg>")
    return "\n".join(parts)


def _path_ids(plan: PlanPublic) -> set[int]:
    children = {(e.parent, e.text): e.child for e in plan.tree.edges}
    current, ids = 0, {0}
    for edge in plan.edges:
        if (current, edge) not in children:
            break
        current = children[(current, edge)]
        ids.add(current)
    return ids
