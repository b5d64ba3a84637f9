"""Decoding and checking of action-stream frames (docs/sim-stream-protocol.md).

A frame that cannot be decoded or does not follow the protocol raises `FrameRejected`
carrying the WebSocket close code and the reason; the stream closes that one socket with
them and the session stays as it was.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shared import msgpack_numpy
from shared.models.common import MAX_WIRE_INT
from shared.ws_frames import (  # re-exported: the stream's codes and decoding are the shared ones
    INVALID_PAYLOAD,
    POLICY_VIOLATION,
    TOO_BIG,
    UNSUPPORTED,
    FrameRejected,
    decode,
)
from sim.core.commands import CommandRefused
from sim.core.physics.control import ActionError, ActionLimiter

__all__ = [
    "INVALID_PAYLOAD",
    "POLICY_VIOLATION",
    "TOO_BIG",
    "UNSUPPORTED",
    "Command",
    "FrameRejected",
    "decode",
    "encode",
    "parse_command",
]

FieldParser = Callable[[Mapping[str, Any]], dict[str, Any]]


@dataclass(frozen=True)
class Command:
    seq: int
    actions: np.ndarray  # (H, D), finite, right dimension
    render: str | None
    binary: bool  # answer in the same encoding
    fields: Mapping[str, Any] = field(default_factory=dict)  # the task's own, checked


def parse_command(
    payload: Any,
    binary: bool,
    limiter: ActionLimiter,
    last_seq: int,
    max_chunk: int,
    task_fields: FieldParser | None = None,
) -> Command:
    """A checked command; `task_fields` checks the task's own fields (the stage's people)."""
    if not isinstance(payload, dict):
        raise FrameRejected(INVALID_PAYLOAD, "a frame must be a map with seq and action(s)")
    seq = payload.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int | np.integer):
        raise FrameRejected(INVALID_PAYLOAD, "seq must be an integer")
    if not 0 <= seq <= MAX_WIRE_INT:
        # Past it the seq cannot be answered in every encoding (msgpack stops at 64 bits).
        raise FrameRejected(INVALID_PAYLOAD, f"seq must be in 0..{MAX_WIRE_INT} (2**53 - 1)")
    if seq <= last_seq:
        raise FrameRejected(POLICY_VIOLATION, f"seq must increase; last executed {last_seq}")
    has_one, has_chunk = "action" in payload, "actions" in payload
    if has_one == has_chunk:
        raise FrameRejected(INVALID_PAYLOAD, "send exactly one of action or actions")
    raw = payload["action"] if has_one else payload["actions"]
    try:
        actions = limiter.check_shape(np.asarray(raw, dtype=np.float64))
    except (ActionError, ValueError, TypeError) as exc:
        raise FrameRejected(INVALID_PAYLOAD, str(exc)) from None
    if has_one and actions.shape[0] != 1:
        raise FrameRejected(INVALID_PAYLOAD, "action must be one vector; use actions for chunks")
    if actions.shape[0] > max_chunk:
        raise FrameRejected(TOO_BIG, f"chunk of {actions.shape[0]} actions exceeds {max_chunk}")
    render = payload.get("render")
    if render not in (None, "scene", "wrist"):
        raise FrameRejected(INVALID_PAYLOAD, "render must be scene, wrist or absent")
    try:
        fields = task_fields(payload) if task_fields is not None else {}
    except CommandRefused as exc:
        raise FrameRejected(INVALID_PAYLOAD, str(exc)) from None
    return Command(int(seq), actions, render, binary, fields)


def encode(frame: dict[str, Any], binary: bool) -> dict[str, Any]:
    """An ASGI send message: msgpack bytes, or JSON text (bytes fields as base64)."""
    if binary:
        return {"type": "websocket.send", "bytes": msgpack_numpy.packb(frame)}
    jsonable = {
        k: base64.b64encode(v).decode() if isinstance(v, bytes) else v for k, v in frame.items()
    }
    return {"type": "websocket.send", "text": json.dumps(jsonable)}
