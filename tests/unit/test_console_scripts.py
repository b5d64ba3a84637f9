"""The operator console's scripts (gateway/console/js) without a browser: each module parses
as an ES module (`node --check`, where node is on PATH), the pure parts (the plan tree's
layout and path, the metrics parser, the scripted people, the motion fit) give the expected
answers, and the sources keep to the page's rules: the key only in sessionStorage, no
markup built from strings, nothing from another origin, no inline style."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

CONSOLE = Path(__file__).parents[2] / "gateway" / "console"
MODULES = sorted((CONSOLE / "js").glob("*.js"))
NODE = shutil.which("node")
COMMENT = re.compile(r"^\s*(//|/\*\*?|\*)")
needs_node = pytest.mark.skipif(NODE is None, reason="node is not on PATH")


def test_there_is_a_module_per_view_and_each_is_small() -> None:
    names = {m.stem for m in MODULES}
    assert {"api", "app", "sim", "talk", "plan", "persona", "motion", "health"} <= names
    for module in MODULES:
        assert module.read_text().count("\n") <= 400, f"{module.name} is over 400 lines"


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.name)
def test_sources_keep_to_the_page_rules(module: Path) -> None:
    # The code, without its comment lines (which may well name what the code avoids).
    source = "\n".join(line for line in module.read_text().splitlines() if not COMMENT.match(line))
    assert "innerHTML" not in source and "outerHTML" not in source
    assert "insertAdjacentHTML" not in source and "eval(" not in source
    assert "localStorage" not in source and "document.cookie" not in source
    assert not re.search(r"""setAttribute\(\s*["']style""", source)
    origins = set(re.findall(r"https?://[^\s\"'`]+", source)) - {"http://www.w3.org/2000/svg"}
    assert not origins, f"{module.name} names another origin: {origins}"


def test_the_stylesheet_loads_nothing_from_elsewhere() -> None:
    css = (CONSOLE / "console.css").read_text()
    assert "@import" not in css and "url(" not in css


@needs_node
@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.name)
def test_each_module_parses_as_an_es_module(module: Path) -> None:
    # `node --check file.js` reads a .js file as CommonJS and lets module syntax errors
    # through; from stdin with --input-type=module it checks the module grammar.
    result = subprocess.run(
        [str(NODE), "--input-type=module", "--check"],
        input=module.read_text(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr


def _node(script: str) -> object:
    imports = {m.stem: m.as_uri() for m in MODULES}
    result = subprocess.run(
        [str(NODE), "--input-type=module", "-e", script % imports],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@needs_node
def test_the_plan_tree_layout_and_chosen_path() -> None:
    answer = _node(
        """
        import { layoutTree, pathNodeIds, followEdges, goalNodeId } from "%(plan_tree)s";
        const node = (id, parent, depth, rank = null) =>
          ({ id, parent, depth, rank, value: 0.5, q: 0.5, visits: 1, scene: "" });
        const nodes = [
          node(0, null, 0), node(1, 0, 1), node(2, 0, 1), node(3, 2, 2, 0), node(4, 2, 2, 1),
        ];
        const edge = (parent, child, text, score) => ({ parent, child, text, score });
        const edges = [
          edge(0, 1, "a", 0.2), edge(0, 2, "b", 0.9), edge(2, 3, "c", 0.5), edge(2, 4, "d", 0.4),
        ];
        const { pos, columns, rows } = layoutTree(nodes, edges, [{ parent: 1, text: "x" }]);
        const plan = { edges: ["b", "c"], tree: { nodes, edges, rejected: [] } };
        const bare = nodes.map((n) => ({ ...n, rank: null }));
        const unranked = { edges: ["b", "d"], tree: { nodes: bare, edges } };
        // A complete plan: its leaf is the <done> child, not one of the plan's nodes.
        const done = nodes.map((n) => (n.id === 3 ? { ...n, terminal: true } : n));
        const complete = { edges: ["b"], complete: true, tree: { nodes: done, edges } };
        console.log(JSON.stringify({
          columns, rows, pos: Object.fromEntries(pos), path: pathNodeIds(plan),
          unranked: pathNodeIds(unranked), follow: followEdges(edges, 0, ["b", "zz"]),
          complete: pathNodeIds(complete), goal: goalNodeId(complete), noGoal: goalNodeId(plan),
        }));
        """
    )
    assert isinstance(answer, dict)
    assert (answer["columns"], answer["rows"]) == (3, 3)
    pos = answer["pos"]
    # Children by score: b (node 2) before a (node 1); a parent over its children.
    assert pos["2"]["col"] < pos["1"]["col"]
    assert pos["2"]["col"] == (pos["3"]["col"] + pos["4"]["col"]) / 2
    assert pos["r1"] == {"col": 2, "row": 2}  # node 1's rejected proposals: a leaf below it
    assert answer["path"] == [0, 2, 3]
    assert answer["unranked"] == [0, 2, 4]
    assert answer["follow"] == [2]
    assert (answer["complete"], answer["goal"], answer["noGoal"]) == ([0, 2], 3, None)


@needs_node
def test_metrics_are_parsed_and_counted_per_service() -> None:
    answer = _node(
        r"""
        import { parseMetrics, gatewayCounts } from "%(health)s";
        const text = [
          '# HELP gateway_upstream_requests_total Requests forwarded',
          'gateway_upstream_requests_total{service="sim",status="200"} 7.0',
          'gateway_upstream_requests_total{service="sim",status="404"} 2.0',
          'gateway_upstream_requests_total{service="sim",status="503"} 1.0',
          'gateway_websockets_open{service="sim"} 1.0',
          'http_requests_in_flight{service="gateway"} 3.0',
          'odd{label="a \\"quoted\\" value"} 1',
        ].join("\n");
        const samples = parseMetrics(text);
        console.log(JSON.stringify({ samples, sim: gatewayCounts(samples).get("sim") }));
        """
    )
    assert isinstance(answer, dict)
    assert answer["sim"] == {"requests": 10, "c4xx": 2, "c5xx": 1, "sockets": 1}
    assert answer["samples"][-1]["labels"] == {"label": 'a "quoted" value'}


@needs_node
def test_scripted_people_are_coco17_in_the_robot_frame() -> None:
    answer = _node(
        """
        import { peopleAt, COCO_BONES } from "%(persona_people)s";
        const frames = [0, 5, 10, 22].map((t) => peopleAt(t));
        console.log(JSON.stringify({ frames, bones: COCO_BONES.length }));
        """
    )
    assert isinstance(answer, dict)
    frames = answer["frames"]
    for people in frames:
        assert len(people) <= 4
        for keypoints in people.values():
            assert len(keypoints) == 17 and all(len(p) == 3 for p in keypoints)
            assert all(abs(v) < 50 for p in keypoints for v in p)
    first, walking, waving, gone = frames
    assert first["1"][0][0] > walking["1"][0][0]  # walks towards the robot (x falls)
    assert waving["1"][10][2] > waving["1"][0][2]  # right wrist above the nose while waving
    assert "1" not in gone and "2" in gone


@needs_node
def test_the_motion_fit_keeps_every_joint_on_the_canvas() -> None:
    answer = _node(
        """
        import { fit, toView, viewYaw } from "%(motion)s";
        const person = (dx) => Array.from({ length: 22 }, (_, j) => [dx, j * 0.08, 0.1 * j]);
        const joints = [[person(-1), person(1)], [person(-0.5), person(1.5)]];
        const f = fit(joints);
        const screen = joints.flat(2).map((j) => {
          const [u, v, d] = toView(j, f.yaw);
          const x = f.width / 2 + f.scale * (u - f.u0);
          return [x, f.height / 2 - f.scale * (v + 0.25 * d - f.v0)];
        });
        // Two people 1 m apart along z: seen across that line, they stand side by side.
        const pair = [[person(0).map(([x, y]) => [x, y, 0]), person(0).map(([x, y]) => [x, y, 1])]];
        const [a, b] = pair[0].map((p) => toView(p[0], viewYaw(pair)));
        console.log(JSON.stringify({ screen, apart: Math.abs(a[0] - b[0]) }));
        """
    )
    assert isinstance(answer, dict)
    assert all(0 <= u <= 640 and 0 <= v <= 400 for u, v in answer["screen"])
    assert answer["apart"] > 0.8  # most of the metre across the picture
