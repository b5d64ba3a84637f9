"""Simulator sessions: one episode of one task each, stepped in this process, checkpointed
to Redis. Each session has its own MjData and lock, so sessions never touch each other;
physics runs in worker threads so a long chunk in one session does not stall the others."""

from __future__ import annotations

import asyncio
import logging
import re
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import anyio
import numpy as np

from shared.domain_errors import InvalidInput, LimitReached, NotFound
from shared.models.sim import SessionCreate, SessionReset
from shared.redis_store import STORE_ERRORS
from sim.core.tasks import TASKS, load_task
from sim.core.tasks.task import State, Task, TaskConfig
from sim.episode_recorder import EpisodeRecorder
from sim.session_store import SessionStore, checkpoint, restore

log = logging.getLogger(__name__)
_SESSION_ID = re.compile(r"^[0-9a-f]{32}$")
SESSION_DELETED = 4004  # close code of a stream whose session was deleted


class UnknownTask(InvalidInput):
    """No task, or no config of the task, of that name."""


class SessionLimit(LimitReached):
    """The simulator holds its maximum of sessions."""


class SessionGone(NotFound):
    """No session of that id: never made, deleted or expired."""


@dataclass
class Session:
    id: str
    task: Task
    state: State
    paced: bool
    created_at: datetime
    recorder: EpisodeRecorder
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)
    last_seq: int = -1
    stream_token: object | None = None  # the connection that currently streams
    deleted: bool = False  # ended over REST: never saved again, its stream is closed
    # Restored from its checkpoint by a simulator that restarted: ticks acknowledged after
    # the checkpoint were lost (the stream's metadata says so until the next command).
    restored: bool = False
    last_active: float = field(default_factory=time.monotonic)

    @property
    def streaming(self) -> bool:
        return self.stream_token is not None

    def touch(self) -> None:
        self.last_active = time.monotonic()

    def saved(self) -> dict[str, object]:
        return checkpoint(
            self.state,
            {
                "paced": self.paced,
                "last_seq": self.last_seq,
                "created_at": self.created_at.isoformat(),
            },
        )

    def execute(self, actions: np.ndarray, fields: Mapping[str, Any] | None = None) -> int:
        """Run actions tick by tick (validated by the caller); stops at the episode's end.
        A command's task-specific fields (checked by the caller) take effect first."""
        if fields:
            self.state = self.task.apply_command_fields(self.state, fields)
        executed = 0
        for action in actions:
            if self.state.outcome.done:
                break
            self.state = self.task.step(self.state, action)
            self.recorder.record(action, self.state)
            executed += 1
        return executed

    def hold(self) -> None:
        self.state = self.task.hold(self.state)


class SessionManager:
    def __init__(self, store: SessionStore, max_sessions: int, idle_ttl_s: float) -> None:
        self.store = store
        self.max_sessions = max_sessions
        self.idle_ttl_s = idle_ttl_s
        self.sessions: dict[str, Session] = {}

    @staticmethod
    def _task(name: str) -> Task:
        if name not in TASKS:
            raise UnknownTask(
                f"unknown task {name!r}; known tasks: {', '.join(sorted(TASKS))}",
                field="body.task",
            )
        return load_task(name)

    @staticmethod
    def _config(task: Task, name: str | None) -> TaskConfig:
        if name is None:
            return task.default_config()
        if name not in task.configs():
            raise UnknownTask(
                f"unknown config {name!r} for {task.name}; known: " + ", ".join(task.configs()),
                field="body.config",
            )
        return task.config(name)

    async def create(self, request: SessionCreate) -> Session:
        await self.expire_idle()
        if len(self.sessions) >= self.max_sessions:
            raise SessionLimit(
                f"this simulator holds its maximum of {self.max_sessions} "
                "sessions; delete one first",
                retry_after=5,
            )
        task = self._task(request.task)
        config = self._config(task, request.config)
        state = await anyio.to_thread.run_sync(task.reset, request.seed, config)
        session = Session(
            id=uuid.uuid4().hex,
            task=task,
            state=state,
            paced=request.paced,
            created_at=datetime.now(UTC),
            recorder=EpisodeRecorder(task, state),
        )
        self.sessions[session.id] = session
        try:
            await self.save(session)
        except STORE_ERRORS:
            # Refused (503) rather than kept: a session no store holds would not outlive us.
            self.sessions.pop(session.id, None)
            raise
        return session

    async def get(self, session_id: str) -> Session:
        session = self.sessions.get(session_id)
        if session is None and _SESSION_ID.match(session_id):
            session = await self._rehydrate(session_id)
        if session is None:
            raise SessionGone(f"no simulator session {session_id!r}")
        session.touch()
        return session

    async def _rehydrate(self, session_id: str) -> Session | None:
        saved = await self.store.load(session_id)
        if saved is None:
            return None
        state = await anyio.to_thread.run_sync(restore, saved)
        task = load_task(state.task)
        session = Session(
            id=session_id,
            task=task,
            state=state,
            paced=bool(saved["paced"]),
            created_at=datetime.fromisoformat(str(saved["created_at"])),
            recorder=EpisodeRecorder(task, state),
            last_seq=int(saved["last_seq"]),
        )
        rows = await self.store.load_ticks(session_id, state.tick)
        session.recorder.load_rows(rows)
        session.restored = True
        self.sessions[session_id] = session
        return session

    async def reset(self, session: Session, request: SessionReset) -> Session:
        config = (
            self._config(session.task, request.config) if request.config else session.state.config
        )
        seed = session.state.seed if request.seed is None else request.seed
        async with session.lock:
            session.state = await anyio.to_thread.run_sync(session.task.reset, seed, config)
            session.recorder = EpisodeRecorder(session.task, session.state)
        await self.store.drop_ticks(session.id)
        await self.save(session)
        return session

    async def delete(self, session: Session) -> None:
        session.deleted = True
        self.sessions.pop(session.id, None)
        await self.store.delete(session.id)
        close = getattr(session.stream_token, "close", None)
        if close is not None:  # a client still streaming learns why, instead of a silent stop
            await close(SESSION_DELETED, "the session was deleted")

    async def save(self, session: Session) -> None:
        if session.deleted:
            return  # a stream ending after the delete must not bring the session back
        # The log first: a checkpoint must never run ahead of the ticks it says were executed.
        recorder, saved = session.recorder, session.saved()
        rows = recorder.rows(recorder.stored)
        await self.store.append_ticks(session.id, rows)
        recorder.stored += len(rows)
        await self.store.save(session.id, saved)

    async def save_live(self, session: Session) -> bool:
        """Checkpoint a live session. A store outage is logged, not raised: the session
        lives in this process's memory and the next checkpoint tries again, so a stream
        keeps running while Redis is away."""
        try:
            await self.save(session)
        except STORE_ERRORS as exc:
            log.warning(
                "session checkpoint skipped: the store is unavailable",
                extra={"session_id": session.id, "error": f"{type(exc).__name__}: {exc}"},
            )
            return False
        return True

    async def expire_idle(self) -> None:
        now = time.monotonic()
        for session in list(self.sessions.values()):
            if not session.streaming and now - session.last_active > self.idle_ttl_s:
                await self.delete(session)
