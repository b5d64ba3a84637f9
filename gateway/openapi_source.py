"""Serves the aggregated OpenAPI document, fetched from the running services and cached.

A service that is down is listed under `x-unavailable-services` (with its last known
document kept if there was one), so the gateway's document never blocks on one service.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

import httpx

from gateway.openapi_aggregate import merge_openapi


class AggregatedOpenAPI:
    def __init__(
        self,
        client: httpx.AsyncClient,
        upstreams: dict[str, str],
        own: dict[str, Any],
        cache_s: float,
    ) -> None:
        self.client = client
        self.upstreams = upstreams
        self.own = own
        self.cache_s = cache_s
        self._known: dict[str, dict[str, Any]] = {}
        self._doc: dict[str, Any] | None = None
        self._built_at = 0.0
        self._lock = asyncio.Lock()

    async def _fetch(self, name: str, base: str) -> dict[str, Any] | None:
        try:
            response = await self.client.get(f"{base}/openapi.json", timeout=3.0)
            response.raise_for_status()
            doc: dict[str, Any] = response.json()
            return doc
        except (httpx.HTTPError, ValueError):
            return None

    async def document(self) -> dict[str, Any]:
        async with self._lock:
            fresh = time.monotonic() - self._built_at < self.cache_s
            if self._doc is not None and fresh and "x-unavailable-services" not in self._doc:
                return self._doc
            names = sorted(self.upstreams)
            docs = await asyncio.gather(*(self._fetch(n, self.upstreams[n]) for n in names))
            unavailable = []
            for name, doc in zip(names, docs, strict=True):
                if doc is None:
                    unavailable.append(name)
                else:
                    self._known[name] = doc
            self._doc = merge_openapi(self.own, self._known, unavailable)
            self._built_at = time.monotonic()
            return self._doc
