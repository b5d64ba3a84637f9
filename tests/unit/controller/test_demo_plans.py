"""demo_plans with a planner's next nodes: the demonstration's edges, each child written
from the previous written one and checked against its edge's effects, as the search does."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from pipelines.vine_eval.demo_plans import node_error_px, planner_steps
from services.planner.engine.data.dataset import grammar_examples, transitions_from_rows
from services.planner.engine.grammar.subgoal_grammar import SubgoalGrammar
from services.planner.engine.text.sequences import PlanContext
from tests.unit.planner import synthetic
from tests.unit.planner.synthetic import INSTRUCTION, START, holding, placed

GRAMMAR = SubgoalGrammar.from_examples(grammar_examples(transitions_from_rows(synthetic.rows(20))))
EDGES = ["grasp(red block)", "place(red block, bowl)"]
EPISODE: dict[str, Any] = {
    "instruction": INSTRUCTION,
    "keyframes": [{"text": START}, {"text": holding("red")}, {"text": placed("red")}],
    "subgoals": [{"label": e} for e in EDGES],
}


@dataclass
class WorldModel:
    """Writes the grasp's child 5 px off and the place's child as if nothing happened."""

    calls: list[tuple[tuple[str, ...], str, str]] = field(default_factory=list)

    def predict_nodes(self, items: Sequence[tuple[PlanContext, str, str]]) -> list[str]:
        self.calls += [(ctx.history, node, edge) for ctx, node, edge in items]
        written = {
            EDGES[0]: holding("red").replace("(20, 12)", "(25, 12)"),
            EDGES[1]: holding("red"),
        }
        return [written[edge] for _, _, edge in items]


@dataclass
class Planner:
    model: WorldModel
    grammar: SubgoalGrammar

    def search_model(self) -> WorldModel:
        return self.model


def test_nodes_are_chained_from_the_written_ones_and_repaired() -> None:
    model = WorldModel()
    steps = planner_steps(Planner(model, GRAMMAR), EPISODE, "repair")  # type: ignore[arg-type]
    assert [s.edge for s in steps] == EDGES
    # the second child is predicted from the first written one, not the recorded one
    assert model.calls[1] == ((EDGES[0],), steps[0].next_node, EDGES[1])
    assert steps[0].next_node != holding("red")
    lines = steps[1].next_node.splitlines()
    assert "red block inside bowl" in lines and "gripper grasped red block" not in lines
    off = planner_steps(Planner(WorldModel(), GRAMMAR), EPISODE, "off")  # type: ignore[arg-type]
    assert off[1].next_node == holding("red")


def test_node_error_is_the_larger_axis_of_the_edge_s_object() -> None:
    written = holding("red").replace("(20, 12)", "(25, 9)")
    assert node_error_px("grasp(red block)", written, holding("red")) == 5
    assert node_error_px("grasp(red block)", holding("red"), holding("red")) == 0
    assert node_error_px("grasp(green block)", written, holding("red")) is None
    assert node_error_px("<done>", written, holding("red")) is None


def _tick(tick: int, edge: int, gripper: float, z: float) -> dict[str, Any]:
    return {"tick": tick, "edge": edge, "gripper": gripper, "eef": [0.5, 0.0, z], "objects": {}}


def test_the_last_release_is_where_the_gripper_last_opened() -> None:
    from pipelines.vine_eval.demo_plans import last_release

    ticks = [
        _tick(1, 0, 0.0, 0.2),
        _tick(2, 0, 1.0, 0.05),  # grasp closes
        _tick(3, 1, 1.0, 0.10),
        _tick(4, 1, 0.0, 0.09),  # let go during the place, 9 cm up
        _tick(5, 1, 0.0, 0.12),
    ]
    assert last_release(ticks, EDGES) == {"tick": 4, "edge": EDGES[1], "eef_z": 0.09}
    assert last_release(ticks[:3], EDGES) is None  # closed, never opened again
    assert last_release([], EDGES) is None


def test_the_tracing_link_keeps_every_tick_of_a_real_episode() -> None:
    import asyncio

    import numpy as np

    from pipelines.vine_eval.demo_plans import TracingLink
    from sim.core.tasks import load_task

    task = load_task("drawer_packing")
    link = TracingLink(task, task.reset(3, task.config("centre-box-spam")))
    link.edge = 2
    start = link.state.arm_target.copy()
    actions = np.tile(np.append(start, 1.0), (5, 1))
    asyncio.run(link.act(actions))
    assert [t["tick"] for t in link.ticks] == [1, 2, 3, 4, 5]
    assert {t["edge"] for t in link.ticks} == {2} and link.ticks[0]["gripper"] == 1.0
    assert set(link.ticks[0]["objects"]) == {"target", "distractor", "drawer"}
    assert len(link.ticks[0]["eef"]) == 3


def test_failures_are_counted_by_the_phase_they_ended_in() -> None:
    from pipelines.vine_eval.demo_plans import failure_phases

    records = [
        {"outcome": "success", "reason": "in", "ended_in": None},
        {"outcome": "failure", "reason": "left outside", "ended_in": "put(can, drawer)"},
        {"outcome": "failure", "reason": "left outside", "ended_in": "put(can, drawer)"},
        {
            "outcome": "running",
            "reason": "edge 'grasp(can)' not done after 400 ticks",
            "ended_in": "grasp(can)",
        },
        {"outcome": "running", "reason": "every edge done", "ended_in": None},
    ]
    assert failure_phases(records) == {
        ("put", "left outside"): 2,
        ("(every edge done)", "every edge done"): 1,
        ("grasp", "stalled"): 1,
    }
