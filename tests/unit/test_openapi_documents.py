"""The committed documents in openapi/ are generated from the code; drift fails here."""

import json
from pathlib import Path

import pytest

from shared.registry import SERVICES
from tools.openapi_export import OPENAPI_DIR, all_documents, render

DOCUMENTS = all_documents()


@pytest.mark.parametrize("name", sorted(DOCUMENTS))
def test_committed_document_matches_the_code(name: str) -> None:
    path = OPENAPI_DIR / f"{name}.json"
    assert path.exists(), f"{path} missing: run `make openapi`"
    assert path.read_text() == render(DOCUMENTS[name]), f"{path.name} drifted: `make openapi`"


def test_every_service_and_the_gateway_has_a_document() -> None:
    assert {p.stem for p in Path(OPENAPI_DIR).glob("*.json")} == set(SERVICES) | {"gateway"}


@pytest.mark.parametrize("name", sorted(DOCUMENTS))
def test_operation_ids_are_unique_and_errors_are_problem_json(name: str) -> None:
    doc = DOCUMENTS[name]
    ids = [op["operationId"] for item in doc["paths"].values() for op in item.values()]
    assert len(ids) == len(set(ids))
    text = json.dumps(doc)
    assert "HTTPValidationError" not in text
    for item in doc["paths"].values():
        for op in item.values():
            if "422" in op["responses"]:
                assert "application/problem+json" in op["responses"]["422"]["content"]


def test_every_field_of_the_contract_is_described() -> None:
    schemas = DOCUMENTS["gateway"]["components"]["schemas"]
    undocumented = [
        f"{name}.{field}"
        for name, schema in schemas.items()
        for field, prop in schema.get("properties", {}).items()
        if "description" not in prop
        and "const" not in prop
        and name not in {"Problem"}
        and field not in {"object"}
    ]
    assert undocumented == []
