"""OpenAPI finishing touches shared by every app.

FastAPI documents 422 as its own `HTTPValidationError`; our apps answer every error with
problem+json, so the document must say so or contract tests (and generated clients) would
be lied to. Operation ids are `{tag}-{name}` so generated clients get stable method names.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi
from fastapi.routing import APIRoute

from shared.models.common import Problem

PROBLEM_REF = {"$ref": "#/components/schemas/Problem"}
_PROBLEM_CONTENT = {"application/problem+json": {"schema": PROBLEM_REF}}


def operation_id(route: APIRoute) -> str:
    tag = route.tags[0] if route.tags else "default"
    return f"{tag}-{route.name}".replace("_", "-")


def _problem_responses(codes: dict[str, str]) -> dict[str, Any]:
    return {
        code: {"description": desc, "content": _PROBLEM_CONTENT} for code, desc in codes.items()
    }


def finish_openapi(schema: dict[str, Any]) -> dict[str, Any]:
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    for name in ("HTTPValidationError", "ValidationError"):
        components.pop(name, None)
    components["Problem"] = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    defs = components["Problem"].pop("$defs", {})
    components.update(defs)
    for path_item in schema.get("paths", {}).values():
        for method, operation in path_item.items():
            if method not in {"get", "put", "post", "delete", "patch"}:
                continue
            responses = operation.setdefault("responses", {})
            has_input = bool(operation.get("parameters") or operation.get("requestBody"))
            if has_input or "422" in responses:
                responses["422"] = _problem_responses({"422": "Invalid input (field named)"})["422"]
            responses.update(
                {
                    k: v
                    for k, v in _problem_responses({"default": "Error (problem+json)"}).items()
                    if k not in responses
                }
            )
    return schema


def install_openapi(app: FastAPI, *, servers: list[dict[str, str]] | None = None) -> None:
    def build() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                description=app.description,
                routes=app.routes,
                servers=servers,
            )
            app.openapi_schema = finish_openapi(schema)
        return app.openapi_schema

    app.openapi = build  # type: ignore[method-assign]
