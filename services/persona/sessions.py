"""Persona sessions: one persona's interaction with the people in front of one robot.

A session lives in this process (its perception tracks change 30 times a second) and its
record in Redis (persona, database version, the robot's state, counters, the driven
simulator session), written when a stream connection ends and every few seconds while it
runs. After a restart the session id still works: the record is read back and the robot
goes on from its state; people are tracked afresh (they are seen again within a frame)."""

from __future__ import annotations

import asyncio
import uuid
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any, Protocol

from services.persona.engine.interaction import Interaction
from services.persona.stores import DatabaseStore, PersonaStore, engine_database
from shared.domain_errors import LimitReached, NotFound
from shared.models.persona import RobotState
from shared.models.persona_api import (
    BehaviourDatabasePublic,
    PersonaSessionCreate,
    PersonaSessionPublic,
)
from shared.redis_store import RedisStore
from shared.settings.persona import PerceptionSettings


class SessionGone(NotFound):
    """No persona session of that id: never made, deleted, or expired."""


class RobotDriver(Protocol):
    sim_session_id: str

    async def start(self, state: RobotState) -> None: ...
    async def advance(self, t: float, decision: Any, people: dict[str, Any]) -> int: ...
    async def close(self) -> None: ...


@dataclass
class PersonaSession:
    id: str
    persona: str
    version: str
    database: BehaviourDatabasePublic
    interaction: Interaction
    created_at: datetime
    driver: RobotDriver | None = None
    sim_session_id: str | None = None
    last_seq: int = -1
    connection: Any = None  # the stream connection now serving it
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)

    def public(self, stream_path: str) -> PersonaSessionPublic:
        return PersonaSessionPublic(
            id=self.id,
            persona=self.persona,
            version=self.version,
            state=self.interaction.state,
            decisions=self.interaction.decisions,
            frames=self.interaction.frames,
            sim_session_id=self.sim_session_id,
            stream_path=stream_path,
            created_at=self.created_at,
        )


DriverFactory = Any  # async (seed) -> RobotDriver


class SessionManager:
    def __init__(
        self,
        store: RedisStore,
        personas: PersonaStore,
        databases: DatabaseStore,
        model: str,
        perception: PerceptionSettings,
        *,
        max_sessions: int,
        ttl_s: float,
        driver_factory: DriverFactory | None = None,
    ) -> None:
        self.store = store
        self.personas = personas
        self.databases = databases
        self.model = model
        self.perception = perception
        self.max_sessions = max_sessions
        self.ttl_s = ttl_s
        self.driver_factory = driver_factory
        self.live: dict[str, PersonaSession] = {}

    def _key(self, session_id: str) -> str:
        return self.store.key("persona", "session", session_id)

    async def create(self, body: PersonaSessionCreate) -> PersonaSession:
        if len(self.live) >= self.max_sessions:
            raise LimitReached(
                f"{len(self.live)} persona sessions are live (the limit); delete one",
                retry_after=30,
            )
        persona = await self.personas.get(body.persona)
        record = await self.databases.get(persona.name, body.version, self.model)
        session = PersonaSession(
            id=uuid.uuid4().hex,
            persona=persona.name,
            version=record.version,
            database=record,
            interaction=Interaction(engine_database(record), self.perception),
            created_at=datetime.now(UTC),
        )
        if body.drive_sim:
            if self.driver_factory is None:
                raise LimitReached("this service drives no simulator", field="body.drive_sim")
            session.driver = await self.driver_factory(body.seed)
            await session.driver.start(session.interaction.state)
            session.sim_session_id = session.driver.sim_session_id
        self.live[session.id] = session
        await self.save(session)
        return session

    async def save(self, session: PersonaSession) -> None:
        record = {
            "persona": session.persona,
            "version": session.version,
            "state": session.interaction.state.model_dump(),
            "decisions": session.interaction.decisions,
            "frames": session.interaction.frames,
            "sim_session_id": session.sim_session_id,
            "last_seq": session.last_seq,
            "created_at": session.created_at.isoformat(),
        }
        await self.store.set_json(self._key(session.id), record, ttl_s=self.ttl_s)

    async def get(self, session_id: str) -> PersonaSession:
        if session_id in self.live:
            return self.live[session_id]
        record = await self.store.get_json(self._key(session_id))
        if record is None:
            raise SessionGone(f"no persona session {session_id!r} (never made, deleted or expired)")
        database = await self.databases.get(record["persona"], record["version"], self.model)
        interaction = Interaction(
            engine_database(database),
            self.perception,
            state=RobotState.model_validate(record["state"]),
        )
        interaction.frames, interaction.decisions = record["frames"], record["decisions"]
        session = PersonaSession(
            id=session_id,
            persona=record["persona"],
            version=record["version"],
            database=database,
            interaction=interaction,
            created_at=datetime.fromisoformat(record["created_at"]),
            sim_session_id=record["sim_session_id"],
            last_seq=record["last_seq"],
        )
        if session.sim_session_id and self.driver_factory is not None:
            session.driver = await self.driver_factory(0, session.sim_session_id)
            await session.driver.start(interaction.state)
        self.live[session_id] = session
        return session

    async def delete(self, session_id: str) -> None:
        session = self.live.pop(session_id, None)
        removed = await self.store.delete(self._key(session_id))
        if session is None and not removed:
            raise SessionGone(f"no persona session {session_id!r}")
        if session is not None and session.driver is not None:
            await session.driver.close()

    async def all(self) -> list[PersonaSession]:
        return list(self.live.values())

    async def close(self) -> None:
        for session in list(self.live.values()):
            await self.save(session)
            if session.driver is not None:
                await session.driver.close()
