"""Run one platform app under uvicorn with JSON logging: the command of every process,
shared by the launcher and docker-compose (`python -m shared.serve module:factory ...`)."""

from __future__ import annotations

import argparse
import os

import uvicorn

from shared.structured_logging import configure_logging

# How long an idle keep-alive connection stays open on the server. uvicorn's default (5 s)
# equals httpx's client-side idle expiry (5 s), so a pooled connection could be closed by the
# server just as a client sent a request on it, and the client saw "Server disconnected
# without sending a response" (a gateway readiness probe answered 503 that way). The server
# must outlive every client's idle expiry: the clients then always close first.
KEEP_ALIVE_S = 75


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("app", help="module:factory returning an ASGI app")
    parser.add_argument("--name", required=True, help="service name used in logs")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, required=True)
    args = parser.parse_args(argv)
    level = os.environ.get("HRI_LOG_LEVEL", "info")
    configure_logging(args.name, level)
    uvicorn.run(
        args.app,
        factory=True,
        host=args.host,
        port=args.port,
        log_config=None,
        access_log=False,
        log_level=level,
        lifespan="on",
        timeout_graceful_shutdown=5,
        timeout_keep_alive=KEEP_ALIVE_S,
    )


if __name__ == "__main__":
    main()
