"""Request ids: accepted from the caller when well-formed, otherwise minted, and carried in a
context variable so log lines, problem documents and downstream calls all name the same id."""

from __future__ import annotations

import re
import uuid
from contextvars import ContextVar

REQUEST_ID_HEADER = "x-request-id"
_SAFE_ID = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")

request_id_var: ContextVar[str | None] = ContextVar("request_id", default=None)


def new_request_id() -> str:
    return uuid.uuid4().hex


def accept_request_id(candidate: str | None) -> str:
    """Keep a caller's id only if it is short and header-safe; a hostile id would otherwise be
    echoed into logs and response headers."""
    if candidate and _SAFE_ID.match(candidate):
        return candidate
    return new_request_id()


def current_request_id() -> str | None:
    return request_id_var.get()
