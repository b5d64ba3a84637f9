"""The failure breakdown's causes: the plan is replayed by the scripted operator on the real
physics, so a plan the operator fails too is the planner's, one it succeeds with System 1's."""

from __future__ import annotations

from typing import Any

from pipelines.vine_eval.failures import (
    PLANNER,
    POLICY,
    SYSTEM1,
    Cause,
    breakdown,
    execution_cause,
    failure_cause,
    markdown,
)

GOOD = [  # strip2-centre, rectangular last: the order the operator succeeds in
    "grasp(small charger)",
    "insert(small charger, strip socket 0)",
    "grasp(rectangular charger)",
    "insert(rectangular charger, strip socket 1)",
]
BAD = [  # rectangular first: its body leaves no room for the small one
    "grasp(rectangular charger)",
    "insert(rectangular charger, strip socket 0)",
    "grasp(small charger)",
    "insert(small charger, strip socket 1)",
]


def _record(plan: list[str] | None, **kw: Any) -> dict[str, Any]:
    base = {
        "task": "plug_insertion",
        "split": "seen",
        "config": "strip2-centre",
        "seed": 1819000,
        "method": "full" if plan else "flat",
        "plan": plan or [],
        "plan_complete": True if plan else None,
        "success": False,
        "execution": "failure",
        "outcome": "failure",
        "reason": "the small charger was left outside a socket",
        "edges_done": [],
    }
    return {**base, **kw}


def test_what_an_execution_did_is_named_without_the_episodes_names() -> None:
    assert execution_cause(_record(GOOD)) == "the object was left outside a socket"
    stalled = _record(GOOD, execution="stalled", edges_done=GOOD[:1])
    assert execution_cause(stalled) == "stalled in insert"
    assert execution_cause(_record(GOOD, execution="completed")) == "every edge done, no success"
    jammed = _record(GOOD, reason="the drawer jammed 0.034 m open")
    assert execution_cause(jammed) == "the drawer jammed N m open"


def test_a_flat_policys_failures_are_its_own() -> None:
    assert failure_cause(_record(None)) == Cause(POLICY, "the object was left outside a socket")


def test_a_plan_is_blamed_when_it_is_incomplete_unscripted_or_failed_by_the_operator() -> None:
    assert failure_cause(_record(GOOD[:2], plan_complete=False)) == Cause(
        PLANNER, "incomplete plan"
    )
    skipping = [GOOD[0], GOOD[1].replace("socket 0", "socket 1")]
    assert failure_cause(_record(skipping)).what == "unscripted plan"
    assert failure_cause(_record(BAD), runs=1) == Cause(PLANNER, "the operator fails it too")
    assert failure_cause(_record(GOOD), runs=1) == Cause(
        SYSTEM1, "the object was left outside a socket"
    )


def test_the_table_counts_causes_by_group() -> None:
    records = [_record(None), _record(None, success=True), _record(None, config="strip2-left")]
    table = breakdown(records)
    assert table["strip2-centre"]["episodes"] == 2 and table["strip2-centre"]["successes"] == 1
    assert table["strip2-left"]["failures"] == [
        {"who": POLICY, "what": "the object was left outside a socket", "episodes": 1}
    ]
    text = markdown(table, "flat")
    assert "| strip2-left | 1 | 0 | policy |" in text and "**by whom** | policy 1" in text
