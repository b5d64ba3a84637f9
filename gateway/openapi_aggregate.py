"""The gateway's one OpenAPI document: its own operations plus every service's, each
service's paths under `/v1/<name>`, operation ids prefixed `<name>-`, and the gateway's own
answers (401, 429, 503, 504) documented on every proxied operation.

Schemas with the same name and the same definition are shared (most come from `shared`);
same name and a different definition are renamed `<Name>_<service>` within that service.
"""

from __future__ import annotations

import copy
from typing import Any

_METHODS = {"get", "put", "post", "delete", "patch", "head", "options"}
_PROBLEM = {"application/problem+json": {"schema": {"$ref": "#/components/schemas/Problem"}}}
GATEWAY_RESPONSES = {
    "401": "Missing or invalid API key",
    "429": "Rate limit exceeded (see Retry-After)",
    "503": "Service unavailable (see Retry-After)",
    "504": "Service did not answer in time",
}
OPEN_PATHS = frozenset({"/healthz", "/readyz", "/metrics", "/openapi.json"})


def _rewrite_refs(node: Any, renames: dict[str, str]) -> Any:
    if isinstance(node, dict):
        out = {}
        for key, value in node.items():
            if key == "$ref" and isinstance(value, str):
                name = value.rsplit("/", 1)[-1]
                out[key] = f"#/components/schemas/{renames.get(name, name)}"
            else:
                out[key] = _rewrite_refs(value, renames)
        return out
    if isinstance(node, list):
        return [_rewrite_refs(v, renames) for v in node]
    return node


def merge_openapi(
    gateway: dict[str, Any],
    services: dict[str, dict[str, Any]],
    unavailable: list[str] | None = None,
) -> dict[str, Any]:
    merged = copy.deepcopy(gateway)
    schemas: dict[str, Any] = merged.setdefault("components", {}).setdefault("schemas", {})
    merged["components"]["securitySchemes"] = {
        "bearerAuth": {
            "type": "http",
            "scheme": "bearer",
            "description": "An API key from HRI_API_KEYS.",
        }
    }
    paths: dict[str, Any] = merged.setdefault("paths", {})
    tags = {t["name"]: t for t in merged.get("tags", [])}
    for name in sorted(services):
        doc = services[name]
        theirs = doc.get("components", {}).get("schemas", {})
        renames = {k: f"{k}_{name}" for k, v in theirs.items() if k in schemas and schemas[k] != v}
        for key, value in theirs.items():
            schemas[renames.get(key, key)] = _rewrite_refs(value, renames)
        tags[name] = {"name": name, "description": doc.get("info", {}).get("description", "")}
        for path, item in sorted(doc.get("paths", {}).items()):
            new_item = _rewrite_refs(item, renames)
            for method, operation in new_item.items():
                if method not in _METHODS:
                    continue
                operation["operationId"] = f"{name}-{operation.get('operationId', method)}"
                operation["tags"] = [name]
                operation["security"] = [{"bearerAuth": []}]
                responses = operation.setdefault("responses", {})
                for code, description in GATEWAY_RESPONSES.items():
                    responses.setdefault(code, {"description": description, "content": _PROBLEM})
            paths[f"/v1/{name}{path}"] = new_item
    merged["tags"] = [tags[k] for k in sorted(tags)]
    if unavailable:
        merged["x-unavailable-services"] = sorted(unavailable)
    return merged
