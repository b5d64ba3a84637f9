"""The simulator as a real process behind a real gateway: REST, the action stream in both
encodings, its error handling, reconnection, the watchdog, and episodes replayed over the
network reaching the same physical outcome as in-process."""

import json
import time
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

from shared import msgpack_numpy
from sim.core.scripted.plug_insertion import scripted_actions
from tests.conftest import TEST_KEY
from tests.support.timing import deadline_s

pytestmark = pytest.mark.integration
AUTH = {"Authorization": f"Bearer {TEST_KEY}"}


_CREATED: list[tuple[str, str]] = []


@pytest.fixture(autouse=True)
def _sessions_end_with_their_test() -> Iterator[None]:
    # The simulator holds SIM_MAX_SESSIONS at once; a test leaves none behind for the next.
    yield
    while _CREATED:
        gateway_url, session_id = _CREATED.pop()
        httpx.delete(f"{gateway_url}/v1/sim/sessions/{session_id}", headers=AUTH)


def _session(gateway_url: str, **body: object) -> dict:
    response = httpx.post(
        f"{gateway_url}/v1/sim/sessions", headers=AUTH, json={"task": "plug_insertion", **body}
    )
    assert response.status_code == 201, response.text
    _CREATED.append((gateway_url, response.json()["id"]))
    return response.json()


def _stream(gateway_url: str, session_id: str, encoding: str = "msgpack") -> ClientConnection:
    url = gateway_url.replace("http", "ws") + f"/v1/sim/sessions/{session_id}/stream"
    return connect(
        f"{url}?encoding={encoding}", additional_headers=list(AUTH.items()), max_size=None
    )


def test_tasks_list_every_config_with_splits(gateway_url: str) -> None:
    body = httpx.get(f"{gateway_url}/v1/sim/tasks", headers=AUTH).json()
    tasks = {t["name"]: t for t in body["data"]}
    assert set(tasks) == {"drawer_packing", "persona_stage", "plug_insertion", "tabletop"}
    plug = tasks["plug_insertion"]
    assert sum(c["split"] == "seen" for c in plug["configs"]) == 9
    assert {"unseen_placement", "unseen_colour", "unseen_shape"} <= set(plug["splits"])
    assert plug["action_dim"] == 8 and plug["control_hz"] == 20
    drawer = tasks["drawer_packing"]
    assert sum(c["split"] == "seen" for c in drawer["configs"]) == 16
    assert sum(c["split"] != "seen" for c in drawer["configs"]) == 4


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"task": "nope"}, "body.task"),
        ({"task": "plug_insertion", "config": "nope"}, "body.config"),
        ({"task": "plug_insertion", "seed": -1}, "body.seed"),
        ({"task": "plug_insertion", "colour": "red"}, "body.colour"),
    ],
)
def test_bad_session_requests_name_the_field(gateway_url: str, body: dict, field: str) -> None:
    response = httpx.post(f"{gateway_url}/v1/sim/sessions", headers=AUTH, json=body)
    assert response.status_code == 422
    assert response.json()["errors"][0]["field"] == field


def test_session_lifecycle_state_render_and_episode(gateway_url: str) -> None:
    session = _session(gateway_url, config="strip2-left", seed=4)
    base = f"{gateway_url}/v1/sim/sessions/{session['id']}"
    # The stream path is the one the caller reaches: the gateway's, prefix included.
    assert session["stream_path"] == f"/v1/sim/sessions/{session['id']}/stream"
    state = httpx.get(f"{base}/state", headers=AUTH).json()
    assert set(state["objects"]) == {"charger_small", "charger_rectangular"}
    assert len(state["qpos"]) == 7 and state["outcome"]["status"] == "running"
    png = httpx.get(f"{base}/render?width=96&height=72", headers=AUTH)
    assert png.headers["content-type"] == "image/png" and png.content[:4] == b"\x89PNG"
    jpeg = httpx.get(f"{base}/render?camera=wrist&format=jpeg&width=64&height=64", headers=AUTH)
    assert jpeg.content[:2] == b"\xff\xd8"
    assert httpx.get(f"{base}/render?width=1280&height=960", headers=AUTH).status_code == 422
    # One size past the framebuffer is refused alone; renders go on for everyone after it.
    refused = httpx.get(f"{base}/render?width=320&height=481", headers=AUTH)
    assert refused.status_code == 422 and refused.json()["errors"][0]["field"] == "query.height"
    assert httpx.get(f"{base}/render?width=96&height=72", headers=AUTH).status_code == 200
    episode = msgpack_numpy.unpackb(httpx.get(f"{base}/episode", headers=AUTH).content)
    assert episode["ticks"] == 0 and episode["action"].shape == (0, 8)
    reset = httpx.post(f"{base}/reset", headers=AUTH, json={"seed": 5}).json()
    assert reset["seed"] == 5 and reset["tick"] == 0
    assert httpx.delete(base, headers=AUTH).status_code == 204
    missing = httpx.get(f"{base}/state", headers=AUTH)
    assert missing.status_code == 404
    assert missing.headers["content-type"] == "application/problem+json"


def test_stream_metadata_then_observations_in_both_encodings(gateway_url: str) -> None:
    session = _session(gateway_url)
    with _stream(gateway_url, session["id"]) as ws:
        meta = msgpack_numpy.unpackb(ws.recv())
        assert meta["type"] == "metadata" and meta["protocol"] == "hri-sim-stream/1"
        assert meta["action_dim"] == 8 and meta["last_seq"] == -1
        # The first frame carries the state the first command acts on.
        state = httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}/state", headers=AUTH)
        assert meta["obs"]["tick"] == 0 and meta["obs"]["qpos"] == state.json()["qpos"]
        hold = np.append(np.zeros(7), 0.0)
        hold[:7] = meta["obs"]["qpos"]
        ws.send(msgpack_numpy.packb({"seq": 0, "actions": np.tile(hold, (5, 1))}))
        reply = msgpack_numpy.unpackb(ws.recv())
        assert (reply["seq"], reply["executed"], reply["obs"]["tick"]) == (0, 5, 5)
        assert reply["server_timing"]["total_ms"] > 0
    with _stream(gateway_url, session["id"], "json") as ws:
        meta = json.loads(ws.recv())
        assert (meta["tick"], meta["last_seq"]) == (5, 0)  # the reconnect resumes
        ws.send(json.dumps({"seq": 1, "action": hold.tolist(), "render": "scene"}))
        reply = json.loads(ws.recv())
        assert reply["obs"]["tick"] == 6 and len(reply["image"]) > 100


def _expect_close(ws: ClientConnection, frame: bytes | str) -> tuple[int, str]:
    ws.recv()  # metadata
    ws.send(frame)
    with pytest.raises(ConnectionClosed) as closed:
        ws.recv()
    assert closed.value.rcvd is not None
    return closed.value.rcvd.code, closed.value.rcvd.reason


@pytest.mark.parametrize(
    ("frame", "code", "reason"),
    [
        (b"\xc1\x00", 1007, "bad msgpack"),
        (b"", 1003, "empty frame"),
        ("{nope", 1007, "bad JSON"),
        (json.dumps({"seq": 0, "action": [0.0] * 5}), 1007, "shape"),
        (json.dumps({"seq": 0, "action": [float("nan")] * 8}), 1007, "NaN"),
        (json.dumps({"seq": 0, "actions": [[0.0] * 8] * 200}), 1009, "exceeds"),
        (json.dumps({"seq": "x", "action": [0.0] * 8}), 1007, "seq"),
        (json.dumps({"action": [0.0] * 8, "actions": [[0.0] * 8]}), 1007, "seq"),
        (json.dumps([1, 2]), 1007, "map"),
    ],
)
def test_malformed_frames_close_the_socket_with_a_reason(
    gateway_url: str, frame: bytes | str, code: int, reason: str
) -> None:
    session = _session(gateway_url)
    with _stream(gateway_url, session["id"]) as ws:
        got_code, got_reason = _expect_close(ws, frame)
    assert got_code == code and reason in got_reason
    # The session is untouched and streams again.
    with _stream(gateway_url, session["id"]) as ws:
        assert msgpack_numpy.unpackb(ws.recv())["tick"] == 0


def test_seq_must_increase(gateway_url: str) -> None:
    session = _session(gateway_url)
    q = httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}/state", headers=AUTH).json()[
        "qpos"
    ]
    with _stream(gateway_url, session["id"], "json") as ws:
        ws.recv()
        ws.send(json.dumps({"seq": 3, "action": [*q, 0.0]}))
        ws.recv()
        ws.send(json.dumps({"seq": 3, "action": [*q, 0.0]}))
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
    assert closed.value.rcvd.code == 1008


def test_a_seq_past_what_msgpack_carries_is_refused_and_the_session_stays_usable(
    gateway_url: str,
) -> None:
    session = _session(gateway_url)
    q = httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}/state", headers=AUTH).json()[
        "qpos"
    ]
    with _stream(gateway_url, session["id"], "json") as ws:
        ws.recv()
        ws.send(json.dumps({"seq": 2**64, "action": [*q, 0.0]}))
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
    assert closed.value.rcvd.code == 1007 and "2**53" in closed.value.rcvd.reason
    # Nothing of the refused frame was kept: a msgpack client connects and acts as usual.
    with _stream(gateway_url, session["id"], "msgpack") as ws:
        metadata = msgpack_numpy.unpackb(ws.recv())
        assert metadata["last_seq"] == -1
        ws.send(msgpack_numpy.packb({"seq": 0, "action": np.array([*q, 0.0])}))
        reply = msgpack_numpy.unpackb(ws.recv())
    assert reply["seq"] == 0


def test_deleting_a_streamed_session_closes_its_stream_and_it_stays_gone(
    gateway_url: str,
) -> None:
    session = _session(gateway_url)
    ws = _stream(gateway_url, session["id"], "json")
    json.loads(ws.recv())
    deleted = httpx.delete(f"{gateway_url}/v1/sim/sessions/{session['id']}", headers=AUTH)
    assert deleted.status_code == 204
    with pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=deadline_s(3))
    assert closed.value.rcvd.code == 4004 and "deleted" in closed.value.rcvd.reason
    time.sleep(0.3)
    gone = httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}", headers=AUTH)
    assert gone.status_code == 404  # not resurrected from Redis by the closing stream


def test_silent_client_gets_a_hold_and_a_new_connection_supersedes(gateway_url: str) -> None:
    session = _session(gateway_url)
    first = _stream(gateway_url, session["id"], "json")
    json.loads(first.recv())
    hold = json.loads(first.recv(timeout=deadline_s(3)))  # the test simulator's watchdog is 0.5 s
    assert hold["type"] == "hold"
    second = _stream(gateway_url, session["id"], "json")
    assert json.loads(second.recv())["type"] == "metadata"
    with pytest.raises(ConnectionClosed) as closed:
        first.recv(timeout=deadline_s(3))
    assert closed.value.rcvd.code == 4000
    second.close()


def test_unknown_session_stream_is_refused_with_404(gateway_url: str) -> None:
    with pytest.raises(InvalidStatus) as refused:
        _stream(gateway_url, "0" * 32)
    assert refused.value.response.status_code == 404
    assert json.loads(bytes(refused.value.response.body))["detail"].startswith("no simulator")


def test_an_episode_replayed_over_the_stream_ends_as_in_process(gateway_url: str) -> None:
    """Real physics on both sides: the same seed and actions give the same outcome."""
    actions, final = scripted_actions("strip2-left", 2, ("small", "rectangular"))
    assert final.outcome.status == "success"
    session = _session(gateway_url, config="strip2-left", seed=2)
    with _stream(gateway_url, session["id"]) as ws:
        ws.recv()
        chunks = np.array_split(actions, max(1, len(actions) // 20))
        for seq, chunk in enumerate(chunks):
            ws.send(msgpack_numpy.packb({"seq": seq, "actions": chunk}))
            reply = msgpack_numpy.unpackb(ws.recv())
    assert reply["obs"]["outcome"]["status"] == "success", reply["obs"]["outcome"]
    assert reply["obs"]["tick"] == final.tick


def test_paced_mode_keeps_real_time(gateway_url: str) -> None:
    session = _session(gateway_url, paced=True)
    q = httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}/state", headers=AUTH).json()[
        "qpos"
    ]
    with _stream(gateway_url, session["id"], "json") as ws:
        ws.recv()
        started = time.perf_counter()
        ws.send(json.dumps({"seq": 0, "actions": [[*q, 0.0]] * 20}))
        reply = json.loads(ws.recv())
        elapsed = time.perf_counter() - started
    assert reply["executed"] == 20
    # Never faster than real time (20 ticks at 20 Hz); the upper bound only catches a clock
    # that stopped, generous on a loaded machine.
    assert 0.9 <= elapsed <= deadline_s(5.0)
    # The clock kept running while the client was connected: ticks passed after the chunk.
    assert (
        httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}", headers=AUTH).json()["tick"]
        >= 20
    )


def test_sessions_survive_a_simulator_restart(log_dir, redis_url: str) -> None:  # type: ignore[no-untyped-def]
    from tests.support.processes import start_app

    env = {"REDIS_URL": redis_url}
    first, url = start_app("sim-restart-a", "sim.app:create_app", log_dir, env)
    try:
        session = httpx.post(f"{url}/sessions", json={"task": "tabletop", "seed": 7}).json()
        q = httpx.get(f"{url}/sessions/{session['id']}/state").json()["qpos"]
        with connect(url.replace("http", "ws") + f"/sessions/{session['id']}/stream") as ws:
            ws.recv()
            ws.send(msgpack_numpy.packb({"seq": 0, "actions": np.tile([*q, 1.0], (30, 1))}))
            before = msgpack_numpy.unpackb(ws.recv())["obs"]
    finally:
        first.stop()
    second, url = start_app("sim-restart-b", "sim.app:create_app", log_dir, env)
    try:
        restored = httpx.get(f"{url}/sessions/{session['id']}/state").json()
    finally:
        second.stop()
    assert restored["tick"] == before["tick"] == 30
    np.testing.assert_allclose(restored["qpos"], before["qpos"], atol=1e-9)
    assert restored["gripper"] == 1.0


def test_scene_graph_endpoint(gateway_url: str) -> None:
    session = _session(gateway_url)
    base = f"{gateway_url}/v1/sim/sessions/{session['id']}/scene-graph"
    graph = httpx.get(base, headers=AUTH).json()
    assert graph["box_source"] == "segmentation" and graph["tick"] == 0
    names = {n["name"] for n in graph["nodes"]}
    assert {"gripper", "small charger", "strip socket 0", "dock"} <= names
    assert "small charger inside dock" in graph["text"]
    projected = httpx.get(f"{base}?boxes=projection&width=160&height=120", headers=AUTH).json()
    assert projected["box_source"] == "projection" and projected["width"] == 160


def test_concurrent_sessions_are_isolated(gateway_url: str) -> None:
    import concurrent.futures

    def drive(seed: int) -> tuple[int, list[float]]:
        session = _session(gateway_url, config="strip2-left", seed=seed)
        q = np.array(
            httpx.get(f"{gateway_url}/v1/sim/sessions/{session['id']}/state", headers=AUTH).json()[
                "qpos"
            ]
        )
        target = q + (0.05 if seed % 2 else -0.05)
        with _stream(gateway_url, session["id"]) as ws:
            ws.recv()
            for seq in range(10):
                ws.send(
                    msgpack_numpy.packb(
                        {"seq": seq, "actions": np.tile(np.append(target, 0.0), (5, 1))}
                    )
                )
                reply = msgpack_numpy.unpackb(ws.recv())
        return reply["obs"]["tick"], reply["obs"]["qpos"]

    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        results = list(pool.map(drive, [1, 2, 3, 4]))
    assert [tick for tick, _ in results] == [50, 50, 50, 50]
    # Odd seeds moved up, even seeds down: no session saw another's commands.
    first = [q[0] for _, q in results]
    assert first[0] > first[1] and first[2] > first[3]
