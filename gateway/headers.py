"""Which headers cross the gateway. Hop-by-hop headers (RFC 9110 7.6.1) belong to one
connection; the caller's API key never reaches a service."""

from __future__ import annotations

from collections.abc import Iterable

HOP_BY_HOP = frozenset(
    {
        b"connection",
        b"keep-alive",
        b"proxy-authenticate",
        b"proxy-authorization",
        b"te",
        b"trailer",
        b"transfer-encoding",
        b"upgrade",
        b"host",
        b"content-length",
    }
)
# The gateway writes its own x-request-id and x-forwarded-*; a client's copies never pass.
NOT_FORWARDED = HOP_BY_HOP | {
    b"authorization",
    b"x-request-id",
    b"x-forwarded-prefix",
    b"x-forwarded-for",
}
WS_HANDSHAKE = frozenset(
    {
        b"sec-websocket-key",
        b"sec-websocket-version",
        b"sec-websocket-extensions",
        b"sec-websocket-protocol",
        b"sec-websocket-accept",
    }
)


def upstream_request_headers(
    raw: Iterable[tuple[bytes, bytes]], request_id: str, client_host: str | None, prefix: str
) -> list[tuple[bytes, bytes]]:
    headers = [(k, v) for k, v in raw if k.lower() not in NOT_FORWARDED]
    headers.append((b"x-request-id", request_id.encode()))
    headers.append((b"x-forwarded-prefix", prefix.encode()))
    if client_host:
        headers.append((b"x-forwarded-for", client_host.encode()))
    return headers


# The gateway's own server writes these on every response; the service's copies would make
# two of each.
SERVER_OWN = frozenset({b"date", b"server"})


def downstream_response_headers(raw: Iterable[tuple[bytes, bytes]]) -> list[tuple[bytes, bytes]]:
    return [(k, v) for k, v in raw if k.lower() not in HOP_BY_HOP | SERVER_OWN]
