"""The platform's one wire contract and the pieces every service shares.

Services and the gateway import from here and never from each other: pydantic models for
every REST body and WebSocket frame (`shared.models`), typed clients (`shared.clients`),
settings, the Redis store, the msgpack-numpy codec, logging, metrics and the problem+json
error model, plus the service template (`shared.service_app`) and the launcher.
"""

__version__ = "0.1.0"
