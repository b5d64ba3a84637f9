"""One error model for every service: RFC 9457 `application/problem+json`.

Validation errors name the field at fault (`body.n`, `query.limit`) so a client can point at
the input it must fix; unexpected errors never leak a traceback, only the request id to quote.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from shared.domain_errors import (
    Conflict,
    DomainError,
    InvalidInput,
    LimitReached,
    NotFound,
    Unavailable,
)
from shared.models.common import FieldError, Problem
from shared.redis_store import STORE_ERRORS, STORE_RETRY_AFTER_S
from shared.request_context import current_request_id

PROBLEM_MEDIA_TYPE = "application/problem+json"
log = logging.getLogger("shared.problem")

_TITLES = {
    400: "Bad Request",
    401: "Unauthorized",
    403: "Forbidden",
    404: "Not Found",
    405: "Method Not Allowed",
    409: "Conflict",
    413: "Content Too Large",
    415: "Unsupported Media Type",
    422: "Unprocessable Content",
    429: "Too Many Requests",
    500: "Internal Server Error",
    502: "Bad Gateway",
    503: "Service Unavailable",
    504: "Gateway Timeout",
}


class ProblemError(Exception):
    """Raise anywhere in a request to answer with a problem document."""

    def __init__(
        self,
        status: int,
        detail: str,
        *,
        title: str | None = None,
        errors: Sequence[FieldError] = (),
        headers: Mapping[str, str] | None = None,
        type_: str = "about:blank",
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.title = title or _TITLES.get(status, "Error")
        self.errors = list(errors)
        self.headers = dict(headers or {})
        self.type = type_

    @classmethod
    def invalid_field(cls, field: str, message: str, status: int = 422) -> ProblemError:
        """A semantic check that pydantic could not express (e.g. a limit from settings)."""
        return cls(status, f"{field}: {message}", errors=[FieldError(field=field, message=message)])


def problem_response(
    status: int,
    detail: str,
    *,
    title: str | None = None,
    errors: Sequence[FieldError] = (),
    headers: Mapping[str, str] | None = None,
    instance: str | None = None,
    type_: str = "about:blank",
    request_id: str | None = None,
) -> JSONResponse:
    body = Problem(
        type=type_,
        title=title or _TITLES.get(status, "Error"),
        status=status,
        detail=detail,
        instance=instance,
        request_id=request_id or current_request_id(),
        errors=list(errors) or None,
    )
    return JSONResponse(
        body.model_dump(exclude_none=True),
        status_code=status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=dict(headers or {}),
    )


_TYPE_TAG = re.compile(r"[\[\-]|^(str|int|float|bool|list|dict)$")


def field_path(loc: Sequence[Any]) -> str:
    """`body.prompt`, not `body.prompt.list[constrained-str]`: pydantic names the union
    member it tried in the location; a client wants the field."""
    return ".".join(str(p) for p in loc if not (isinstance(p, str) and _TYPE_TAG.search(p)))


def validation_field_errors(errors: Sequence[Mapping[str, Any]]) -> list[FieldError]:
    seen: set[tuple[str, str]] = set()
    unique = []
    for e in errors:
        key = (field_path(e.get("loc", ())), str(e.get("msg", "")))
        if key not in seen:
            seen.add(key)
            unique.append(e)
    return [
        FieldError(
            field=field_path(e.get("loc", ())),
            message=str(e.get("msg", "")),
            type=str(e.get("type", "")) or None,
        )
        for e in unique
    ]


async def _on_problem(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ProblemError)
    return problem_response(
        exc.status,
        exc.detail,
        title=exc.title,
        errors=exc.errors,
        headers=exc.headers,
        instance=request.url.path,
        type_=exc.type,
    )


# Each kind of domain error and its status; a subclass takes its nearest base's.
DOMAIN_STATUS: dict[type[DomainError], int] = {
    NotFound: 404,
    Conflict: 409,
    InvalidInput: 422,
    LimitReached: 429,
    Unavailable: 503,
}


def domain_status(exc: DomainError) -> int:
    for kind in type(exc).__mro__:
        if kind in DOMAIN_STATUS:
            return DOMAIN_STATUS[kind]
    return 500


def problem_from_domain(exc: DomainError) -> ProblemError:
    """The problem document of a domain error: its status, its message, the field at fault."""
    errors = [FieldError(field=exc.field, message=exc.message)] if exc.field else []
    detail = f"{exc.field}: {exc.message}" if exc.field else exc.message
    headers = {}
    if exc.retry_after is not None:
        headers["Retry-After"] = str(max(1, round(exc.retry_after)))
    return ProblemError(domain_status(exc), detail, errors=errors, headers=headers)


def as_problem(exc: ProblemError | DomainError) -> ProblemError:
    return exc if isinstance(exc, ProblemError) else problem_from_domain(exc)


async def _on_domain(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, DomainError)
    return await _on_problem(request, problem_from_domain(exc))


async def _on_store_down(request: Request, exc: Exception) -> JSONResponse:
    log.warning("store unavailable", extra={"error": f"{type(exc).__name__}: {exc}"})
    return problem_response(
        503,
        f"the store (Redis) is unavailable ({type(exc).__name__}); retry shortly",
        headers={"Retry-After": str(STORE_RETRY_AFTER_S)},
        instance=request.url.path,
    )


async def _on_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = validation_field_errors(exc.errors())
    fields = ", ".join(e.field for e in errors) or "request"
    return problem_response(
        422, f"invalid input at {fields}", errors=errors, instance=request.url.path
    )


_HTTP_METHODS = frozenset({"get", "put", "post", "delete", "options", "head", "patch", "trace"})


def _template_pattern(template: str) -> re.Pattern[str]:
    parts = re.split(r"(\{[^}]+\})", template)
    return re.compile(
        "^"
        + "".join(
            (".+" if p.endswith(":path}") else "[^/]+") if p.startswith("{") else re.escape(p)
            for p in parts
        )
        + "$"
    )


def allowed_methods(request: Request) -> list[str]:
    """Every method the app's document lists for this path. Starlette's 405 names only the
    first route whose path matched, and one path often has a route per method."""
    try:
        paths: dict[str, Any] = request.app.openapi().get("paths", {})
    except Exception:  # an app without a document: keep Starlette's answer
        return []
    methods: set[str] = set()
    for template, operations in paths.items():
        if _template_pattern(template).match(request.url.path):
            methods |= {m.upper() for m in operations if m in _HTTP_METHODS}
    if "GET" in methods:
        methods.add("HEAD")
    return sorted(methods)


async def _on_http(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail if isinstance(exc.detail, str) else _TITLES.get(exc.status_code, "")
    headers = dict(exc.headers or {})
    if exc.status_code == 405:
        headers["Allow"] = ", ".join(allowed_methods(request)) or headers.get("Allow", "")
    return problem_response(exc.status_code, detail, headers=headers, instance=request.url.path)


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    # Runs outside the request-context middleware (Starlette's outermost error layer), so
    # the request id comes from the scope and the header is set here.
    request_id = request.scope.get("state", {}).get("request_id")
    log.exception("unhandled error", extra={"path": request.url.path, "request_id": request_id})
    return problem_response(
        500,
        "unexpected server error; quote the request id when reporting",
        instance=request.url.path,
        request_id=request_id,
        headers={"x-request-id": request_id} if request_id else None,
    )


def install_problem_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ProblemError, _on_problem)
    app.add_exception_handler(DomainError, _on_domain)
    for store_error in STORE_ERRORS:
        app.add_exception_handler(store_error, _on_store_down)
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(StarletteHTTPException, _on_http)
    app.add_exception_handler(Exception, _on_unexpected)
