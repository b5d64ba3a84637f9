"""Every integer a client sends is bounded by what every encoding on the wire can carry:
JSON numbers are exact in JavaScript up to 2**53 - 1, and msgpack refuses anything past
64 bits (a `seq` of 2**64, accepted over JSON, once made every later msgpack connection of
its session fail)."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import BaseModel, ValidationError

from shared.models import clara, controller, interactions, llm, planner, sim
from shared.models.common import MAX_WIRE_INT

REQUEST_MODELS: list[type[BaseModel]] = [
    clara.ClassifyRequest,
    clara.AnswerRequest,
    clara.RobotProfileCreate,
    clara.CalibrateRequest,
    sim.SessionCreate,
    sim.SessionReset,
    sim.StreamCommand,
    planner.PlanRequest,
    controller.ExecutionCreate,
    interactions.InteractionCreate,
    llm.CompletionRequest,
    llm.ChatCompletionRequest,
    llm.EmbeddingRequest,
]


def _unbounded(schema: dict[str, Any], defs: dict[str, Any], where: str) -> list[str]:
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        return _unbounded(defs[name], defs, f"{where}<{name}>") if name in defs else []
    found = []
    if schema.get("type") == "integer":
        top = schema.get("maximum", schema.get("exclusiveMaximum"))
        if top is None or top > MAX_WIRE_INT:
            found.append(where)
    for key in ("anyOf", "oneOf", "allOf", "prefixItems"):
        for i, sub in enumerate(schema.get(key, [])):
            found += _unbounded(sub, defs, f"{where}|{i}")
    if isinstance(schema.get("items"), dict):
        found += _unbounded(schema["items"], defs, f"{where}[]")
    for name, sub in schema.get("properties", {}).items():
        found += _unbounded(sub, defs, f"{where}.{name}")
    return found


@pytest.mark.parametrize("model", REQUEST_MODELS, ids=lambda m: m.__name__)
def test_every_integer_a_client_sends_is_bounded(model: type[BaseModel]) -> None:
    schema = model.model_json_schema()
    defs = schema.get("$defs", {})
    found = _unbounded(schema, defs, model.__name__)
    for name, sub in defs.items():
        found += _unbounded(sub, defs, name)
    assert not found, f"integers without a bound <= 2**53 - 1: {sorted(set(found))}"


def test_a_huge_seq_is_refused() -> None:
    with pytest.raises(ValidationError):
        sim.StreamCommand.model_validate({"seq": 2**64, "action": [0.0] * 8})
    assert sim.StreamCommand.model_validate({"seq": MAX_WIRE_INT, "action": [0.0]}).seq


@pytest.mark.parametrize(
    ("model", "fields"),
    [
        (sim.SessionCreate, {"task": "plug_insertion", "seed": True}),
        (sim.SessionCreate, {"task": "plug_insertion", "paced": 0}),
        (interactions.InteractionCreate, {"command": "go", "seed": "3"}),
        (llm.CompletionRequest, {"prompt": "hi", "stream": 0}),
        (llm.CompletionRequest, {"prompt": "hi", "n": 2.0}),
        (controller.ExecutionOptionsIn, {"record_video": 1}),
        (
            clara.ClassifyRequest,
            {"goal": "g", "robot": "r", "scene": {"objects": ["a"]}, "seed": True},
        ),
    ],
)
def test_lax_types_are_refused(model: type[BaseModel], fields: dict[str, Any]) -> None:
    # A bool is not an integer and 0 is not false: strict types on every request body.
    with pytest.raises(ValidationError):
        model.model_validate(fields)


def test_a_float_field_still_takes_an_integer() -> None:
    assert llm.CompletionRequest.model_validate({"prompt": "hi", "temperature": 1}).temperature == 1
