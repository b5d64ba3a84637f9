"""Domain errors: what an engine raises when it refuses, with no HTTP in it.

Engines (the HTTP-free cores of the services and of the simulator) raise these; one handler
per app (`shared.problem.install_problem_handlers`) maps each kind to its problem+json
status, so HTTP status codes live at the edge only (Starlette's way). A subclass names the
refusal (`UnknownRobot(NotFound)`); `field` names the input at fault, in the request's
terms (`body.task`), and `retry_after` says when trying again may succeed.
"""

from __future__ import annotations


class DomainError(Exception):
    """Base of every refusal an engine can raise."""

    def __init__(
        self, message: str, *, field: str | None = None, retry_after: float | None = None
    ) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.retry_after = retry_after


class NotFound(DomainError):
    """The thing asked for does not exist (or no longer does)."""


class Conflict(DomainError):
    """The request contradicts what exists (a name taken, a built-in that cannot change)."""


class InvalidInput(DomainError):
    """The input is well-formed but cannot be used (an unknown name, too long a context)."""


class LimitReached(DomainError):
    """A capacity limit is reached; `retry_after` says when one may free up."""


class Unavailable(DomainError):
    """Something this engine depends on cannot serve now."""
