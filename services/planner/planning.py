"""One plan request end to end, without HTTP: pick the trained planner, run Algorithm 1 in a
worker thread (one search at a time: a search is CPU-bound and the process has the cores
it was given), and convert the result to the wire model."""

from __future__ import annotations

import asyncio
import threading
import time
import uuid
from dataclasses import asdict

from services.planner.engine.search.tree_search import SearchParams, search
from services.planner.engine.text.sequences import ContextOverflow
from services.planner.planner_registry import PlannerRegistry
from shared.domain_errors import InvalidInput
from shared.models.planner import PlanPublic, PlanRequest, PlanTreePublic, SearchParamsIn


class Planning:
    def __init__(self, registry: PlannerRegistry) -> None:
        self.registry = registry
        self._lock = threading.Lock()

    async def plan(self, request: PlanRequest, scene: str) -> PlanPublic:
        self.registry.require(request.task, request.variant)  # 404 before queueing any work
        return await asyncio.to_thread(self._plan, request, scene)

    def _plan(self, request: PlanRequest, scene: str) -> PlanPublic:
        started = time.perf_counter()
        with self._lock:
            waited = time.perf_counter()
            loaded = self.registry.get(request.task, request.variant)
            params = SearchParams(**request.search.model_dump())
            try:
                result = search(
                    loaded.search_model(),
                    loaded.grammar,
                    request.instruction,
                    scene,
                    variant=request.variant,
                    params=params,
                )
            except ContextOverflow as exc:
                raise InvalidInput(str(exc), field="body.scene_graph") from None
        done = time.perf_counter()
        tree = asdict(result.tree)
        return PlanPublic(
            id=uuid.uuid4().hex,
            task=request.task,
            variant=request.variant,
            instruction=request.instruction,
            plan=result.plan,
            edges=result.edges,
            complete=result.complete,
            value=result.value,
            search=SearchParamsIn(**{k: result.params[k] for k in SearchParamsIn.model_fields}),
            tree=PlanTreePublic.model_validate(tree),
            timing_ms={
                "queued": round((waited - started) * 1000, 2),
                "search": round((done - waited) * 1000, 2),
            },
        )
