"""Admission of a request or WebSocket to an upstream: API key, then the per-key rate limit
kept in Redis (so every gateway replica enforces the same budget)."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from gateway.auth import ApiKeyAuth, bearer_token
from shared.redis_store import RedisStore
from shared.settings.gateway import GatewaySettings

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Refusal:
    status: int
    detail: str
    headers: dict[str, str] = field(default_factory=dict)


class AccessControl:
    def __init__(self, settings: GatewaySettings, store: RedisStore) -> None:
        self.auth = ApiKeyAuth(settings.accepted_keys())
        self.store = store
        self.rate_per_s = settings.rate_limit_per_s
        self.burst = settings.rate_limit_burst

    async def admit(
        self, authorization: str | None, query_token: str | None = None
    ) -> tuple[str | None, Refusal | None]:
        key_id = self.auth.verify(bearer_token(authorization) or query_token)
        if key_id is None:
            return None, Refusal(
                401,
                "missing or invalid API key; send `Authorization: Bearer <key>`",
                {"WWW-Authenticate": 'Bearer realm="hri"'},
            )
        try:
            decision = await self.store.rate_limit(
                self.store.key("ratelimit", key_id), rate_per_s=self.rate_per_s, burst=self.burst
            )
        except Exception as exc:
            # Fail open: a Redis outage must not take every app down with it; /readyz reports
            # the outage and the log says requests went unmetered.
            log.warning(
                "rate limiter unavailable; request not metered",
                extra={"error": f"{type(exc).__name__}: {exc}"},
            )
            return key_id, None
        if not decision.allowed:
            retry = max(1, math.ceil(decision.retry_after_s))
            return key_id, Refusal(
                429,
                f"rate limit of {self.rate_per_s:g} requests/s "
                f"(burst {self.burst}) exceeded for this key",
                {"Retry-After": str(retry)},
            )
        return key_id, None
