"""The persona stage in the real simulator process: a session of `persona_stage`, a chunk of
the action library streamed with people and a face, the observation read back, and a bad
`people` frame closing the socket with 1007 while the session stays as it was."""

import json
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from shared import msgpack_numpy
from shared.models.persona import FACES
from sim.core.people import skeleton
from sim.core.persona.action_library import library

pytestmark = pytest.mark.integration


@pytest.fixture
def session(sim_url: str) -> Iterator[dict]:
    response = httpx.post(
        f"{sim_url}/sessions", json={"task": "persona_stage", "config": "cafe", "seed": 0}
    )
    assert response.status_code == 201, response.text
    body = response.json()
    yield body
    httpx.delete(f"{sim_url}/sessions/{body['id']}")


def _stream(sim_url: str, session_id: str, encoding: str = "msgpack") -> ClientConnection:
    url = sim_url.replace("http", "ws") + f"/sessions/{session_id}/stream?encoding={encoding}"
    return connect(url, max_size=None)


def _person(x: float, y: float, **kw: object) -> np.ndarray:
    return skeleton.keypoints(skeleton.Pose(x, y, skeleton.facing_robot(x, y), **kw))


def test_the_stage_is_listed_with_its_face_channel(sim_url: str) -> None:
    task = httpx.get(f"{sim_url}/tasks/persona_stage").json()
    assert task["action_dim"] == 21 and task["action_names"][-1] == "face"
    assert task["robot"] == "gr1_persona" and {c["name"] for c in task["configs"]} >= {"cafe"}


def test_a_chunk_with_people_and_a_face_is_observed(sim_url: str, session: dict) -> None:
    with _stream(sim_url, session["id"]) as ws:
        meta = msgpack_numpy.unpackb(ws.recv())
        assert meta["action_names"][-1] == "face" and meta["action_dim"] == 21
        assert meta["action_low"][-1] == 0 and meta["action_high"][-1] == 11
        assert meta["velocity_limit"][-1] == pytest.approx(220.0)
        assert {"face", "people"} <= set(meta["observation_keys"])
        assert meta["obs"]["face"] == "neutral" and meta["obs"]["people"] == []
        q = np.asarray(meta["obs"]["qpos"])
        actions = library().actions(q, "wave hand big", 4, face=FACES.index("smile"))[:40]
        people = {"5": _person(1.4, 0.5, right_hand_up=True), "2": _person(2.2, -0.8)}
        ws.send(
            msgpack_numpy.packb({"seq": 0, "actions": actions, "people": people, "render": "scene"})
        )
        reply = msgpack_numpy.unpackb(ws.recv())
    assert reply["type"] == "observation" and reply["executed"] == 40
    obs = reply["obs"]
    assert obs["face"] == "smile" and obs["people"] == ["2", "5"]
    assert obs["outcome"]["status"] == "running" and obs["tick"] == 40
    assert np.allclose(obs["arm_target"], actions[-1, :-1])
    assert not obs["rate_limited"]
    torsos = [pose["position"] for pose in obs["objects"].values() if pose["position"][2] > 0]
    assert len(torsos) == 2  # two people shown, two slots hidden
    assert "image" in reply or "image_error" in reply  # a JPEG where GL works


def test_json_people_and_a_bad_people_frame_closes_1007_leaving_the_session(
    sim_url: str, session: dict
) -> None:
    with _stream(sim_url, session["id"], "json") as ws:
        meta = json.loads(ws.recv())
        action = [*meta["obs"]["qpos"], 2.0]
        people = {"1": _person(1.2, 0.0).tolist()}
        ws.send(json.dumps({"seq": 0, "action": action, "people": people}))
        reply = json.loads(ws.recv())
        assert reply["obs"]["face"] == "cry" and reply["obs"]["people"] == ["1"]
        bad = {"seq": 1, "action": action, "people": {"1": [[0.0, 0.0]] * 17}}
        ws.send(json.dumps(bad))
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
    assert closed.value.rcvd is not None
    assert closed.value.rcvd.code == 1007 and "people" in closed.value.rcvd.reason
    state = httpx.get(f"{sim_url}/sessions/{session['id']}").json()
    assert state["tick"] == 1  # the bad frame ran nothing
    with _stream(sim_url, session["id"], "json") as ws:
        meta = json.loads(ws.recv())
    assert meta["last_seq"] == 0 and meta["obs"]["people"] == ["1"]
    assert meta["obs"]["face"] == "cry"


def test_the_stage_renders_its_scene_and_refuses_what_it_has_not(
    sim_url: str, session: dict
) -> None:
    base = f"{sim_url}/sessions/{session['id']}"
    scene = httpx.get(f"{base}/render", params={"camera": "scene", "width": 160, "height": 120})
    assert scene.status_code in (200, 503)  # 503 only without a GL backend
    wrist = httpx.get(f"{base}/render", params={"camera": "wrist"})
    assert wrist.status_code in (422, 503)
    assert httpx.get(f"{base}/scene-graph").status_code == 409
