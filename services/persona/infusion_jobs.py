"""Persona infusion as background jobs (section 4.3.2 takes hundreds of LLM answers).

`POST` returns the job at once (202); its progress is kept in Redis for polling. Jobs run
one at a time (they share one language model), the others wait `queued`, and at most
`max_pending` exist (429 beyond). A second request for a persona and version already being
infused returns the running job instead of starting another. Every answer is stored as it
comes, so a job that failed (the LLM away) or was cut by a restart resumes where it was.

A process that runs a job holds its lease in Redis (`LEASE_S`, renewed with every answer);
every process looks for active jobs without a lease every `RESUME_EVERY_S` and takes them
over, so the jobs of a process that died (or was stopped: it gives its leases back) are
resumed by the next one, and a job is never run by two processes at once."""

from __future__ import annotations

import asyncio
import logging
import uuid
from datetime import UTC, datetime
from typing import Any

from services.persona.engine.infuser import InfusionGap, ModelUnreachable, PersonaInfuser, Progress
from services.persona.llm_choices import LLMChoiceModel
from services.persona.stores import JOB_TTL_S, DatabaseStore, PersonaStore, database_version, text
from shared.clients.base import ServiceError
from shared.domain_errors import LimitReached, NotFound
from shared.models.persona_api import InfusionJob, InfusionRequest
from shared.redis_store import STORE_ERRORS, RedisStore

log = logging.getLogger(__name__)
LEASE_S = 20.0
RESUME_EVERY_S = 5.0


class UnknownJob(NotFound):
    """No infusion job of that id for that persona."""


class InfusionJobs:
    def __init__(
        self,
        store: RedisStore,
        personas: PersonaStore,
        databases: DatabaseStore,
        choice_model: LLMChoiceModel,
        default_model: str,
        max_pending: int = 8,
    ) -> None:
        self.store = store
        self.personas = personas
        self.databases = databases
        self.choice_model = choice_model
        self.default_model = default_model
        self.max_pending = max_pending
        self.tasks: dict[str, asyncio.Task[None]] = {}
        self.running = asyncio.Lock()
        self._active = store.key("persona", "jobs", "active")
        self.owner = uuid.uuid4().hex
        self._resumer: asyncio.Task[None] | None = None

    def _key(self, job_id: str) -> str:
        return self.store.key("persona", "job", job_id)

    def _lease(self, job_id: str) -> str:
        return self.store.key("persona", "job-lease", job_id)

    async def _claim(self, job_id: str) -> bool:
        px = int(LEASE_S * 1000)
        return bool(await self.store.redis.set(self._lease(job_id), self.owner, nx=True, px=px))

    async def _renew(self, job_id: str) -> None:
        await self.store.redis.set(self._lease(job_id), self.owner, px=int(LEASE_S * 1000))

    async def _save(self, job: InfusionJob) -> None:
        job.updated_at = datetime.now(UTC)
        await self.store.set_json(self._key(job.id), job.model_dump(mode="json"), ttl_s=JOB_TTL_S)

    async def get(self, persona: str, job_id: str) -> InfusionJob:
        data = await self.store.get_json(self._key(job_id))
        if data is None or data["persona"] != persona:
            raise UnknownJob(f"no infusion job {job_id!r} for persona {persona!r}")
        return InfusionJob.model_validate(data)

    async def _active_jobs(self) -> list[InfusionJob]:
        jobs = []
        for raw in await self.store.redis.smembers(self._active):
            data = await self.store.get_json(self._key(text(raw)))
            if data is None:
                await self.store.redis.srem(self._active, raw)
            else:
                jobs.append(InfusionJob.model_validate(data))
        return jobs

    async def start(self, persona_name: str, request: InfusionRequest) -> InfusionJob:
        persona = await self.personas.get(persona_name)  # 404 first
        model = request.model or self.default_model
        version = database_version(persona, model)
        for job in await self._active_jobs():
            if job.persona == persona.name and job.version == version and job.id in self.tasks:
                return job
        if len(self.tasks) >= self.max_pending:
            raise LimitReached(
                f"{len(self.tasks)} infusion jobs are already pending (the limit); retry when "
                "one has finished",
                retry_after=60,
            )
        now = datetime.now(UTC)
        job = InfusionJob(
            id=uuid.uuid4().hex,
            persona=persona.name,
            model=model,
            version=version,
            status="queued",
            stage="motion_selection",
            done=0,
            total=0,
            created_at=now,
            updated_at=now,
        )
        await self._save(job)
        await self._claim(job.id)
        await self.store.redis.sadd(self._active, job.id)
        self._spawn(job, restart=request.restart)
        return job

    def _spawn(self, job: InfusionJob, *, restart: bool) -> None:
        task = asyncio.create_task(self._run(job, restart))
        self.tasks[job.id] = task
        task.add_done_callback(lambda _: self.tasks.pop(job.id, None))

    async def resume_stopped(self) -> int:
        """Take over the active jobs no live process holds; returns how many."""
        resumed = 0
        for job in await self._active_jobs():
            if job.status not in ("queued", "running") or job.id in self.tasks:
                continue
            if not await self._claim(job.id):
                continue  # another process runs it
            job.status = "queued"
            await self._save(job)
            self._spawn(job, restart=False)
            resumed += 1
        return resumed

    def start_resuming(self) -> None:
        self._resumer = asyncio.create_task(self._resume_forever())

    async def _resume_forever(self) -> None:
        while True:
            try:
                await self.resume_stopped()
                for job_id in list(self.tasks):
                    await self._renew(job_id)  # queued jobs wait without answering
            except STORE_ERRORS:
                pass  # Redis away: the next round tries again
            await asyncio.sleep(RESUME_EVERY_S)

    async def _run(self, job: InfusionJob, restart: bool) -> None:
        async with self.running:
            job.status = "running"
            await self._save(job)
            try:
                await self._infuse(job, restart)
                job.status, job.stage = "done", "complete"
            except (InfusionGap, ModelUnreachable, ServiceError) as exc:
                job.status, job.error = "failed", _failure(exc)
            except Exception as exc:  # reported on the job, never lost in a log only
                log.exception("infusion failed", extra={"job": job.id})
                job.status, job.error = "failed", f"{type(exc).__name__}: {exc}"[:400]
            await self._save(job)
            await self.store.redis.srem(self._active, job.id)
            await self.store.delete(self._lease(job.id))

    async def _infuse(self, job: InfusionJob, restart: bool) -> None:
        persona = await self.personas.get(job.persona)
        answers = await self.databases.answers(persona.name, job.version, restart=restart)
        model = LLMChoiceModel(
            self.choice_model.client,
            job.model,
            attempts=self.choice_model.attempts,
            backoff_s=self.choice_model.backoff_s,
        )
        infuser = PersonaInfuser(model)

        async def progress(p: Progress) -> None:
            await answers.flush()
            await self._renew(job.id)
            job.stage, job.done, job.total, job.method = p.stage, p.done, p.total, p.method
            await self._save(job)

        try:
            database, motions = await infuser.infuse(persona.description, answers, progress)
        finally:
            await answers.flush()  # whatever was answered survives a failure
        await self.databases.save(
            persona.name, job.model, job.version, infuser.method or "logprob", database, motions
        )

    async def close(self) -> None:
        """Stop every job and give its lease back, so the next process resumes it at once."""
        if self._resumer is not None:
            self._resumer.cancel()
        held = list(self.tasks)
        for task in list(self.tasks.values()):
            task.cancel()
        await asyncio.gather(*self.tasks.values(), return_exceptions=True)
        for job_id in held:
            try:
                await self.store.delete(self._lease(job_id))
            except STORE_ERRORS:
                pass


def _failure(exc: Exception) -> str:
    detail: Any = getattr(exc, "message", None) or str(exc)
    if isinstance(exc, InfusionGap | ModelUnreachable):
        detail = f"{detail}; the answers so far are kept, POST again to resume"
    if isinstance(exc, ServiceError):
        detail = f"the LLM refused a request ({exc.status}): {exc}"
    return str(detail)[:400]
