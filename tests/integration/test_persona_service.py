"""The persona service as a real process on a real Redis, the real embedded LLM and the real
simulator: personas, one full infusion (every answer scored among the legal labels), an
infusion that cannot reach its LLM, the shipped databases of the built-in personas,
sessions and the pose stream with good and bad frames, a driven persona robot, a restart."""

from __future__ import annotations

import json
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from shared import msgpack_numpy
from shared.models.persona import all_observations
from sim.core.people.behaviours import StreamOptions, pose_stream
from tests.support.persona import forget_stopped_jobs
from tests.support.processes import free_port, start_app
from tests.support.timing import deadline_s
from tools.launcher.processes import ManagedProcess

pytestmark = pytest.mark.integration
PERSONA = f"shy-{uuid.uuid4().hex[:6]}"
SHIPPED = "cowardly-lion"  # models/persona/ ships its database on the embedded model


def _persona(
    log_dir: Path, redis_url: str, llm: str, name: str, sim: str = ""
) -> tuple[ManagedProcess, str]:
    forget_stopped_jobs(redis_url)
    env = {
        "PERSONA_SIM_URL": sim,
        "REDIS_URL": redis_url,
        "LLM_BASE_URL": llm,
        "PERSONA_LLM_ATTEMPTS": "2",
        "PERSONA_LLM_BACKOFF_S": "0.1",
        "PERSONA_LLM_TIMEOUT_S": "120",
    }
    return start_app(name, "services.persona.app:create_app", log_dir, env)


@pytest.fixture(scope="module")
def persona(
    log_dir: Path, redis_url: str, llm_url: str, sim_url: str
) -> Iterator[tuple[ManagedProcess, str]]:
    process, url = _persona(log_dir, redis_url, f"{llm_url}/v1", "persona", sim_url)
    yield process, url
    process.stop()


@pytest.fixture(scope="module")
def persona_url(persona: tuple[ManagedProcess, str]) -> str:
    return persona[1]


def _wait_job(url: str, name: str, job_id: str, base_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + deadline_s(base_s)
    while time.monotonic() < deadline:
        job = httpx.get(f"{url}/personas/{name}/infusions/{job_id}").json()
        if job["status"] in ("done", "failed"):
            return job
        time.sleep(1.0)
    raise AssertionError(
        f"infusion job {job_id} still {job['status']} at {job['done']}/{job['total']}"
    )


@pytest.fixture(scope="module")
def infused(persona_url: str) -> dict[str, Any]:
    created = httpx.post(
        f"{persona_url}/personas",
        json={"name": PERSONA, "title": "Shy", "description": "a shy and timid robot"},
    )
    assert created.status_code == 201, created.text
    started = httpx.post(f"{persona_url}/personas/{PERSONA}/infusions", json={})
    assert started.status_code == 202, started.text
    again = httpx.post(f"{persona_url}/personas/{PERSONA}/infusions", json={})
    assert again.json()["id"] == started.json()["id"]  # the same version is not infused twice
    job = _wait_job(persona_url, PERSONA, started.json()["id"], 900)
    assert job["status"] == "done", job
    database = httpx.get(f"{persona_url}/personas/{PERSONA}/database")
    assert database.status_code == 200
    return database.json()


def test_builtin_personas_and_custom_ones(persona_url: str) -> None:
    listed = httpx.get(f"{persona_url}/personas").json()
    names = {p["name"] for p in listed["data"]}
    assert {"cowardly-lion", "minion", "scrooge", "spock", "captain-america", "sloth"} <= names
    assert sum(p["group"] == "big_five" for p in listed["data"]) == 4
    taken = httpx.post(
        f"{persona_url}/personas", json={"name": "spock", "title": "x", "description": "xyz"}
    )
    assert taken.status_code == 409 and taken.json()["errors"][0]["field"] == "body.name"
    bad = httpx.post(
        f"{persona_url}/personas", json={"name": "No Caps", "title": "x", "description": "xyz"}
    )
    assert bad.status_code == 422 and "name" in bad.text
    assert httpx.delete(f"{persona_url}/personas/spock").status_code == 409
    assert httpx.get(f"{persona_url}/personas/nobody").status_code == 404
    name = f"tmp-{uuid.uuid4().hex[:6]}"
    body = {"name": name, "title": "Tmp", "description": "a curious robot"}
    assert httpx.post(f"{persona_url}/personas", json=body).status_code == 201
    assert httpx.get(f"{persona_url}/personas/{name}/database").status_code == 409
    assert httpx.delete(f"{persona_url}/personas/{name}").status_code == 204
    assert httpx.get(f"{persona_url}/personas/{name}").status_code == 404
    assert len(httpx.get(f"{persona_url}/observations").json()["data"]) == 72


def test_the_database_is_complete_and_legal(infused: dict[str, Any]) -> None:
    states = infused["states"]
    assert 4 <= len(infused["motions"]) <= 6 and len(states) == len(infused["motions"])
    assert infused["method"] == "logprob"
    pairs = {(t["state"], t["observation"]) for t in infused["transitions"]}
    assert pairs == {(s, o) for s in range(len(states)) for o in range(len(all_observations()))}
    assert all(0 <= t["next_state"] < len(states) for t in infused["transitions"])


def test_an_unreachable_llm_fails_the_job_naming_the_gap(log_dir: Path, redis_url: str) -> None:
    process, url = _persona(
        log_dir, redis_url, f"http://127.0.0.1:{free_port()}/v1", "persona-nollm"
    )
    try:
        started = httpx.post(
            f"{url}/personas/introverted-agreeable/infusions", json={"model": "nowhere"}
        )
        job = _wait_job(url, "introverted-agreeable", started.json()["id"], 60)
        assert job["status"] == "failed"
        assert "motion selection" in job["error"] and "resume" in job["error"]
        refused = httpx.get(
            f"{url}/personas/introverted-agreeable/database", params={"version": job["version"]}
        )
        assert refused.status_code == 409
    finally:
        process.stop()


def _frames(seed: int, seconds: float = 4.0) -> list[dict[str, Any]]:
    options = StreamOptions(fps=15, duration_s=seconds)
    return [
        {"seq": i, "t": t, "layout": "coco17", "people": {str(k): v for k, v in people.items()}}
        for i, (t, people) in enumerate(pose_stream("approach_and_wave", seed, options))
    ]


def _stream(url: str, session_id: str, encoding: str) -> Any:
    ws_url = url.replace("http", "ws", 1) + f"/sessions/{session_id}/stream?encoding={encoding}"
    return connect(ws_url, open_timeout=deadline_s(20))


def _send(ws: Any, frame: dict[str, Any], binary: bool) -> dict[str, Any]:
    if binary:
        ws.send(msgpack_numpy.packb(frame))
        return dict(msgpack_numpy.unpackb(ws.recv(timeout=deadline_s(20))))
    as_lists = {**frame, "people": {k: np.asarray(v).tolist() for k, v in frame["people"].items()}}
    ws.send(json.dumps(as_lists))
    return dict(json.loads(ws.recv(timeout=deadline_s(20))))


@pytest.mark.parametrize("encoding", ["json", "msgpack"])
def test_pose_frames_in_decisions_out(persona_url: str, encoding: str) -> None:
    shipped = httpx.get(f"{persona_url}/personas/{SHIPPED}/database").json()
    session = httpx.post(f"{persona_url}/sessions", json={"persona": SHIPPED}).json()
    assert session["stream_path"] == f"/sessions/{session['id']}/stream"
    with _stream(persona_url, session["id"], encoding) as ws:
        first = ws.recv(timeout=deadline_s(20))
        metadata = msgpack_numpy.unpackb(first) if encoding == "msgpack" else json.loads(first)
        assert metadata["type"] == "metadata" and metadata["persona"] == SHIPPED
        decisions = [_send(ws, f, encoding == "msgpack") for f in _frames(seed=3)]
    assert all(d["type"] == "decision" for d in decisions)
    assert [d["seq"] for d in decisions] == list(range(len(decisions)))
    attended = [d for d in decisions if d["person_of_interest"] == "1"]
    assert attended and attended[-1]["people"]["1"]["cues"]["approach"] in ("approach", "static")
    states = {(s["motion"], s["face"]) for s in shipped["states"]}
    assert all((d["state"]["motion"], d["state"]["face"]) in states for d in decisions)
    assert all(0 <= d["yaw_index"] <= 6 for d in decisions)
    after = httpx.get(f"{persona_url}/sessions/{session['id']}").json()
    assert after["frames"] == len(decisions)


def test_bad_frames_are_answered_and_the_session_goes_on(persona_url: str) -> None:
    session = httpx.post(f"{persona_url}/sessions", json={"persona": SHIPPED}).json()
    frames = _frames(seed=5, seconds=1.0)
    good = frames[0]
    person = next(iter(good["people"]))
    nan = np.array(good["people"][person], dtype=float)
    nan[0, 0] = float("nan")
    bad = [
        ({**good, "seq": 1, "people": {person: np.zeros((12, 3))}}, "people.1.keypoints"),
        ({**good, "seq": 2, "people": {person: nan}}, "people.1.keypoints"),
        ({**good, "seq": 3, "layout": "openpose25"}, "layout"),
        ({**good, "seq": 4, "t": -1.0}, "t"),
        ({**good, "seq": 0}, "seq"),
        ({**good, "seq": 5, "people": {"x": good["people"][person]}}, "people.x"),
    ]
    with _stream(persona_url, session["id"], "msgpack") as ws:
        ws.recv(timeout=deadline_s(20))
        assert _send(ws, good, True)["type"] == "decision"
        for frame, field in bad:
            answer = _send(ws, frame, True)
            assert answer["type"] == "error" and answer["field"] == field, answer
        later = {**frames[3], "seq": 10}
        assert _send(ws, later, True)["type"] == "decision"  # nothing was lost
        ws.send(b"\x93not a map")
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv(timeout=deadline_s(20))
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1007
    kept = httpx.get(f"{persona_url}/sessions/{session['id']}").json()
    assert kept["frames"] == 2


def test_a_session_survives_a_restart(persona: tuple[ManagedProcess, str]) -> None:
    process, url = persona
    session = httpx.post(f"{url}/sessions", json={"persona": SHIPPED}).json()
    with _stream(url, session["id"], "msgpack") as ws:
        ws.recv(timeout=deadline_s(20))
        for frame in _frames(seed=7, seconds=2.0):
            _send(ws, frame, True)
    before = httpx.get(f"{url}/sessions/{session['id']}").json()
    process.stop()
    process.start()
    process.wait_healthy()
    after = httpx.get(f"{url}/sessions/{session['id']}").json()
    assert after["state"] == before["state"] and after["frames"] == before["frames"]
    with _stream(url, session["id"], "msgpack") as ws:
        metadata = msgpack_numpy.unpackb(ws.recv(timeout=deadline_s(20)))
        assert metadata["last_seq"] == before["frames"] - 1


def test_the_builtin_personas_have_their_shipped_databases(persona_url: str) -> None:
    database = httpx.get(f"{persona_url}/personas/{SHIPPED}/database").json()
    assert database["model"] == "SmolLM2-135M-Instruct" and database["method"] == "logprob"
    assert len(database["transitions"]) == 72 * len(database["states"])


def test_decisions_drive_the_simulated_persona_robot(persona_url: str, sim_url: str) -> None:
    body = {"persona": SHIPPED, "drive_sim": True, "seed": 1}
    session = httpx.post(f"{persona_url}/sessions", json=body, timeout=60).json()
    sim_id = session["sim_session_id"]
    assert sim_id
    frames = _frames(seed=3, seconds=3.0)
    with _stream(persona_url, session["id"], "msgpack") as ws:
        ws.recv(timeout=deadline_s(20))
        decisions = [_send(ws, frame, True) for frame in frames]
    assert all("sim_error" not in d for d in decisions), decisions[-1]
    ticks = [d["sim_tick"] for d in decisions]
    assert ticks == sorted(ticks) and ticks[-1] == int(frames[-1]["t"] * 20)
    state = httpx.get(f"{sim_url}/sessions/{sim_id}/state").json()
    assert state["tick"] == ticks[-1]
    assert state["face"] == decisions[-1]["state"]["face"]
    assert state["people"] == ["1"] or frames[-1]["people"] == {}
