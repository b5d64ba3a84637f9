"""The platform's one wire contract and the pieces every service shares.

Services and the gateway import from here and never from each other: pydantic models for
every REST body and WebSocket frame (`shared.models`), typed clients (`shared.clients`),
settings, the Redis store, the msgpack-numpy codec, logging, metrics, the problem+json
error model, the constants that cross services, and the service template
(`shared.service_app`). It imports nothing above it (tests/unit/test_import_rules.py).
"""

__version__ = "0.1.0"
