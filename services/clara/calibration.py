"""Threshold calibration as a background job (section 3.8.1): sigma of every clear example,
threshold = the chosen percentile. It takes one batched LLM call per example, so the request
returns at once (202) and the job's progress is kept in Redis for polling.

Jobs run one at a time, the others wait as `queued`, and at most `max_pending` exist at
once (429 beyond): every job's LLM calls share one language model with interactive
classification, and a burst of jobs would otherwise put minutes of work in front of it."""

from __future__ import annotations

import asyncio
import logging
import uuid
from typing import Any

import numpy as np

from services.clara.engine.pipeline import Clara, ClaraOptions
from services.clara.engine.stores import ProfileStore
from services.clara.interactive_gate import InteractiveGate
from shared.models.clara import CalibrateRequest, CalibrateResponse, CalibrationJob
from shared.problem import ProblemError
from shared.redis_store import RedisStore

log = logging.getLogger(__name__)
JOB_TTL_S = 24 * 3600


class CalibrationJobs:
    def __init__(
        self,
        store: RedisStore,
        clara: Clara,
        profiles: ProfileStore,
        max_plan_tokens: int,
        max_pending: int = 4,
        gate: InteractiveGate | None = None,
    ) -> None:
        self.store = store
        self.clara = clara
        self.profiles = profiles
        self.max_plan_tokens = max_plan_tokens
        self.max_pending = max_pending
        self.tasks: set[asyncio.Task[None]] = set()
        self.running = asyncio.Lock()
        self.gate = gate or InteractiveGate()

    def _key(self, job_id: str) -> str:
        return self.store.key("clara", "calibration-job", job_id)

    async def _save(self, job: CalibrationJob) -> None:
        await self.store.set_json(self._key(job.id), job.model_dump(), ttl_s=JOB_TTL_S)

    async def get(self, job_id: str) -> dict[str, Any] | None:
        job: dict[str, Any] | None = await self.store.get_json(self._key(job_id))
        return job

    async def start(self, robot: str, request: CalibrateRequest) -> CalibrationJob:
        await self.profiles.get(robot)  # 404 before anything starts
        if len(self.tasks) >= self.max_pending:
            raise ProblemError(
                429,
                f"{len(self.tasks)} calibration jobs are already pending (the limit); "
                "retry when one has finished",
                headers={"Retry-After": "30"},
            )
        job = CalibrationJob(
            id=uuid.uuid4().hex,
            robot=robot,
            status="queued" if self.tasks else "running",
            done=0,
            total=len(request.examples),
        )
        await self._save(job)
        task = asyncio.create_task(self._run(job, request))
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)
        return job

    async def _run(self, job: CalibrationJob, request: CalibrateRequest) -> None:
        async with self.running:
            job.status = "running"
            await self._save(job)
            await self._calibrate(job, request)

    async def _calibrate(self, job: CalibrationJob, request: CalibrateRequest) -> None:
        try:
            profile = await self.profiles.get(job.robot)
            options = ClaraOptions(samples=request.samples, max_plan_tokens=self.max_plan_tokens)
            sigmas = []
            for i, example in enumerate(request.examples):
                await self.gate.wait_idle()
                dispersion, _ = await self.clara.uncertainty(
                    profile, example.goal, example.scene, options, seed=i
                )
                sigmas.append(dispersion.sigma)
                job.done = i + 1
                await self._save(job)
            threshold = float(np.percentile(sigmas, request.percentile))
            await self.profiles.calibrate(job.robot, threshold, request.percentile, len(sigmas))
            job.result = CalibrateResponse(
                robot=job.robot, threshold=threshold, percentile=request.percentile, sigmas=sigmas
            )
            job.status = "done"
        except Exception as exc:  # reported on the job, never lost in a log only
            log.exception("calibration failed", extra={"job": job.id})
            job.status, job.error = "failed", f"{type(exc).__name__}: {exc}"[:300]
        await self._save(job)

    async def close(self) -> None:
        for task in list(self.tasks):
            task.cancel()
        await asyncio.gather(*self.tasks, return_exceptions=True)
