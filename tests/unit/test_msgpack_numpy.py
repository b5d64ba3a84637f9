import msgpack
import numpy as np
import pytest
from openpi_client import msgpack_numpy as openpi_codec

from shared import msgpack_numpy as codec


def _frame() -> dict[str, object]:
    return {
        "seq": 7,
        "actions": np.linspace(-1, 1, 24, dtype=np.float32).reshape(4, 6),
        "mask": np.array([True, False, True]),
        "step": np.int64(42),
        "nested": {"q": np.arange(7, dtype=np.float64)},
    }


def _assert_same(a: dict[str, object], b: dict[str, object]) -> None:
    assert b["seq"] == a["seq"]
    np.testing.assert_array_equal(b["actions"], a["actions"])
    assert b["actions"].dtype == np.float32  # type: ignore[union-attr]
    np.testing.assert_array_equal(b["mask"], a["mask"])
    assert b["step"] == 42 and isinstance(b["step"], np.int64)
    np.testing.assert_array_equal(b["nested"]["q"], a["nested"]["q"])  # type: ignore[index]


def test_round_trip() -> None:
    frame = _frame()
    _assert_same(frame, codec.unpackb(codec.packb(frame)))


def test_openpi_reads_ours_and_we_read_openpi() -> None:
    frame = _frame()
    _assert_same(frame, openpi_codec.unpackb(codec.packb(frame)))
    _assert_same(frame, codec.unpackb(openpi_codec.packb(frame)))


def test_non_contiguous_arrays_are_packed_in_logical_order() -> None:
    array = np.arange(12, dtype=np.int32).reshape(3, 4).T
    np.testing.assert_array_equal(codec.unpackb(codec.packb(array)), array)


@pytest.mark.parametrize("obj", [np.array(["a"], dtype=object), np.array([1 + 2j]), object()])
def test_refuses_to_pack_unsafe_types(obj: object) -> None:
    with pytest.raises(TypeError):
        codec.packb(obj)


def _array_map(**overrides: object) -> bytes:
    base = {b"__ndarray__": True, b"data": b"\x00" * 8, b"dtype": "<f4", b"shape": [2]}
    base.update({k.encode(): v for k, v in overrides.items()})
    return msgpack.packb(base, use_bin_type=True)


@pytest.mark.parametrize(
    ("frame", "message"),
    [
        (b"\xc1", "not a msgpack frame"),
        (_array_map(dtype="|O"), "not allowed"),
        (_array_map(dtype="nonsense"), "unknown dtype"),
        (_array_map(shape=[3]), "does not match"),
        (_array_map(shape=[-1]), "non-negative"),
        (_array_map(shape=[1] * 9), "up to 8"),
        (_array_map(shape=[2**20, 2**20]), "exceeds"),
        (_array_map(data="text"), "does not match"),
    ],
)
def test_malformed_frames_raise_frame_error(frame: bytes, message: str) -> None:
    with pytest.raises(codec.FrameError, match=message):
        codec.unpackb(frame)


def test_oversized_frame_is_refused_before_decoding() -> None:
    with pytest.raises(codec.FrameError, match="exceeds"):
        codec.unpackb(b"\x00" * 100, max_bytes=10)


def test_string_keys_as_javascript_encoders_write_them() -> None:
    import msgpack

    array = np.arange(6, dtype="<f4").reshape(2, 3)
    frame = msgpack.packb(
        {
            "seq": 1,
            "actions": {
                "__ndarray__": True,
                "data": array.tobytes(),
                "dtype": "<f4",
                "shape": [2, 3],
            },
        },
        use_bin_type=True,
    )
    decoded = codec.unpackb(frame)
    np.testing.assert_array_equal(decoded["actions"], array)
