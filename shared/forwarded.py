"""The path prefix the gateway serves a service under, so that a path in an answer works
for whoever asked: `/v1/sim/sessions/{id}/stream` through the gateway, `/sessions/{id}/stream`
when the simulator is called directly. The gateway writes `X-Forwarded-Prefix` (and drops
any the client sent); a value not of its form is ignored."""

from __future__ import annotations

import re
from typing import Annotated

from fastapi import Depends, Request

FORWARDED_PREFIX_HEADER = "x-forwarded-prefix"
_PREFIX = re.compile(r"^/v1/[a-z][a-z0-9_-]{0,39}$")


def forwarded_prefix(request: Request) -> str:
    prefix = request.headers.get(FORWARDED_PREFIX_HEADER, "")
    return prefix if _PREFIX.match(prefix) else ""


ForwardedPrefixDep = Annotated[str, Depends(forwarded_prefix)]
