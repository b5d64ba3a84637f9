"""One pose-stream connection (docs/persona-stream-protocol.md): pose frames in, one answer
out for each, in the frame's encoding: a `decision`, or an `error` naming the field when
the frame's content cannot be used (wrong joint count, NaN, unknown layout, time going
back); the frame is then ignored whole and the session goes on. A frame that breaks the
protocol itself (undecodable, not a map, no integer seq) closes the socket with a close
code and a reason; the session stays as it was. A newer connection to a session closes the
older one with 4000."""

from __future__ import annotations

import contextlib
import json
import logging
import math
import time
from typing import Any

from starlette.websockets import WebSocket, WebSocketDisconnect, WebSocketState

from services.persona.engine.interaction import Step
from services.persona.sessions import PersonaSession, SessionManager
from shared import msgpack_numpy
from shared.domain_errors import DomainError
from shared.models.common import MAX_WIRE_INT
from shared.models.persona_api import DecisionFrame, PersonCues
from shared.ws_frames import INVALID_PAYLOAD, FrameRejected, decode

PROTOCOL = "hri-persona-stream/1"
SUPERSEDED = 4000
SAVE_EVERY_S = 5.0
log = logging.getLogger(__name__)


class FrameError(Exception):
    def __init__(self, field: str, detail: str) -> None:
        super().__init__(detail)
        self.field, self.detail = field, detail


def _seq(payload: Any) -> int:
    if not isinstance(payload, dict):
        raise FrameRejected(INVALID_PAYLOAD, "a frame must be a map with seq, t, layout, people")
    seq = payload.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= MAX_WIRE_INT:
        raise FrameRejected(INVALID_PAYLOAD, f"seq must be an integer in 0..{MAX_WIRE_INT}")
    return seq


def parse_frame(
    payload: dict[str, Any], last_seq: int, max_people: int
) -> tuple[float, str, dict[int, Any]]:
    seq = payload["seq"]
    if seq <= last_seq:
        raise FrameError("seq", f"seq must increase; the last frame read was {last_seq}")
    unknown = sorted(set(payload) - {"seq", "t", "layout", "people"})
    if unknown:
        raise FrameError(unknown[0], f"unknown field {unknown[0]!r}")
    t = payload.get("t")
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
        raise FrameError("t", "t must be a finite number of seconds")
    layout = payload.get("layout", "coco17")
    if not isinstance(layout, str):
        raise FrameError("layout", "layout must be a string (coco17 or zed34)")
    people = payload.get("people")
    if not isinstance(people, dict):
        raise FrameError("people", "people must be a map from track id to keypoints")
    if len(people) > max_people:
        raise FrameError("people", f"at most {max_people} people in a frame; got {len(people)}")
    parsed: dict[int, Any] = {}
    for key, keypoints in people.items():
        text = str(key)
        if not text.isdigit() or int(text) > MAX_WIRE_INT:
            raise FrameError(f"people.{text[:20]}", "a track id must be a non-negative integer")
        parsed[int(text)] = keypoints
    return float(t), layout, parsed


def decision_frame(seq: int, step: Step, sim_tick: int | None) -> DecisionFrame:
    d = step.decision
    return DecisionFrame(
        seq=seq,
        t=d.t,
        person_of_interest=None if d.person_of_interest is None else str(d.person_of_interest),
        people={
            str(r.id): PersonCues(
                cues=r.observation,
                curiosity=r.curiosity,
                refined_curiosity=d.refined.get(r.id, 0.0),
                heading_rad=r.heading_rad,
                distance_m=r.distance_m,
            )
            for r in step.readings
        },
        state=d.state,
        changed=d.changed,
        yaw_index=d.yaw_index,
        yaw_rad=d.yaw_rad,
        sim_tick=sim_tick,
    )


class PoseStream:
    def __init__(
        self,
        websocket: WebSocket,
        session: PersonaSession,
        sessions: SessionManager,
        max_frame_bytes: int,
        max_people: int,
    ) -> None:
        self.ws = websocket
        self.session = session
        self.sessions = sessions
        self.max_frame_bytes = max_frame_bytes
        self.max_people = max_people

    async def _send(self, frame: dict[str, Any], binary: bool) -> None:
        if binary:
            await self.ws.send_bytes(msgpack_numpy.packb(frame))
        else:
            await self.ws.send_text(json.dumps(frame))

    async def run(self) -> None:
        await self.ws.accept()
        session = self.session
        older, session.connection = session.connection, self
        if older is not None:
            await older.close(SUPERSEDED, "superseded by a newer connection")
        binary = self.ws.query_params.get("encoding", "msgpack") == "msgpack"
        await self._send(self._metadata(), binary)
        saved_at = time.monotonic()
        try:
            while True:
                message = await self.ws.receive()
                if message["type"] == "websocket.disconnect":
                    break
                try:
                    payload, binary = decode(message, self.max_frame_bytes)
                    seq = _seq(payload)
                except FrameRejected as exc:
                    await self.close(exc.code, exc.reason)
                    break
                async with session.lock:
                    answer = await self._answer(payload, seq)
                await self._send(answer, binary)
                if time.monotonic() - saved_at > SAVE_EVERY_S:
                    await self.sessions.save(session)
                    saved_at = time.monotonic()
        except WebSocketDisconnect:
            pass
        finally:
            if session.connection is self:
                session.connection = None
            with contextlib.suppress(Exception):
                await self.sessions.save(session)

    async def _answer(self, payload: dict[str, Any], seq: int) -> dict[str, Any]:
        session = self.session
        try:
            t, layout, people = parse_frame(payload, session.last_seq, self.max_people)
            step = session.interaction.step(t, layout, people)
        except FrameError as exc:
            return {"type": "error", "seq": seq, "field": exc.field, "detail": exc.detail}
        except DomainError as exc:
            field = exc.field or "frame"
            return {"type": "error", "seq": seq, "field": field, "detail": exc.message}
        session.last_seq = seq
        tick = None
        if session.driver is not None:
            try:
                tick = await session.driver.advance(t, step.decision, payload["people"])
            except DomainError as exc:  # the simulator went away: decisions go on
                return {
                    **decision_frame(seq, step, None).model_dump(mode="json"),
                    "sim_error": exc.message,
                }
        return decision_frame(seq, step, tick).model_dump(mode="json")

    def _metadata(self) -> dict[str, Any]:
        s = self.session
        return {
            "type": "metadata",
            "protocol": PROTOCOL,
            "session_id": s.id,
            "persona": s.persona,
            "version": s.version,
            "layouts": ["coco17", "zed34"],
            "state": s.interaction.state.model_dump(),
            "last_seq": s.last_seq,
            "sim_session_id": s.sim_session_id,
        }

    async def close(self, code: int, reason: str) -> None:
        if self.ws.application_state == WebSocketState.CONNECTED:
            with contextlib.suppress(Exception):
                await self.ws.close(code, reason)
