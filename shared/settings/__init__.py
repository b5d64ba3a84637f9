"""Typed settings, one class per process, validated at start-up.

Every class reads environment variables with its own prefix (`HRI_GATEWAY_`, `LLM_SERVER_`);
the platform-wide connections keep their conventional unprefixed names (`REDIS_URL`,
`LLM_BASE_URL`) so any deployment tool can set them.
"""

from shared.settings.base import ServiceSettings
from shared.settings.gateway import DEV_API_KEY, GatewaySettings
from shared.settings.llm import LLMServerSettings
from shared.settings.sim import SimSettings

__all__ = [
    "DEV_API_KEY",
    "GatewaySettings",
    "LLMServerSettings",
    "ServiceSettings",
    "SimSettings",
]
