"""An unreachable or failing LLM is a 503 naming it, never a 500."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import httpx

from shared.clients.base import ServiceError
from shared.disconnect import ClientGone
from shared.problem import ProblemError


@asynccontextmanager
async def llm_guard() -> AsyncIterator[None]:
    try:
        yield
    except ClientGone:
        raise ProblemError(499, "the client closed the request; work stopped") from None
    except httpx.HTTPError as exc:
        raise ProblemError(
            503,
            f"the LLM server is unreachable ({type(exc).__name__}); check LLM_BASE_URL",
            headers={"Retry-After": "5"},
        ) from None
    except ServiceError as exc:
        status = 503 if exc.status >= 500 or exc.status == 429 else 502
        raise ProblemError(
            status, f"the LLM server refused the request: {exc}", headers={"Retry-After": "5"}
        ) from None
