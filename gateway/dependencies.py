"""What the gateway's routes use, set up once in the app's lifespan: the settings, the Redis
store, access control, the two proxies, the aggregated OpenAPI document and the typed
clients of the services the interaction chain calls. Read through these, never through
`app.state` in a route."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request
from starlette.requests import HTTPConnection

from gateway.access import AccessControl
from gateway.http_proxy import HttpProxy
from gateway.openapi_source import AggregatedOpenAPI
from gateway.ws_proxy import WebSocketProxy
from shared.clients.clara import ClaraClient
from shared.clients.controller import ControllerClient
from shared.clients.planner import PlannerClient
from shared.clients.sim import SimClient
from shared.redis_store import RedisStore
from shared.settings.gateway import GatewaySettings


@dataclass(frozen=True)
class ServiceClients:
    """The services the verbal chain (`POST /v1/interactions`) calls, typed; None where the
    gateway has no upstream of that name."""

    sim: SimClient | None
    clara: ClaraClient | None
    planner: PlannerClient | None
    controller: ControllerClient | None


@dataclass(frozen=True)
class GatewayParts:
    settings: GatewaySettings
    store: RedisStore
    access: AccessControl
    http_proxy: HttpProxy
    ws_proxy: WebSocketProxy
    openapi: AggregatedOpenAPI
    services: ServiceClients


def parts_of(connection: HTTPConnection) -> GatewayParts:
    """The gateway's parts, for a request or a WebSocket."""
    parts: GatewayParts = connection.app.state.parts
    return parts


def get_parts(request: Request) -> GatewayParts:
    return parts_of(request)


def get_store(request: Request) -> RedisStore:
    return parts_of(request).store


def get_access(request: Request) -> AccessControl:
    return parts_of(request).access


def get_services(request: Request) -> ServiceClients:
    return parts_of(request).services


PartsDep = Annotated[GatewayParts, Depends(get_parts)]
StoreDep = Annotated[RedisStore, Depends(get_store)]
AccessDep = Annotated[AccessControl, Depends(get_access)]
ServicesDep = Annotated[ServiceClients, Depends(get_services)]
