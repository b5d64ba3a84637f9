"""Reverse proxy for REST: `/v1/<service>/<path>` -> `<upstream>/<path>` over a pooled
httpx client. Small bodies are buffered (cheaper than a streaming response), bodies without
a known small length (server-sent events, downloads) are streamed through as they come.

Failures are answered as problem+json: an unknown service 404 (with the known ones), a dead
upstream 503 with Retry-After (fast: loopback refuses at once, the connect timeout bounds
the rest), an upstream too slow 504.
"""

from __future__ import annotations

import logging
import time

import httpx
from starlette.background import BackgroundTask
from starlette.requests import Request
from starlette.responses import Response, StreamingResponse

from gateway.headers import downstream_response_headers, upstream_request_headers
from gateway.upstream_path import BadTarget, upstream_path, upstream_query
from shared.disconnect import ClientGone, unless_disconnected
from shared.metrics import ServiceMetrics
from shared.problem import problem_response
from shared.request_context import current_request_id, new_request_id

log = logging.getLogger(__name__)
BUFFER_LIMIT = 1024 * 1024


class HttpProxy:
    def __init__(
        self,
        transport: httpx.AsyncBaseTransport,
        timeout: httpx.Timeout,
        upstreams: dict[str, str],
        metrics: ServiceMetrics,
        retry_after_s: int,
    ) -> None:
        # The transport, not an AsyncClient: the client's per-request machinery (auth flows,
        # redirects, cookies, hooks) costs ~0.25 ms that a proxy does not need.
        self.transport = transport
        self.timeout_extension = timeout.as_dict()
        self.upstreams = upstreams
        self.retry_after = str(retry_after_s)
        self.requests = metrics.counter(
            "gateway_upstream_requests_total",
            "Requests forwarded, by service and outcome",
            ["service", "status"],
        )
        self.latency = metrics.histogram(
            "gateway_upstream_duration_seconds", "Upstream time to response headers", ["service"]
        )

    def unknown_service(self, service: str, path: str) -> Response:
        known = ", ".join(sorted(self.upstreams))
        return problem_response(
            404, f"unknown service {service!r}; known services: {known}", instance=path
        )

    async def forward(self, request: Request, service: str) -> Response:
        try:
            path = upstream_path(request.scope, service)
            url = httpx.URL(self.upstreams[service] + path, query=upstream_query(request.scope))
        except (BadTarget, httpx.InvalidURL) as exc:
            return problem_response(400, f"bad request target: {exc}", instance=request.url.path)
        headers = upstream_request_headers(
            request.scope["headers"],
            current_request_id() or new_request_id(),
            request.client.host if request.client else None,
            f"/v1/{service}",
        )
        body = await request.body()
        started = time.perf_counter()
        try:
            # A caller that hangs up abandons the upstream request too (its connection is
            # closed, so e.g. an LLM generation stops instead of delaying others).
            upstream_request = httpx.Request(
                request.method,
                url,
                headers=headers,
                content=body,
                extensions={"timeout": self.timeout_extension},
            )
            upstream = await unless_disconnected(
                request, self.transport.handle_async_request(upstream_request)
            )
        except ClientGone:
            self.requests.labels(service, "499").inc()
            return Response(status_code=499)
        except (httpx.ConnectError, httpx.ConnectTimeout, httpx.PoolTimeout) as exc:
            self.requests.labels(service, "503").inc()
            log.warning("upstream unreachable", extra={"service": service, "error": repr(exc)})
            return problem_response(
                503,
                f"service {service!r} is unavailable",
                headers={"Retry-After": self.retry_after},
                instance=request.url.path,
            )
        except httpx.TimeoutException:
            self.requests.labels(service, "504").inc()
            return problem_response(
                504,
                f"service {service!r} did not answer in time",
                headers={"Retry-After": self.retry_after},
                instance=request.url.path,
            )
        except httpx.HTTPError as exc:
            self.requests.labels(service, "502").inc()
            log.warning("upstream failed", extra={"service": service, "error": repr(exc)})
            return problem_response(
                502, f"service {service!r} failed to answer", instance=request.url.path
            )
        self.latency.labels(service).observe(time.perf_counter() - started)
        self.requests.labels(service, str(upstream.status_code)).inc()
        response_headers = downstream_response_headers(upstream.headers.raw)
        length = upstream.headers.get("content-length")
        if length is not None and length.isdigit() and int(length) <= BUFFER_LIMIT:
            try:
                # Raw bytes: the body keeps its content-encoding, exactly as the service sent it.
                content = b"".join([chunk async for chunk in upstream.aiter_raw()])
            except httpx.HTTPError:
                return problem_response(
                    502, f"service {service!r} broke off its answer", instance=request.url.path
                )
            finally:
                await upstream.aclose()
            response = Response(content, status_code=upstream.status_code)
        else:
            response = StreamingResponse(
                upstream.aiter_raw(),
                status_code=upstream.status_code,
                background=BackgroundTask(upstream.aclose),
            )
        response.raw_headers = [h for h in response_headers if h[0].lower() != b"x-request-id"]
        if length is not None and not isinstance(response, StreamingResponse):
            response.raw_headers.append((b"content-length", str(len(response.body)).encode()))
        return response
