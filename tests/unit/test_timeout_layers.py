"""Timeouts in layers, inner shorter than outer, so the layer that is slow is the one that
says so: one LLM call < a CLARA decision (several calls) < the gateway's upstream read."""

from shared.settings.clara import ClaraSettings
from shared.settings.gateway import GatewaySettings


def test_the_default_timeouts_nest() -> None:
    clara, gateway = ClaraSettings(), GatewaySettings()
    assert clara.llm_timeout_s < clara.decision_timeout_s < gateway.upstream_timeout_s
