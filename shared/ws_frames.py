"""Decoding of the platform's WebSocket frames: msgpack (binary, arrays possibly in the
msgpack-numpy encoding) or JSON (text). A frame that cannot be decoded raises
`FrameRejected` with the close code of RFC 6455 and a reason short enough for a close
frame; the connection closes with them and the session behind it is unchanged."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from shared import msgpack_numpy

UNSUPPORTED = 1003
INVALID_PAYLOAD = 1007
POLICY_VIOLATION = 1008
TOO_BIG = 1009


class FrameRejected(Exception):
    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason[:120]  # a close reason must fit in 123 bytes


def decode(message: Mapping[str, Any], max_bytes: int) -> tuple[Any, bool]:
    """(payload, binary) of a received ASGI websocket message."""
    raw = message.get("bytes")
    if raw is not None:
        if not raw:
            raise FrameRejected(UNSUPPORTED, "empty frame")
        if len(raw) > max_bytes:
            raise FrameRejected(TOO_BIG, f"frame exceeds {max_bytes} bytes")
        try:
            return msgpack_numpy.unpackb(raw, max_bytes=max_bytes), True
        except msgpack_numpy.FrameError as exc:
            raise FrameRejected(INVALID_PAYLOAD, f"bad msgpack frame: {exc}") from None
    text = message.get("text")
    if not text:
        raise FrameRejected(UNSUPPORTED, "empty frame")
    if len(text) > max_bytes:
        raise FrameRejected(TOO_BIG, f"frame exceeds {max_bytes} bytes")
    try:
        return json.loads(text), False
    except ValueError as exc:
        raise FrameRejected(INVALID_PAYLOAD, f"bad JSON frame: {exc}") from None
