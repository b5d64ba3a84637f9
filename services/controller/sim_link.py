"""A `RobotLink` over the simulator service: observations and scene graphs over REST, actions
over the session's WebSocket stream (`hri-sim-stream/1`, msgpack). Every wait is bounded,
so a simulator that goes away ends the execution with an error instead of hanging it."""

from __future__ import annotations

import asyncio
from typing import Any

import numpy as np
import websockets

from services.controller.engine.executor import LinkObservation
from services.controller.engine.features import RobotState
from shared import msgpack_numpy
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.sim import SimClient


class LinkError(RuntimeError):
    """The simulator session cannot be driven any more (gone, closed, unreachable)."""


def _observation(obs: dict[str, Any]) -> LinkObservation:
    outcome = obs.get("outcome", {})
    return LinkObservation(
        RobotState.from_observation(obs),
        int(obs["tick"]),
        str(outcome.get("status", "running")),
        str(outcome.get("reason", "")),
    )


class SimStreamLink:
    def __init__(
        self, sim_url: str, session_id: str, timeout_s: float = 30.0, record_frames: int = 0
    ) -> None:
        self.base = sim_url.rstrip("/")
        self.record_frames = record_frames  # keep up to this many camera frames (JPEG)
        self.frames: list[tuple[int, bytes]] = []
        self.session_id = session_id
        self.timeout_s = timeout_s
        self.http = SimClient(self.base, timeout_s=timeout_s)
        self.ws: Any = None
        self.seq = 0
        self.watchdog_s = 1.0
        self.last: LinkObservation | None = None

    async def _get(self, path: str, **params: Any) -> dict[str, Any]:
        try:
            response = await self.http.request(
                "GET", f"/sessions/{self.session_id}{path}", params=params
            )
        except ServiceUnreachable as exc:
            raise LinkError(f"the simulator is {exc.state} ({exc.cause})") from None
        except ServiceError as exc:
            if exc.status == 404:
                raise LinkError(f"the simulator session {self.session_id} is gone") from None
            raise LinkError(f"the simulator answered {exc}") from None
        data: dict[str, Any] = response.json()
        return data

    async def connect(self) -> None:
        url = self.base.replace("http", "ws", 1) + f"/sessions/{self.session_id}/stream"
        try:
            self.ws = await asyncio.wait_for(
                websockets.connect(f"{url}?encoding=msgpack", max_size=8 * 1024 * 1024),
                self.timeout_s,
            )
            metadata = msgpack_numpy.unpackb(await asyncio.wait_for(self.ws.recv(), self.timeout_s))
        except (OSError, TimeoutError, websockets.WebSocketException) as exc:
            raise LinkError(
                f"cannot open the session's stream ({type(exc).__name__}: {exc})"
            ) from None
        self.seq = int(metadata.get("last_seq", -1)) + 1
        self.watchdog_s = float(metadata.get("watchdog_s", 1.0))

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()
        await self.http.aclose()

    async def observe(self) -> LinkObservation:
        self.last = _observation(await self._get("/state"))
        return self.last

    async def scene(self) -> str:
        # projection boxes: System 1 reads the centres, which do not need a render
        return str((await self._get("/scene-graph", boxes="projection"))["text"])

    async def act(self, actions: np.ndarray) -> LinkObservation:
        if self.ws is None:
            await self.connect()
        seq = self.seq
        self.seq += 1
        frame: dict[str, Any] = {"seq": seq, "actions": np.asarray(actions, dtype=np.float64)}
        if len(self.frames) < self.record_frames:
            frame["render"] = "scene"  # the stream attaches the frame after the chunk
        try:
            await self.ws.send(msgpack_numpy.packb(frame))
            while True:
                reply = msgpack_numpy.unpackb(
                    await asyncio.wait_for(self.ws.recv(), self.timeout_s)
                )
                if reply.get("type") == "observation" and reply.get("seq") == seq:
                    break
        except TimeoutError:
            raise LinkError(f"no observation from the simulator in {self.timeout_s} s") from None
        except websockets.ConnectionClosed as exc:
            raise LinkError(f"the simulator closed the stream ({exc.code}: {exc.reason})") from None
        self.last = _observation(reply["obs"])
        if isinstance(reply.get("image"), bytes):
            self.frames.append((self.last.tick, reply["image"]))
        return self.last

    async def hold(self) -> None:
        """The simulator's own safe hold: one command holding the measured joints, then
        silence until the stream's watchdog sets the targets to the measured joints (past the
        velocity limit, which a held command could not: an arm pressed against something lags
        far behind its targets). Bounded: the watchdog's period plus two seconds."""
        last = self.last or await self.observe()
        await self.act(np.append(last.state.qpos, last.state.gripper)[None])
        deadline = self.watchdog_s + 2.0
        try:
            while True:
                reply = msgpack_numpy.unpackb(await asyncio.wait_for(self.ws.recv(), deadline))
                if reply.get("type") == "hold":
                    return
        except TimeoutError:
            raise LinkError(f"the simulator did not hold the arm within {deadline} s") from None
        except websockets.ConnectionClosed as exc:
            raise LinkError(f"the simulator closed the stream ({exc.code}: {exc.reason})") from None
