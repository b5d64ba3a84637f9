"""The operator console's static files at `/console/` (gateway/console/, docs/console.md).

Open like `/docs`: the page holds no data and no key; everything it shows it fetches from
`/v1/...` with the key the user types in, kept in the browser's sessionStorage. Served by a
handler of its own rather than Starlette's StaticFiles so that every answer carries the
console's headers: a strict Content-Security-Policy (no inline script, nothing from another
origin), `no-cache` (a new release is seen on the next load) and no directory listing. Only
files with a known suffix inside the folder are served; anything else is a 404.
"""

from __future__ import annotations

from pathlib import Path

from starlette.requests import Request
from starlette.responses import FileResponse, RedirectResponse, Response
from starlette.routing import BaseRoute, Route

from shared.problem import problem_response

CONSOLE_DIR = Path(__file__).parent / "console"

MEDIA_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".ico": "image/x-icon",
}

# Images arrive as data: (stream frames) and blob: (renders fetched with the key); videos as
# blob:. WebSockets go to the same gateway, whose scheme the page picks (ws: or wss:).
CONTENT_SECURITY_POLICY = (
    "default-src 'self'; script-src 'self'; style-src 'self'; "
    "img-src 'self' data: blob:; media-src 'self' blob:; connect-src 'self' ws: wss:; "
    "object-src 'none'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)
CONSOLE_HEADERS = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "Cache-Control": "no-cache",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
}


def console_file(relative: str, root: Path = CONSOLE_DIR) -> Path | None:
    """The file `relative` names inside `root`, or None: outside it (`..`, an absolute or
    encoded path that resolves elsewhere, a symlink out), a folder, or an unknown suffix."""
    if "\x00" in relative or "\\" in relative:
        return None
    base = root.resolve()
    candidate = (base / relative).resolve()
    if not candidate.is_relative_to(base) or not candidate.is_file():
        return None
    if candidate.suffix not in MEDIA_TYPES:
        return None
    return candidate


async def console_redirect(request: Request) -> Response:
    # Relative asset paths in index.html need the trailing slash.
    return RedirectResponse("/console/", status_code=308, headers={"Cache-Control": "no-cache"})


async def console_asset(request: Request) -> Response:
    relative = request.path_params.get("path") or "index.html"
    path = console_file(relative)
    if path is None:
        return problem_response(
            404, f"no console file {relative!r}", instance=request.url.path, headers=CONSOLE_HEADERS
        )
    return FileResponse(path, media_type=MEDIA_TYPES[path.suffix], headers=CONSOLE_HEADERS)


def console_routes() -> list[BaseRoute]:
    """Plain routes, outside the OpenAPI document (openapi/gateway.json is unchanged)."""
    methods = ["GET", "HEAD"]
    return [
        Route("/console", console_redirect, methods=methods, include_in_schema=False),
        Route("/console/", console_asset, methods=methods, include_in_schema=False),
        Route("/console/{path:path}", console_asset, methods=methods, include_in_schema=False),
    ]
