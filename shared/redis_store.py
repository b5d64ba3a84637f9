"""The Redis store: all cross-request state of the platform (sessions, dialog state,
behaviour databases, rate limits) goes through this one class over redis.asyncio.

Keys are namespaced (`hri:<part>:<part>`) so several platforms can share one Redis, values
are JSON (never pickle: Redis is reachable by other processes), and every write that is
session-like carries a TTL so abandoned state expires by itself.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import redis.asyncio as aioredis
import redis.exceptions

# Generic cell rate algorithm, atomic in one script: the key holds the theoretical arrival
# time (TAT) in ms. A request is allowed when it would not push the TAT more than `burst`
# intervals ahead of now; otherwise the reply says how long until it would be.
_GCRA = """
local interval = tonumber(ARGV[1])
local burst = tonumber(ARGV[2])
local t = redis.call('TIME')
local now = t[1] * 1000 + t[2] / 1000
local tat = tonumber(redis.call('GET', KEYS[1]) or now)
if tat < now then tat = now end
local new_tat = tat + interval
if new_tat - now > burst * interval then
  return {0, math.ceil(new_tat - now - burst * interval)}
end
redis.call('SET', KEYS[1], tostring(new_tat), 'PX', math.ceil(new_tat - now) + 1000)
return {1, 0}
"""


# What a Redis outage raises (the server gone, refusing, or not answering in time). Every
# app answers them with a 503 and Retry-After (shared.problem), never a 500; redis-py
# reconnects by itself on the next command once the server is back.
STORE_ERRORS: tuple[type[Exception], ...] = (
    redis.exceptions.ConnectionError,
    redis.exceptions.TimeoutError,
)
STORE_RETRY_AFTER_S = 5


@dataclass(frozen=True)
class RateDecision:
    allowed: bool
    retry_after_s: float


class RedisStore:
    def __init__(self, url: str, *, namespace: str = "hri") -> None:
        self.url = url
        self.namespace = namespace
        self.redis = aioredis.from_url(
            url,
            decode_responses=False,
            socket_connect_timeout=2,
            socket_timeout=5,
            health_check_interval=30,
        )
        self._gcra = self.redis.register_script(_GCRA)

    def key(self, *parts: str) -> str:
        return ":".join((self.namespace, *parts))

    async def ping(self) -> bool:
        return bool(await self.redis.ping())

    async def get_json(self, key: str) -> Any | None:
        raw = await self.redis.get(key)
        return None if raw is None else json.loads(raw)

    async def set_json(self, key: str, value: Any, *, ttl_s: float | None = None) -> None:
        px = None if ttl_s is None else max(1, math.ceil(ttl_s * 1000))
        await self.redis.set(key, json.dumps(value, separators=(",", ":")), px=px)

    async def delete(self, *keys: str) -> int:
        return int(await self.redis.delete(*keys)) if keys else 0

    async def rate_limit(self, key: str, *, rate_per_s: float, burst: int) -> RateDecision:
        allowed, wait_ms = await self._gcra(keys=[key], args=[1000.0 / rate_per_s, burst])
        return RateDecision(bool(allowed), float(wait_ms) / 1000.0)

    async def close(self) -> None:
        await self.redis.aclose()
