"""Bodies every service answers with: health, readiness and the problem document."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

# The largest integer every encoding on the wire carries exactly: JSON numbers are doubles
# in JavaScript (exact to 2**53 - 1) and msgpack stops at 64 bits. Every integer a client
# sends is bounded by it (tests/unit/test_wire_integers.py).
MAX_WIRE_INT = 2**53 - 1


class FieldError(BaseModel):
    field: str = Field(description="Dotted path of the input at fault, e.g. `body.n`.")
    message: str = Field(description="What is wrong with it.")
    type: str | None = Field(default=None, description="Machine-readable error kind.")


class Problem(BaseModel):
    """RFC 9457 problem details, the body of every error response."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(default="about:blank", description="URI identifying the problem type.")
    title: str = Field(description="Short summary of the problem type.")
    status: int = Field(description="HTTP status code.")
    detail: str = Field(description="Explanation specific to this occurrence.")
    instance: str | None = Field(default=None, description="The request path.")
    request_id: str | None = Field(default=None, description="Id to quote when reporting.")
    errors: list[FieldError] | None = Field(
        default=None, description="Per-field validation errors, when the input was at fault."
    )


class Health(BaseModel):
    status: Literal["ok"] = Field(description="Always `ok` when the process answers.")
    service: str = Field(description="Name of the answering service.")
    version: str = Field(description="Platform version.")


class CheckResult(BaseModel):
    name: str = Field(description="What was checked (a dependency such as `redis`).")
    ok: bool = Field(description="Whether the check passed.")
    detail: str | None = Field(default=None, description="Why it failed, or a note.")
    latency_ms: float | None = Field(default=None, description="Time the check took.")


class Readiness(BaseModel):
    status: Literal["ready", "not_ready"] = Field(description="Overall readiness.")
    service: str = Field(description="Name of the answering service.")
    checks: list[CheckResult] = Field(description="One entry per dependency checked.")
