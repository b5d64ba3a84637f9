"""Frame decoding answers each broken frame with the close code the protocol doc names."""

from __future__ import annotations

import pytest

from shared import msgpack_numpy
from sim.stream_frames import INVALID_PAYLOAD, TOO_BIG, UNSUPPORTED, FrameRejected, decode


@pytest.mark.parametrize(
    ("message", "code"),
    [
        ({"bytes": b""}, UNSUPPORTED),
        ({"text": ""}, UNSUPPORTED),
        ({"bytes": msgpack_numpy.packb({"seq": 0, "action": [0.0] * 64})}, TOO_BIG),
        ({"text": '{"seq": 0, "action": [' + "0.0, " * 40 + "0.0]}"}, TOO_BIG),
        ({"bytes": b"\xc1"}, INVALID_PAYLOAD),
    ],
)
def test_each_broken_frame_gets_its_code(message: dict, code: int) -> None:
    with pytest.raises(FrameRejected) as rejected:
        decode(message, max_bytes=100)
    assert rejected.value.code == code


def test_a_frame_within_the_limit_decodes() -> None:
    payload, binary = decode({"bytes": msgpack_numpy.packb({"seq": 0})}, max_bytes=100)
    assert payload == {"seq": 0} and binary
