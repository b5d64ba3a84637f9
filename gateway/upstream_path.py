"""The upstream path of a proxied request, taken from the raw request target so that
percent-encoding reaches the service exactly as the client sent it (a decoded path could
not even be put back into a URL when it holds control or non-ASCII characters)."""

from __future__ import annotations

from starlette.types import Scope


class BadTarget(ValueError):
    pass


def upstream_path(scope: Scope, service: str) -> str:
    raw: bytes = scope.get("raw_path") or scope["path"].encode("utf-8")
    prefix = f"/v1/{service}".encode()
    rest = raw[len(prefix) :] if raw.startswith(prefix) else b""
    try:
        text = rest.decode("ascii")
    except UnicodeDecodeError:
        raise BadTarget("the request path must be ASCII (percent-encode other bytes)") from None
    if any(ord(c) < 0x21 or c == "\x7f" for c in text):
        raise BadTarget("the request path contains control characters or spaces")
    return text if text.startswith("/") else "/" + text
