"""Session checkpoints in Redis: task, config, seed, tick and the full MuJoCo integration
state, so a session outlives the process that stepped it (a restarted simulator restores it
on first use) and other services can see which sessions exist."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

import mujoco
import numpy as np

from shared.redis_store import RedisStore
from sim.core.tasks import load_task
from sim.core.tasks.base import Outcome, State

STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


def physics_state(state: State) -> list[float]:
    size = mujoco.mj_stateSize(state.model, STATE_SPEC)
    buffer = np.empty(size)
    mujoco.mj_getState(state.model, state.data, buffer, STATE_SPEC)
    return buffer.tolist()


def checkpoint(state: State, extra: dict[str, Any]) -> dict[str, Any]:
    return {
        **extra,
        "task": state.task,
        "config": state.config.name,
        "seed": state.seed,
        "tick": state.tick,
        "arm_target": state.arm_target.tolist(),
        "gripper": state.gripper,
        "outcome": [state.outcome.status, state.outcome.reason],
        "info": _jsonable(state.info),
        "physics": physics_state(state),
    }


def restore(saved: dict[str, Any]) -> State:
    task = load_task(saved["task"])
    state = task.reset(saved["seed"], task.config(saved["config"]))
    buffer = np.asarray(saved["physics"], dtype=np.float64)
    mujoco.mj_setState(state.model, state.data, buffer, STATE_SPEC)
    mujoco.mj_forward(state.model, state.data)
    status, reason = saved["outcome"]
    return replace(
        state,
        tick=saved["tick"],
        arm_target=np.asarray(saved["arm_target"]),
        gripper=float(saved["gripper"]),
        outcome=Outcome(status, reason),
        info=saved.get("info", {}),
    )


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


class SessionStore:
    def __init__(self, store: RedisStore, ttl_s: float) -> None:
        self.store = store
        self.ttl_s = ttl_s

    def key(self, session_id: str) -> str:
        return self.store.key("sim", "session", session_id)

    async def save(self, session_id: str, saved: dict[str, Any]) -> None:
        await self.store.set_json(self.key(session_id), saved, ttl_s=self.ttl_s)

    async def load(self, session_id: str) -> dict[str, Any] | None:
        saved: dict[str, Any] | None = await self.store.get_json(self.key(session_id))
        return saved

    async def delete(self, session_id: str) -> None:
        await self.store.delete(self.key(session_id), self.episode_key(session_id))

    def episode_key(self, session_id: str) -> str:
        return self.store.key("sim", "episode", session_id)

    async def append_ticks(self, session_id: str, rows: list[dict[str, Any]]) -> None:
        """Append recorded ticks to the session's episode log (one JSON row per tick)."""
        key = self.episode_key(session_id)
        redis = self.store.redis
        if rows:
            await redis.rpush(key, *(json.dumps(r, separators=(",", ":")) for r in rows))
        await redis.pexpire(key, max(1, math.ceil(self.ttl_s * 1000)))

    async def load_ticks(self, session_id: str, ticks: int) -> list[dict[str, Any]]:
        """The first `ticks` rows of the log: the ones the checkpoint's state had run (a log
        written ahead of a checkpoint the process did not live to write is cut back)."""
        key = self.episode_key(session_id)
        raw = await self.store.redis.lrange(key, 0, ticks - 1) if ticks > 0 else []
        await self.store.redis.ltrim(key, 0, ticks - 1) if ticks > 0 else None
        return [json.loads(r) for r in raw]

    async def drop_ticks(self, session_id: str) -> None:
        await self.store.delete(self.episode_key(session_id))
