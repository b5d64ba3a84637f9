"""msgpack with numpy arrays: the binary format of every WebSocket action stream.

Why msgpack and not pickle: unpickling runs code chosen by the sender, and the platform's
sockets take frames from any client. msgpack only ever yields data; it is compact, fast for
large arrays (the bytes are copied as one blob) and has implementations in every language.

The array encoding is openpi's (`openpi_client.msgpack_numpy`), so openpi clients and
servers interoperate with ours unchanged: an ndarray is the map
`{b"__ndarray__": True, b"data": <raw bytes>, b"dtype": <dtype.str>, b"shape": [..]}` and a
numpy scalar `{b"__npgeneric__": True, b"data": <item>, b"dtype": <dtype.str>}`. The decoder
also takes the same maps with string keys, which is what JavaScript encoders write.

Unlike a plain decoder this one checks what it is given: only boolean and numeric dtypes,
a bounded number of dimensions and elements, and a data length that matches the shape, so
a malformed frame raises `FrameError` instead of crashing or allocating without bound.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

ALLOWED_KINDS = frozenset("biuf")  # bool, int, uint, float: no objects, no void, no complex
MAX_DIMS = 8
MAX_ELEMENTS = 64 * 1024 * 1024


class FrameError(ValueError):
    """The bytes are not a valid msgpack-numpy frame; the message says why."""


def _pack_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray | np.generic) and obj.dtype.kind not in ALLOWED_KINDS:
        raise TypeError(f"unsupported dtype {obj.dtype}: only bool and numeric arrays")
    if isinstance(obj, np.ndarray):
        array = np.ascontiguousarray(obj)
        return {
            b"__ndarray__": True,
            b"data": array.tobytes(),
            b"dtype": array.dtype.str,
            b"shape": list(array.shape),
        }
    if isinstance(obj, np.generic):
        return {b"__npgeneric__": True, b"data": obj.item(), b"dtype": obj.dtype.str}
    raise TypeError(f"cannot serialize {type(obj).__name__}")


def _dtype(raw: Any) -> np.dtype[Any]:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    if not isinstance(raw, str) or len(raw) > 8:
        raise FrameError("array dtype must be a short numpy dtype string such as '<f4'")
    try:
        dtype = np.dtype(raw)
    except TypeError as exc:
        raise FrameError(f"unknown dtype {raw!r}") from exc
    if dtype.kind not in ALLOWED_KINDS:
        raise FrameError(f"dtype {raw!r} not allowed: only bool and numeric arrays")
    return dtype


def _with_byte_keys(obj: dict[Any, Any]) -> dict[Any, Any]:
    """The map with str keys as bytes: openpi writes bytes keys, and JavaScript encoders
    (which have no bytes keys) write the same names as strings."""
    return {k.encode() if isinstance(k, str) else k: v for k, v in obj.items()}


def _unpack_hook(obj: dict[Any, Any]) -> Any:
    if "__ndarray__" in obj or "__npgeneric__" in obj:
        obj = _with_byte_keys(obj)
    if b"__ndarray__" in obj:
        dtype = _dtype(obj.get(b"dtype"))
        shape = obj.get(b"shape")
        data = obj.get(b"data")
        if (
            not isinstance(shape, list | tuple)
            or len(shape) > MAX_DIMS
            or not all(isinstance(d, int) and d >= 0 for d in shape)
        ):
            raise FrameError(f"array shape must be up to {MAX_DIMS} non-negative ints")
        count = int(np.prod(shape, dtype=np.int64)) if shape else 1
        if count > MAX_ELEMENTS:
            raise FrameError(f"array of {count} elements exceeds {MAX_ELEMENTS}")
        if not isinstance(data, bytes) or len(data) != count * dtype.itemsize:
            raise FrameError("array data length does not match its shape and dtype")
        return np.frombuffer(data, dtype=dtype).reshape(shape)
    if b"__npgeneric__" in obj:
        dtype = _dtype(obj.get(b"dtype"))
        try:
            return dtype.type(obj.get(b"data"))
        except (TypeError, ValueError, OverflowError) as exc:
            raise FrameError(f"bad numpy scalar: {exc}") from exc
    return obj


def packb(obj: Any) -> bytes:
    return msgpack.packb(obj, default=_pack_default, use_bin_type=True)


def unpackb(data: bytes, *, max_bytes: int = 256 * 1024 * 1024) -> Any:
    if len(data) > max_bytes:
        raise FrameError(f"frame of {len(data)} bytes exceeds {max_bytes}")
    try:
        return msgpack.unpackb(data, object_hook=_unpack_hook, raw=False, strict_map_key=False)
    except FrameError:
        raise
    except (ValueError, TypeError, msgpack.UnpackException, msgpack.ExtraData) as exc:
        raise FrameError(f"not a msgpack frame: {exc}") from exc
