"""The gateway: one front door to every service (routing, auth, rate limits, WebSocket
proxying, the aggregated OpenAPI document)."""
