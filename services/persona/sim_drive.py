"""Drive the simulator's persona robot with a session's decisions (section 4.3.5's action
library), over the simulator's own action stream (`hri-sim-stream/1`, msgpack).

Simulated time follows the pose frames' clock: at a frame of time t the stage is advanced
to tick round((t - t_first) * 20) with the planned actions, carrying that frame's people so
the scene shows them. A new state, or a new waist yaw, replans from the last commanded
joint targets: the limit-aware in-between into the motion at that yaw, then the motion;
while the state holds, its motion repeats. The face channel is the state's face. The
action library comes from the simulator's HTTP-free core, so plans and physics agree."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np
import websockets

from shared import msgpack_numpy
from shared.clients.base import ServiceError, ServiceUnreachable
from shared.clients.sim import SimClient
from shared.conventions import CONTROL_HZ
from shared.domain_errors import Unavailable
from shared.models.persona import RobotState
from shared.models.sim import SessionCreate
from sim.core.persona.action_library import library
from sim.core.persona.motion_queue import MotionQueue

STAGE_TASK = "persona_stage"
STAGE_CONFIG = "cafe"
MAX_SHOWN_PEOPLE = 4  # the stage's kinematic bodies


class SimLinkLost(Unavailable):
    """The simulator session cannot be driven (gone, closed, unreachable)."""


def shown_people(people: dict[str, Any]) -> dict[str, list[list[float]]]:
    """The nearest people the stage can show, as plain lists (COCO-17 frames only)."""
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in people.items()}
    usable = {k: a for k, a in arrays.items() if a.shape == (17, 3) and np.isfinite(a).all()}
    nearest = sorted(usable, key=lambda k: float(np.hypot(*usable[k][0, :2])))
    return {k: usable[k].tolist() for k in nearest[:MAX_SHOWN_PEOPLE]}


class SimDriver:
    def __init__(self, sim_url: str, seed: int, session_id: str | None, timeout_s: float) -> None:
        self.base = sim_url.rstrip("/")
        self.seed = seed
        self.sim_session_id = session_id or ""
        self.timeout_s = timeout_s
        self.motions = MotionQueue(library())
        self.ws: Any = None
        self.seq = 0
        self.tick = 0
        self.max_chunk = 64
        self.t0: float | None = None
        self.tick0 = 0

    async def start(self, state: RobotState) -> None:
        try:
            async with SimClient(self.base, timeout_s=self.timeout_s) as client:
                if not self.sim_session_id:
                    created = await client.create_session(
                        SessionCreate(task=STAGE_TASK, config=STAGE_CONFIG, seed=self.seed)
                    )
                    self.sim_session_id = created.id
            await self._connect()
        except (ServiceUnreachable, ServiceError, OSError, websockets.WebSocketException) as exc:
            raise SimLinkLost(f"cannot drive the simulator's persona stage: {exc}") from None
        self.motions.set(state.motion, state.face, self.motions.yaw_index)

    async def _connect(self) -> None:
        url = self.base.replace("http", "ws", 1) + f"/sessions/{self.sim_session_id}/stream"
        self.ws = await asyncio.wait_for(
            websockets.connect(f"{url}?encoding=msgpack", max_size=8 * 1024 * 1024),
            self.timeout_s,
        )
        metadata = msgpack_numpy.unpackb(await asyncio.wait_for(self.ws.recv(), self.timeout_s))
        self.seq = int(metadata.get("last_seq", -1)) + 1
        self.tick = self.tick0 = int(metadata.get("tick", 0))
        self.max_chunk = int(metadata.get("max_chunk", 64))
        target = metadata.get("obs", {}).get("arm_target")
        if target is not None:
            joints = len(self.motions.target)
            self.motions.target = np.asarray(target, dtype=np.float64)[:joints]
        self.t0 = None

    async def advance(self, t: float, decision: Any, people: dict[str, Any]) -> int:
        if self.t0 is None:
            self.t0 = t
        self.motions.set(decision.state.motion, decision.state.face, decision.yaw_index)
        due = self.tick0 + math.floor((t - self.t0) * CONTROL_HZ + 1e-9)
        count = due - self.tick
        first = True
        while count > 0:
            chunk = self.motions.take(min(count, self.max_chunk))
            command: dict[str, Any] = {"seq": self.seq, "actions": chunk.tolist()}
            if first:
                command["people"] = shown_people(people)
                first = False
            await self._send(command)
            count -= len(chunk)
        return self.tick

    async def _send(self, command: dict[str, Any]) -> None:
        try:
            await self.ws.send(msgpack_numpy.packb(command))
            reply: dict[str, Any] = {"type": "hold"}
            while reply.get("type") == "hold":  # the watchdog's, after a pause in the frames
                reply = msgpack_numpy.unpackb(
                    await asyncio.wait_for(self.ws.recv(), self.timeout_s)
                )
        except (OSError, TimeoutError, websockets.WebSocketException) as exc:
            raise SimLinkLost(
                f"the simulator's stream ended ({type(exc).__name__}: {exc})"
            ) from None
        if reply.get("type") != "observation":
            raise SimLinkLost(f"the simulator answered {reply.get('type')!r}: {reply}")
        self.seq += 1
        obs = reply["obs"]
        self.tick = int(obs["tick"])

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()
            self.ws = None


DriverFactory = Callable[..., Awaitable[SimDriver]]


def sim_driver_factory(sim_url: str | None, timeout_s: float = 30.0) -> DriverFactory:
    async def make(seed: int, session_id: str | None = None) -> SimDriver:
        from shared.registry import SERVICES

        return SimDriver(sim_url or SERVICES["sim"].resolved_url(), seed, session_id, timeout_s)

    return make
