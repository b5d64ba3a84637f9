"""`POST /v1/interactions` on the committed VINE checkpoints (models/vine: plug insertion):
without a robot named, CLARA judges the command against the task's own profile, whose
actions are what the planner and controller do there, so the command the simulator can
carry out is not refused at the chain's first step; a clear decision goes on to a plan
and an execution in the same session."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.conftest import TEST_KEY
from tests.support.processes import start_app
from tests.support.timing import deadline_s

pytestmark = pytest.mark.integration
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}
COMMAND = "plug the chargers into the power strip"


@pytest.fixture(scope="module")
def vine_gateway_url(
    tmp_path_factory: pytest.TempPathFactory,
    log_dir: Path,
    redis_url: str,
    clara_url: str,
    sim_url: str,
) -> Iterator[str]:
    empty = tmp_path_factory.mktemp("vine-no-trained-checkpoints")
    planner, planner_url = start_app(
        "planner-committed",
        "services.planner.app:create_app",
        log_dir,
        {
            "REDIS_URL": redis_url,
            "PLANNER_CHECKPOINT_DIR": str(empty),  # the committed checkpoints alone
            "PLANNER_SIM_URL": sim_url,
            "PLANNER_SCENE_GRAPH_BOXES": "projection",
            "PLANNER_TORCH_THREADS": "1",
        },
    )
    controller, controller_url = start_app(
        "controller-committed",
        "services.controller.app:create_app",
        log_dir,
        {
            "REDIS_URL": redis_url,
            "CONTROLLER_CHECKPOINT_DIR": str(empty),
            "CONTROLLER_SIM_URL": sim_url,
            "CONTROLLER_PLANNER_URL": planner_url,
            "CONTROLLER_LINK_TIMEOUT_S": "10",
        },
    )
    upstreams = {
        "clara": clara_url,
        "sim": sim_url,
        "planner": planner_url,
        "controller": controller_url,
    }
    gateway, url = start_app(
        "gateway-committed",
        "gateway.app:create_app",
        log_dir,
        {
            "REDIS_URL": redis_url,
            "HRI_API_KEYS": TEST_KEY,
            "HRI_GATEWAY_UPSTREAMS": json.dumps(upstreams),
        },
    )
    yield url
    for process in (gateway, controller, planner):
        process.stop()


def test_each_vine_task_has_a_built_in_profile_of_its_skills(vine_gateway_url: str) -> None:
    for task, skills in (("plug_insertion", {"grasp", "insert"}), ("drawer_packing", {"put"})):
        profile = httpx.get(f"{vine_gateway_url}/v1/clara/robots/{task}", headers=AUTH)
        assert profile.status_code == 200, profile.text
        assert skills <= set(profile.json()["actions"])


def test_the_task_profile_does_not_refuse_what_the_chain_can_do(vine_gateway_url: str) -> None:
    body = {"command": COMMAND, "task": "plug_insertion", "seed": 0, "wait_s": 5}
    response = httpx.post(
        f"{vine_gateway_url}/v1/interactions", headers=AUTH, json=body, timeout=deadline_s(600)
    )
    assert response.status_code == 200, response.text
    out = response.json()
    assert out["decision"]["label"] != "infeasible", out["decision"]
    assert out["status"] != "refused", out
    if out["decision"]["label"] == "ambiguous":
        assert out["status"] == "needs_clarification" and out["decision"]["question"]
        return
    # Clear: the committed planner plans it and the controller starts executing the plan.
    assert out["status"] in {"executed", "running"}, out.get("error")
    assert out["plan"]["task"] == "plug_insertion"
    assert out["execution"]["session_id"] == out["session_id"] and out["execution"]["edges"]
