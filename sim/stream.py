"""One action-stream connection (docs/sim-stream-protocol.md).

Unpaced: each command runs as soon as it arrives, as fast as physics allows, and is
answered with the observation after its last action. Paced: a 20 Hz clock runs while the
client is connected; it executes queued actions one per tick and, when none are queued,
keeps the arm on its last target, so simulated time passes in real time. In both modes a
client silent for `watchdog_s` gets a safe hold (targets := measured joint positions) and a
`hold` frame. A newer connection to the same session supersedes an older one (close 4000),
which makes reconnecting after a dropped network always work.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from typing import Any

import anyio
import numpy as np
from starlette.websockets import WebSocket, WebSocketDisconnect

from shared.conventions import CONTROL_HZ
from shared.domain_errors import InvalidInput
from shared.models.sim import StreamHold, StreamMetadata
from shared.settings.sim import SimSettings
from sim.core.observation import observation_frame, observation_keys, observation_public
from sim.core.physics.control import PHYSICS_TIMESTEP, SUBSTEPS
from sim.core.rendering import FrameRenderer, RenderingUnavailable, encode
from sim.sessions import Session, SessionManager
from sim.stream_frames import Command, FrameRejected, decode, parse_command
from sim.stream_frames import encode as encode_frame

PROTOCOL = "hri-sim-stream/1"
SUPERSEDED = 4000
STREAM_IMAGE_SIZE = (224, 224)


def metadata(session: Session, settings: SimSettings) -> StreamMetadata:
    robot = session.task.robot
    return StreamMetadata(
        protocol=PROTOCOL,
        session_id=session.id,
        task=session.task.name,
        config=session.state.config.name,
        instruction=session.state.config.instruction,
        action_dim=robot.action_dim,
        action_names=robot.action_names,
        action_low=robot.action_lower.tolist(),
        action_high=robot.action_upper.tolist(),
        velocity_limit=robot.action_velocity_limit.tolist(),
        control_hz=CONTROL_HZ,
        physics_timestep=PHYSICS_TIMESTEP,
        substeps=SUBSTEPS,
        max_chunk=settings.max_chunk,
        watchdog_s=settings.watchdog_s,
        paced=session.paced,
        tick=session.state.tick,
        last_seq=session.last_seq,
        restored=session.restored,
        observation_keys=observation_keys(session.task),
        obs=observation_public(session.task, session.state),
    )


class StreamConnection:
    def __init__(
        self,
        websocket: WebSocket,
        session: Session,
        manager: SessionManager,
        settings: SimSettings,
        renderer: FrameRenderer,
    ) -> None:
        self.ws = websocket
        self.session = session
        self.manager = manager
        self.settings = settings
        self.renderer = renderer
        self.in_flight = 0  # commands received and not yet answered (paced mode)
        self.binary = websocket.query_params.get("encoding", "msgpack") != "json"
        self.held = False
        self.ticks_since_checkpoint = 0
        self.queue: asyncio.Queue[Command] = asyncio.Queue(maxsize=2)

    async def run(self) -> None:
        previous = self.session.stream_token
        self.session.stream_token = self
        if isinstance(previous, StreamConnection):
            await previous.close(SUPERSEDED, "superseded by a newer connection")
        await self.ws.accept()
        ticker = None
        try:
            frame = metadata(self.session, self.settings).model_dump()
            frame["obs"] = observation_frame(self.session.task, self.session.state)
            await self.send(frame, self.binary)
            if self.session.paced:
                ticker = asyncio.create_task(self._paced_clock())
            await self._receive_loop()
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            if ticker is not None:
                ticker.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await ticker
            if self.session.stream_token is self:
                self.session.stream_token = None
                await self.manager.save_live(self.session)

    async def close(self, code: int, reason: str) -> None:
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await self.ws.close(code=code, reason=reason)

    async def send(self, frame: dict[str, Any], binary: bool) -> None:
        await self.ws.send(encode_frame(frame, binary))

    async def _receive_loop(self) -> None:
        while True:
            try:
                message = await asyncio.wait_for(self.ws.receive(), self.settings.watchdog_s)
            except TimeoutError:
                await self._watchdog()
                continue
            if message["type"] == "websocket.disconnect":
                return
            if self.session.stream_token is not self or self.session.deleted:
                return
            try:
                payload, binary = decode(message, self.settings.stream_frame_bytes)
                command = parse_command(
                    payload,
                    binary,
                    self.session.task.limiter,
                    self.session.last_seq,
                    self.settings.max_chunk,
                    self.session.task.parse_command_fields,
                )
            except FrameRejected as rejected:
                await self.close(rejected.code, rejected.reason)
                return
            self.session.last_seq = command.seq
            self.session.restored = False  # the client has resumed from where it stood
            self.held = False
            if self.session.paced:
                self.in_flight += 1
                await self.queue.put(command)
            else:
                await self._execute_now(command)

    async def _watchdog(self) -> None:
        # A client waiting for a long chunk to play out is not silent.
        if self.held or self.in_flight:
            return
        async with self.session.lock:
            self.session.hold()
        self.held = True
        hold = StreamHold(
            reason=f"no command for {self.settings.watchdog_s:g} s", tick=self.session.state.tick
        )
        await self.send(hold.model_dump(), self.binary)

    async def _execute_now(self, command: Command) -> None:
        started = time.perf_counter()
        async with self.session.lock:
            executed = await anyio.to_thread.run_sync(
                self.session.execute, command.actions, command.fields
            )
            step_ms = (time.perf_counter() - started) * 1000
            await self._reply(command, executed, step_ms, started)
        await self._maybe_checkpoint(executed)

    async def _reply(self, command: Command, executed: int, step_ms: float, started: float) -> None:
        session = self.session
        frame: dict[str, Any] = {
            "type": "observation",
            "seq": command.seq,
            "executed": executed,
            "obs": observation_frame(session.task, session.state),
        }
        if command.render:
            try:
                image = await self.renderer.rgb(
                    session.state,
                    command.render,  # type: ignore[arg-type]
                    *STREAM_IMAGE_SIZE,
                )
                frame["image"] = encode(image, "jpeg", quality=80)
            except (RenderingUnavailable, InvalidInput) as exc:
                frame["image_error"] = str(exc)
        frame["server_timing"] = {
            "step_ms": round(step_ms, 3),
            "total_ms": round((time.perf_counter() - started) * 1000, 3),
        }
        await self.send(frame, command.binary)

    async def _maybe_checkpoint(self, ticks: int) -> None:
        self.ticks_since_checkpoint += ticks
        if self.ticks_since_checkpoint >= self.settings.checkpoint_every_ticks:
            self.ticks_since_checkpoint = 0
            await self.manager.save_live(self.session)

    async def _paced_clock(self) -> None:
        period = 1.0 / CONTROL_HZ
        deadline = time.perf_counter()
        current: Command | None = None
        index = 0
        started = 0.0
        step_ms = 0.0
        while True:
            deadline += period
            fields: Any = None
            if current is None and not self.queue.empty():
                current, index, started, step_ms = (
                    self.queue.get_nowait(),
                    0,
                    time.perf_counter(),
                    0.0,
                )
                fields = current.fields
            session = self.session
            t0 = time.perf_counter()
            async with session.lock:
                if current is not None:
                    action = current.actions[index]
                    index += 1
                else:  # nothing queued: time passes, the arm keeps its target
                    action = np.append(session.state.arm_target, session.state.gripper)
                executed = await anyio.to_thread.run_sync(session.execute, action[None, :], fields)
                step_ms += (time.perf_counter() - t0) * 1000
                if current is not None and (index >= len(current.actions) or executed == 0):
                    await self._reply(current, index if executed else index - 1, step_ms, started)
                    current = None
                    self.in_flight -= 1
            await self._maybe_checkpoint(1)
            await asyncio.sleep(max(0.0, deadline - time.perf_counter()))
