"""Calibration jobs on a real Redis: one runs at a time, the others wait queued, and a
burst beyond the limit is refused with 429 instead of queueing minutes of LLM work."""

import asyncio
import time
import uuid

import numpy as np
import pytest

from services.clara.calibration import CalibrationJobs
from services.clara.engine.language_model import Completion
from services.clara.engine.pipeline import Clara
from services.clara.engine.stores import ProfileStore
from services.clara.interactive_gate import InteractiveGate
from shared.models.clara import CalibrateRequest
from shared.problem import ProblemError
from shared.redis_store import RedisStore
from tests.support.timing import deadline_s

pytestmark = pytest.mark.integration


class GatedModel:
    """Answers only once the gate opens, so jobs stay pending while the test looks."""

    def __init__(self) -> None:
        self.gate = asyncio.Event()

    async def complete(self, prompts, **_: object) -> list[Completion]:  # type: ignore[no-untyped-def]
        await self.gate.wait()
        return [Completion("pick(red block)\nrobot.done()") for _ in prompts]

    async def embed(self, texts: list[str]) -> np.ndarray:
        return np.ones((len(texts), 4), np.float32) / 2


def test_jobs_queue_one_at_a_time_and_a_burst_is_refused(redis_url: str) -> None:
    async def scenario() -> None:
        store = RedisStore(redis_url, namespace=f"test-{uuid.uuid4().hex[:8]}")
        model = GatedModel()
        jobs = CalibrationJobs(store, Clara(model), ProfileStore(store, 0.3), 24, max_pending=2)
        example = {"goal": "put the red block in the bowl", "scene": {"objects": ["red block"]}}
        request = CalibrateRequest.model_validate({"examples": [example] * 3, "samples": 2})
        first = await jobs.start("tabletop", request)
        second = await jobs.start("tabletop", request)
        deadline = time.monotonic() + deadline_s(30)
        while first.status != "running" and time.monotonic() < deadline:  # noqa: ASYNC110
            await asyncio.sleep(0.02)  # a plain status to poll: the job starts late when loaded
        assert first.status == "running" and second.status == "queued"
        with pytest.raises(ProblemError) as refused:
            await jobs.start("tabletop", request)
        assert refused.value.status == 429 and refused.value.headers["Retry-After"] == "30"
        model.gate.set()
        await asyncio.gather(*jobs.tasks)
        for job in (first, second):
            saved = await jobs.get(job.id)
            assert saved is not None and saved["status"] == "done"
        await jobs.close()
        await store.close()

    asyncio.run(scenario())


def test_a_job_waits_while_a_decision_is_in_flight(redis_url: str) -> None:
    async def scenario() -> None:
        store = RedisStore(redis_url, namespace=f"test-{uuid.uuid4().hex[:8]}")
        model = GatedModel()
        model.gate.set()
        gate = InteractiveGate(max_wait_s=5)
        jobs = CalibrationJobs(store, Clara(model), ProfileStore(store, 0.3), 24, gate=gate)
        example = {"goal": "put the red block in the bowl", "scene": {"objects": ["red block"]}}
        request = CalibrateRequest.model_validate({"examples": [example] * 3, "samples": 2})
        async with gate.interactive():
            job = await jobs.start("tabletop", request)
            await asyncio.sleep(0.2)
            saved = await jobs.get(job.id)
            assert saved is not None and saved["done"] == 0  # held back
        await asyncio.gather(*jobs.tasks)
        saved = await jobs.get(job.id)
        assert saved is not None and saved["status"] == "done" and saved["done"] == 3
        assert await InteractiveGate(max_wait_s=0.01).wait_idle()
        stuck = InteractiveGate(max_wait_s=0.01)
        async with stuck.interactive():
            assert not await stuck.wait_idle()  # bounded: a job is slowed, never starved
        await jobs.close()
        await store.close()

    asyncio.run(scenario())
