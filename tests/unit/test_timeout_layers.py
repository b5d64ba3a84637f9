"""Timeouts in layers, inner shorter than outer, so the layer that is slow is the one that
says so: one LLM call < a CLARA decision (several calls) < the gateway's upstream read."""

import httpx

from shared.serve import KEEP_ALIVE_S
from shared.settings.clara import ClaraSettings
from shared.settings.gateway import GatewaySettings


def test_the_default_timeouts_nest() -> None:
    clara, gateway = ClaraSettings(), GatewaySettings()
    assert clara.llm_timeout_s < clara.decision_timeout_s < gateway.upstream_timeout_s


def test_a_server_keeps_an_idle_connection_longer_than_any_client_pools_it() -> None:
    # The other way round, a server could close a pooled connection just as a client sent a
    # request on it, and the client would see a disconnect without an answer.
    gateway_pool = httpx.Limits(max_connections=10, max_keepalive_connections=10)
    assert httpx.Limits().keepalive_expiry is not None
    assert gateway_pool.keepalive_expiry is not None
    assert KEEP_ALIVE_S > max(httpx.Limits().keepalive_expiry, gateway_pool.keepalive_expiry)
