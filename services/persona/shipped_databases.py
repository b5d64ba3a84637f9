"""Behaviour databases shipped with the platform (models/persona/): the built-in personas
infused on the embedded model by `make eval-persona`, so a fresh clone has all ten ready.
At start the service stores each one whose version is the current one (the persona's text,
the configured model and the prompts unchanged) and that Redis does not hold yet; a shipped
file of another version is ignored, never served for a persona it was not built for."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.presets import BUILTIN_PERSONAS
from services.persona.stores import DatabaseStore, database_version
from shared.settings.base import REPO_ROOT

SHIPPED_DIR = REPO_ROOT / "models" / "persona"
log = logging.getLogger(__name__)


def shipped_record(
    persona: str,
    model: str,
    version: str,
    method: str,
    database: BehaviourDatabase,
    motions: list[str],
) -> dict[str, Any]:
    return {
        "persona": persona,
        "model": model,
        "version": version,
        "method": method,
        "motions": motions,
        **database.to_json(),
    }


async def load_shipped(databases: DatabaseStore, model: str, folder: Path = SHIPPED_DIR) -> int:
    """Store the current shipped databases Redis lacks; returns how many were stored."""
    stored = 0
    for persona in BUILTIN_PERSONAS:
        path = folder / f"{persona.name}.json"
        if not path.exists():
            continue
        record = json.loads(path.read_text())
        version = database_version(persona, model)
        if record.get("version") != version or record.get("model") != model:
            continue
        if version in await databases.versions(persona.name):
            continue
        database = BehaviourDatabase.from_json(record)
        await databases.save(
            persona.name, model, version, record["method"], database, record["motions"]
        )
        stored += 1
    if stored:
        log.info("stored %d shipped behaviour databases", stored)
    return stored
