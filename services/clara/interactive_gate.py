"""Interactive decisions before background work. Calibration jobs and classification share
one language model that serves a request at a time, so a job's calls would otherwise sit
in front of a user's command; a job waits before each example while any decision is in
flight, for at most `max_wait_s`, so steady traffic slows a job down but never stops it."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator


class InteractiveGate:
    def __init__(self, max_wait_s: float = 30.0) -> None:
        self.max_wait_s = max_wait_s
        self.active = 0
        self._idle = asyncio.Event()
        self._idle.set()

    @contextlib.asynccontextmanager
    async def interactive(self) -> AsyncIterator[None]:
        self.active += 1
        self._idle.clear()
        try:
            yield
        finally:
            self.active -= 1
            if self.active == 0:
                self._idle.set()

    async def wait_idle(self) -> bool:
        """True when no decision is in flight; False when it gave up waiting."""
        try:
            await asyncio.wait_for(self._idle.wait(), self.max_wait_s)
        except TimeoutError:
            return False
        return True
