"""WebSocket proxying through a real gateway process to a real upstream process."""

import time
from pathlib import Path

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from shared import msgpack_numpy
from tests.conftest import TEST_KEY

pytestmark = pytest.mark.integration
AUTH = [("Authorization", f"Bearer {TEST_KEY}")]


def _ws(gateway_url: str, path: str) -> str:
    return gateway_url.replace("http://", "ws://") + path


def test_binary_and_text_frames_round_trip(gateway_url: str) -> None:
    frame = msgpack_numpy.packb({"seq": 1, "actions": np.ones((10, 7), dtype=np.float32)})
    with connect(_ws(gateway_url, "/v1/echo/ws/echo"), additional_headers=AUTH) as ws:
        ws.send(frame)
        assert ws.recv() == frame
        ws.send("plain text")
        assert ws.recv() == "plain text"
        for i in range(200):  # ordering holds under load
            ws.send(f"m{i}")
        assert [ws.recv() for _ in range(200)] == [f"m{i}" for i in range(200)]


def test_upstream_close_code_and_reason_reach_the_client(gateway_url: str) -> None:
    with connect(_ws(gateway_url, "/v1/echo/ws/echo"), additional_headers=AUTH) as ws:
        ws.send("close:4003:bad frame at seq 9")
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv()
    assert closed.value.rcvd is not None
    assert (closed.value.rcvd.code, closed.value.rcvd.reason) == (4003, "bad frame at seq 9")


def test_upstream_refusing_the_handshake_refuses_the_client_alike(gateway_url: str) -> None:
    # Closing before accept is an HTTP 403 refusal in ASGI; the client sees the same.
    with pytest.raises(InvalidStatus) as refused:
        connect(_ws(gateway_url, "/v1/echo/ws/private"), additional_headers=AUTH)
    assert refused.value.response.status_code == 403


def test_websocket_without_key_is_refused_with_401(gateway_url: str) -> None:
    with pytest.raises(InvalidStatus) as refused:
        connect(_ws(gateway_url, "/v1/echo/ws/echo"))
    assert refused.value.response.status_code == 401


def test_query_token_is_accepted_for_browsers(gateway_url: str) -> None:
    with connect(_ws(gateway_url, f"/v1/echo/ws/echo?access_token={TEST_KEY}")) as ws:
        ws.send("hi")
        assert ws.recv() == "hi"


def test_a_query_token_reaches_no_service_and_no_log(gateway_url: str, log_dir: Path) -> None:
    with connect(_ws(gateway_url, f"/v1/echo/ws/echo?access_token={TEST_KEY}&n=1")) as ws:
        ws.send("hi")
        assert ws.recv() == "hi"
    time.sleep(0.2)  # the processes' log lines of that handshake are flushed by now
    logs = {path.name: path.read_text(errors="replace") for path in log_dir.rglob("*.log")}
    assert logs and not [name for name, text in logs.items() if TEST_KEY in text]


def test_unknown_upstream_route_keeps_its_status(gateway_url: str) -> None:
    with pytest.raises(InvalidStatus) as refused:
        connect(_ws(gateway_url, "/v1/echo/ws/none"), additional_headers=AUTH)
    assert refused.value.response.status_code in (403, 404)


def test_dead_upstream_is_503(gateway_url: str) -> None:
    with pytest.raises(InvalidStatus) as refused:
        connect(_ws(gateway_url, "/v1/dead/ws"), additional_headers=AUTH)
    assert refused.value.response.status_code == 503


def test_one_client_closing_does_not_disturb_another(gateway_url: str) -> None:
    with connect(_ws(gateway_url, "/v1/echo/ws/echo"), additional_headers=AUTH) as steady:
        with connect(_ws(gateway_url, "/v1/echo/ws/echo"), additional_headers=AUTH) as leaver:
            leaver.send("bye")
            assert leaver.recv() == "bye"
        steady.send("still here")
        assert steady.recv() == "still here"
