"""API keys: `Authorization: Bearer <key>`, compared in constant time against every
configured key (no early exit, so timing says neither which key nor how much matched)."""

from __future__ import annotations

import hashlib
import hmac


class ApiKeyAuth:
    def __init__(self, keys: list[str]) -> None:
        if not keys:
            raise ValueError("at least one API key is required")
        self._digests = [hashlib.sha256(k.encode()).digest() for k in keys]

    def verify(self, presented: str | None) -> str | None:
        """Return a stable, non-secret id of the key (for rate limits and logs), or None."""
        if not presented:
            return None
        digest = hashlib.sha256(presented.encode()).digest()
        matched = False
        for known in self._digests:
            matched |= hmac.compare_digest(digest, known)
        return digest.hex()[:16] if matched else None


def bearer_token(authorization: str | None) -> str | None:
    if not authorization:
        return None
    scheme, _, token = authorization.partition(" ")
    # `Api-Key <key>` is what openpi-client sends to a policy server
    if scheme.lower() not in ("bearer", "api-key") or not token.strip():
        return None
    return token.strip()
