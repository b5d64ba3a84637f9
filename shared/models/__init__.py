"""Pydantic v2 models for every REST body and WebSocket frame on the platform.

One module per service contract (`llm.py`, ...) plus `common.py` for what all share. Every
field carries a description: the OpenAPI documents in `openapi/` are written from these.
"""
