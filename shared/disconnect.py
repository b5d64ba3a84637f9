"""Stop work for a caller that has gone. Starlette lets a handler run on after its client
disconnects; for work that holds a shared resource (an LLM, the proxied upstream) that
would queue live requests behind dead ones. `unless_disconnected` races the work against
the disconnect and cancels it (closing its outgoing HTTP connections) if the client wins."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable
from typing import TypeVar

from starlette.requests import Request

T = TypeVar("T")


class ClientGone(Exception):
    """The client disconnected before the work finished; the work was cancelled."""


async def wait_for_disconnect(request: Request) -> None:
    # The body has been read, so the next ASGI message can only be the disconnect.
    while (await request.receive())["type"] != "http.disconnect":
        pass


GRACE_S = 0.05  # work that finishes this fast is never watched: the watch costs ~0.4 ms


async def unless_disconnected(request: Request, work: Awaitable[T]) -> T:
    task = asyncio.ensure_future(work)
    done, _ = await asyncio.wait({task}, timeout=GRACE_S)
    if done:
        return task.result()
    gone = asyncio.create_task(wait_for_disconnect(request))
    watched: set[asyncio.Future[object]] = {task, gone}  # type: ignore[arg-type]
    try:
        await asyncio.wait(watched, return_when=asyncio.FIRST_COMPLETED)
    finally:
        gone.cancel()
    if not task.done():
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await task
        raise ClientGone
    return task.result()
