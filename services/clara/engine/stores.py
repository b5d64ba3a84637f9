"""CLARA's state in Redis: custom robot profiles, calibrated thresholds (also for built-in
robots) and dialogue sessions with a TTL."""

from __future__ import annotations

import uuid
from typing import Any

from services.clara.engine.builtin_robots import BUILTIN_ROBOTS, SHIPPED_CALIBRATION
from shared.domain_errors import Conflict, NotFound
from shared.models.clara import RobotProfileCreate, RobotProfilePublic
from shared.redis_store import RedisStore


class UnknownRobot(NotFound):
    """No robot profile of that name, built in or saved."""


class RobotNameTaken(Conflict):
    """The name is a built-in robot's or a saved one's."""


class DialogueGone(NotFound):
    """No dialogue session of that id: never made, or expired."""


class ProfileStore:
    def __init__(self, store: RedisStore, default_threshold: float) -> None:
        self.store = store
        self.default_threshold = default_threshold

    def _key(self, kind: str, name: str) -> str:
        return self.store.key("clara", kind, name)

    async def get(self, name: str) -> RobotProfilePublic:
        calibration = await self.store.get_json(self._key("calibration", name))
        if name in BUILTIN_ROBOTS:
            base = BUILTIN_ROBOTS[name].model_dump()
            builtin = True
            calibration = calibration or SHIPPED_CALIBRATION.get(name)
        else:
            saved = await self.store.get_json(self._key("robot", name))
            if saved is None:
                known = sorted({*BUILTIN_ROBOTS, *await self.names()})
                raise UnknownRobot(f"unknown robot {name!r}; known robots: " + ", ".join(known))
            base, builtin = saved, False
        if calibration:
            base["threshold"] = calibration["threshold"]
        return RobotProfilePublic(
            **base,
            builtin=builtin,
            calibration={k: v for k, v in (calibration or {}).items() if k != "threshold"} or None,
        )

    async def threshold(self, profile: RobotProfilePublic) -> float:
        return profile.threshold if profile.threshold is not None else self.default_threshold

    async def names(self) -> list[str]:
        prefix = self._key("robot", "")
        return sorted(
            [
                k.decode().removeprefix(prefix)
                async for k in self.store.redis.scan_iter(prefix + "*")
            ]
        )

    async def all(self) -> list[RobotProfilePublic]:
        names = sorted({*BUILTIN_ROBOTS, *await self.names()})
        return [await self.get(n) for n in names]

    async def create(self, profile: RobotProfileCreate) -> RobotProfilePublic:
        if profile.name in BUILTIN_ROBOTS:
            raise RobotNameTaken(f"{profile.name!r} is a built-in robot; choose another name")
        created = await self.store.redis.set(
            self._key("robot", profile.name), profile.model_dump_json(), nx=True
        )
        if not created:
            raise RobotNameTaken(f"robot {profile.name!r} exists; delete it first")
        return await self.get(profile.name)

    async def delete(self, name: str) -> None:
        if name in BUILTIN_ROBOTS:
            raise RobotNameTaken(f"{name!r} is a built-in robot and cannot be deleted")
        removed = await self.store.delete(self._key("robot", name), self._key("calibration", name))
        if not removed:
            raise UnknownRobot(f"unknown robot {name!r}")

    async def calibrate(self, name: str, threshold: float, percentile: float, count: int) -> None:
        await self.store.set_json(
            self._key("calibration", name),
            {"threshold": threshold, "percentile": percentile, "examples": float(count)},
        )


class DialogueStore:
    def __init__(self, store: RedisStore, ttl_s: float) -> None:
        self.store = store
        self.ttl_s = ttl_s

    def _key(self, session_id: str) -> str:
        return self.store.key("clara", "session", session_id)

    async def create(self, record: dict[str, Any]) -> str:
        session_id = uuid.uuid4().hex
        await self.store.set_json(
            self._key(session_id), {**record, "id": session_id}, ttl_s=self.ttl_s
        )
        return session_id

    async def get(self, session_id: str) -> dict[str, Any]:
        record: dict[str, Any] | None = await self.store.get_json(self._key(session_id))
        if record is None:
            raise DialogueGone(f"no dialogue session {session_id!r} (it may have expired)")
        return record

    async def save(self, record: dict[str, Any]) -> None:
        await self.store.set_json(self._key(record["id"]), record, ttl_s=self.ttl_s)
