"""The upstream path and query of a proxied request, taken from the raw request target so
that percent-encoding reaches the service exactly as the client sent it (a decoded path
could not even be put back into a URL when it holds control or non-ASCII characters).
The gateway's own credential, `access_token`, never leaves it: a service never sees a key."""

from __future__ import annotations

from urllib.parse import unquote_plus

from starlette.types import Scope

CREDENTIAL_PARAMS = frozenset({"access_token"})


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


def upstream_query(scope: Scope) -> bytes:
    """The raw query string without the gateway's credential parameters, every other
    parameter byte for byte as sent."""
    raw: bytes = scope.get("query_string", b"")
    if not raw:
        return raw
    kept = [
        part
        for part in raw.split(b"&")
        if unquote_plus(part.split(b"=", 1)[0].decode("latin-1")) not in CREDENTIAL_PARAMS
    ]
    return b"&".join(kept)
