"""An unreachable, slow or failing LLM is a 503 naming it, never a 500."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from shared.clients.base import ServiceError, ServiceUnreachable
from shared.disconnect import ClientGone
from shared.problem import ProblemError


@asynccontextmanager
async def llm_guard(decision_timeout_s: float | None = None) -> AsyncIterator[None]:
    """Map the LLM's failures to problems; with `decision_timeout_s`, bound the whole
    decision (wrap the awaited call in `asyncio.wait_for` with it)."""
    try:
        yield
    except TimeoutError:
        raise ProblemError(
            503,
            f"the LLM server is too slow: no decision within {decision_timeout_s:g} s "
            "(CLARA_DECISION_TIMEOUT_S)",
            headers={"Retry-After": "5"},
        ) from None
    except ClientGone:
        raise ProblemError(499, "the client closed the request; work stopped") from None
    except ServiceUnreachable as exc:
        # A timeout is a slow server, not a missing one: say which, so the fix is clear.
        slow = f"{exc.state} (CLARA_LLM_TIMEOUT_S)" if exc.timed_out else exc.state
        raise ProblemError(
            503,
            f"the LLM server is {slow} ({exc.cause}); check LLM_BASE_URL",
            headers={"Retry-After": "5"},
        ) from None
    except ServiceError as exc:
        status = 503 if exc.status >= 500 or exc.status == 429 else 502
        raise ProblemError(
            status, f"the LLM server refused the request: {exc}", headers={"Retry-After": "5"}
        ) from None
