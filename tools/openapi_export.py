"""Write (or `--check`) the committed OpenAPI documents in `openapi/`: one per service, built
from its app factory, and `gateway.json`, the aggregated document the running gateway serves
at `/openapi.json`. Building an app loads no model (that happens in its lifespan)."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Any

from gateway.openapi_aggregate import merge_openapi
from shared.registry import GATEWAY, SERVICES, ServiceSpec

OPENAPI_DIR = Path(__file__).resolve().parents[1] / "openapi"


def app_document(spec: ServiceSpec) -> dict[str, Any]:
    module, factory = spec.app.split(":")
    app = getattr(importlib.import_module(module), factory)()
    doc: dict[str, Any] = app.openapi()
    return doc


def all_documents() -> dict[str, dict[str, Any]]:
    services = {name: app_document(spec) for name, spec in SERVICES.items()}
    docs = dict(services)
    docs["gateway"] = merge_openapi(app_document(GATEWAY), services)
    return docs


def render(doc: dict[str, Any]) -> str:
    return json.dumps(doc, indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="fail if a document drifted")
    args = parser.parse_args(argv)
    drifted = []
    OPENAPI_DIR.mkdir(exist_ok=True)
    for name, doc in all_documents().items():
        path = OPENAPI_DIR / f"{name}.json"
        text = render(doc)
        if args.check:
            if not path.exists() or path.read_text() != text:
                drifted.append(path.name)
        else:
            path.write_text(text)
            print(f"wrote {path}")
    if drifted:
        print(
            f"OpenAPI drift in {', '.join(drifted)}: run `make openapi` and commit", file=sys.stderr
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
