"""Tooling around the platform: the launcher (`python -m tools.launcher`), the demo it runs
and the OpenAPI export (`python -m tools.openapi_export`). Tools may import every part."""
