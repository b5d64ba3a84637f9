"""The gateway's routers: meta (OpenAPI, docs), interactions, and the proxy routes."""
