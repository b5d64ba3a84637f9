"""The persona service's state in Redis: custom personas, the infuser's answers (so a job
resumes), infusion jobs, and complete behaviour databases, versioned per persona text, model
and prompts. Values are JSON; databases and answers have no TTL (they are the product of
minutes of LLM work), jobs expire after a day."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator, MutableMapping
from datetime import UTC, datetime
from typing import Any

from services.persona.engine.behaviour_database import BehaviourDatabase
from services.persona.engine.presets import BUILTIN_BY_NAME, BUILTIN_PERSONAS, Persona
from services.persona.engine.prompts import PROMPT_VERSION
from shared.domain_errors import Conflict, NotFound
from shared.models.persona_api import (
    BehaviourDatabasePublic,
    ChoiceMethod,
    PersonaCreate,
    PersonaPublic,
    Transition,
)
from shared.redis_store import RedisStore

JOB_TTL_S = 24 * 3600


def text(value: bytes | str) -> str:
    return value.decode() if isinstance(value, bytes) else value


class UnknownPersona(NotFound):
    """No persona of that name, built in or saved."""


class PersonaNameTaken(Conflict):
    """The name is a built-in's or a saved persona's."""


class BuiltinPersona(Conflict):
    """Built-in personas cannot be deleted."""


class NoDatabase(Conflict):
    """The persona has no complete behaviour database (of that version) yet."""


def database_version(persona: Persona, model: str) -> str:
    """Changes with the persona's text, the model and the prompts, so a database is never
    reused for a persona that was described differently."""
    text = json.dumps([persona.description, model, PROMPT_VERSION])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def public(persona: Persona) -> PersonaPublic:
    return PersonaPublic(
        name=persona.name,
        title=persona.title,
        description=persona.description,
        group=persona.group,
        builtin=persona.builtin,
    )


class PersonaStore:
    def __init__(self, store: RedisStore) -> None:
        self.store = store
        self._custom = store.key("persona", "custom")

    async def get(self, name: str) -> Persona:
        if name in BUILTIN_BY_NAME:
            return BUILTIN_BY_NAME[name]
        raw = await self.store.redis.hget(self._custom, name)
        if raw is None:
            known = ", ".join([p.name for p in BUILTIN_PERSONAS] + await self._custom_names())
            raise UnknownPersona(f"unknown persona {name!r}; known personas: {known}")
        data = json.loads(raw)
        return Persona(name, data["title"], data["description"], "custom")

    async def _custom_names(self) -> list[str]:
        return sorted(text(k) for k in await self.store.redis.hkeys(self._custom))

    async def all(self) -> list[Persona]:
        custom = [await self.get(n) for n in await self._custom_names()]
        return [*BUILTIN_PERSONAS, *custom]

    async def create(self, body: PersonaCreate) -> Persona:
        if body.name in BUILTIN_BY_NAME:
            raise PersonaNameTaken(f"{body.name!r} is a built-in persona", field="body.name")
        value = json.dumps({"title": body.title, "description": body.description})
        if not await self.store.redis.hsetnx(self._custom, body.name, value):
            raise PersonaNameTaken(f"a persona {body.name!r} exists", field="body.name")
        return Persona(body.name, body.title, body.description, "custom")

    async def delete(self, name: str) -> None:
        if name in BUILTIN_BY_NAME:
            raise BuiltinPersona(f"{name!r} is a built-in persona and cannot be deleted")
        if not await self.store.redis.hdel(self._custom, name):
            raise UnknownPersona(f"unknown persona {name!r}")


class StoredAnswers(MutableMapping[str, Any]):
    """The infuser's answers for one (persona, version), written through to a Redis hash as
    each comes (so nothing answered is lost when a job stops), read once at the start."""

    def __init__(self, store: RedisStore, key: str, loaded: dict[str, Any]) -> None:
        self.store, self.key, self._data = store, key, loaded
        self.pending: list[tuple[str, Any]] = []

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self._data[key] = value
        self.pending.append((key, value))

    def __delitem__(self, key: str) -> None:
        raise TypeError("answers are never taken back")

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    async def flush(self) -> None:
        if self.pending:
            mapping: dict[Any, Any] = {k: json.dumps(v) for k, v in self.pending}
            self.pending = []
            await self.store.redis.hset(self.key, mapping=mapping)


class DatabaseStore:
    def __init__(self, store: RedisStore) -> None:
        self.store = store

    def _key(self, *parts: str) -> str:
        return self.store.key("persona", *parts)

    async def answers(self, persona: str, version: str, *, restart: bool) -> StoredAnswers:
        key = self._key("answers", persona, version)
        if restart:
            await self.store.delete(key)
            return StoredAnswers(self.store, key, {})
        raw = await self.store.redis.hgetall(key)
        return StoredAnswers(self.store, key, {text(k): json.loads(v) for k, v in raw.items()})

    async def save(
        self,
        persona: str,
        model: str,
        version: str,
        method: ChoiceMethod,
        database: BehaviourDatabase,
        motions: list[str],
    ) -> BehaviourDatabasePublic:
        record = BehaviourDatabasePublic(
            persona=persona,
            model=model,
            version=version,
            method=method,
            motions=motions,  # type: ignore[arg-type]
            states=list(database.states),
            initial_state=database.states.index(database.initial),
            transitions=[
                Transition(state=s, observation=o, next_state=t)
                for (s, o), t in sorted(database.transitions.items())
            ],
            created_at=datetime.now(UTC),
        )
        await self.store.set_json(
            self._key("database", persona, version), record.model_dump(mode="json")
        )
        await self.store.redis.set(self._key("latest", persona, model), version)
        return record

    async def versions(self, persona: str) -> list[str]:
        prefix = self._key("database", persona, "")
        keys = [text(k) async for k in self.store.redis.scan_iter(match=prefix + "*")]
        return sorted(k[len(prefix) :] for k in keys)

    async def latest_version(self, persona: str, model: str) -> str | None:
        raw = await self.store.redis.get(self._key("latest", persona, model))
        return None if raw is None else text(raw)

    async def get(self, persona: str, version: str | None, model: str) -> BehaviourDatabasePublic:
        version = version or await self.latest_version(persona, model)
        data = (
            None
            if version is None
            else await self.store.get_json(self._key("database", persona, version))
        )
        if data is None:
            which = f"version {version!r}" if version else f"for the model {model!r}"
            raise NoDatabase(
                f"persona {persona!r} has no complete behaviour database {which}; "
                f"POST /personas/{persona}/infusions builds one"
            )
        return BehaviourDatabasePublic.model_validate(data)

    async def delete_all(self, persona: str) -> None:
        for pattern in ("database", "answers", "latest"):
            prefix = self._key(pattern, persona, "")
            keys = [k async for k in self.store.redis.scan_iter(match=prefix + "*")]
            if keys:
                await self.store.redis.delete(*keys)


def engine_database(record: BehaviourDatabasePublic) -> BehaviourDatabase:
    return BehaviourDatabase(
        states=tuple(record.states),
        initial=record.states[record.initial_state],
        transitions={(t.state, t.observation): t.next_state for t in record.transitions},
    )
