"""The `make demo` scenario: a short tour of the running platform through the gateway,
printing what each step did. Later services add their steps to `STEPS`."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Awaitable, Callable

import httpx
import numpy as np

from shared.clients.base import ServiceError
from shared.clients.llm import LLMClient
from shared.models.llm import (
    ChatCompletionRequest,
    ChatMessage,
    CompletionRequest,
    EmbeddingRequest,
)
from shared.settings.gateway import DEV_API_KEY
from tools.launcher.demo_motionlm import step_motionlm
from tools.launcher.demo_persona import step_persona

Step = Callable[[str, httpx.AsyncClient, LLMClient], Awaitable[None]]


async def step_health(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    ready = (await http.get(f"{gateway}/readyz")).json()
    checks = ", ".join(f"{c['name']}={'ok' if c['ok'] else 'DOWN'}" for c in ready["checks"])
    print(f"  readiness: {ready['status']} ({checks})")


async def step_auth(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    response = await http.get(f"{gateway}/v1/llm/v1/models")
    print(f"  without a key: {response.status_code} {response.json()['detail']}")
    models = await llm.models()
    print(f"  with the key: models {[m.id for m in models.data]}")


async def step_sampling(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    prompt = "A robot in the kitchen is asked to"
    started = time.perf_counter()
    result = await llm.complete(
        CompletionRequest(prompt=prompt, n=8, max_tokens=16, temperature=1.0, stop=["\n"])
    )
    elapsed = time.perf_counter() - started
    texts = [c.text.strip() for c in result.choices]
    print(
        f"  n=8 samples of {prompt!r} in {elapsed:.2f} s "
        f"({len(set(texts))} distinct, one batched pass):"
    )
    for text in texts:
        print(f"    - {text}")


async def step_chat(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    reply = await llm.chat(
        ChatCompletionRequest(
            messages=[
                ChatMessage(
                    role="user",
                    content="In one sentence: what should a robot do when a command is ambiguous?",
                )
            ],
            max_tokens=40,
            temperature=0.0,
        )
    )
    print(f"  chat: {reply.choices[0].message.content.strip()}")


async def step_embeddings(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    texts = ["pick up the red block", "grab the red cube", "heat the soup"]
    result = await llm.embed(EmbeddingRequest(input=texts))
    vectors = np.array([d.embedding for d in result.data], dtype=np.float32)
    sims = vectors @ vectors.T
    print(
        f"  cosine({texts[0]!r}, {texts[1]!r}) = {sims[0, 1]:.2f}; "
        f"cosine({texts[0]!r}, {texts[2]!r}) = {sims[0, 2]:.2f}"
    )


async def step_errors(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    try:
        await llm.complete(CompletionRequest.model_construct(prompt="x", n=0))
    except ServiceError as exc:
        fields = [e.field for e in exc.problem.errors or []] if exc.problem else []
        print(f"  bad input answered {exc.status} problem+json naming {fields}")
    doc = (await http.get(f"{gateway}/openapi.json")).json()
    operations = sum(len(item) for item in doc["paths"].values())
    print(f"  aggregated OpenAPI: {operations} operations over {len(doc['paths'])} paths")


async def step_clara(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    # Commands of the evaluation's test set (pipelines/clara_eval/data/test.json) with
    # the seeds the evaluation gave them, so the demo shows what the evaluation measured.
    headers = {"Authorization": f"Bearer {DEV_API_KEY}"}
    tabletop = {"objects": ["black block", "red block", "blue block", "red bowl", "black bowl"]}
    office = {
        "objects": [
            *("coffee", "table", "bread", "desk", "robot"),
            *("water", "bacon", "pan", "banana", "apple"),
        ],
        "people": [
            "person wearing yellow shirt",
            "person wearing white shirt",
            "person wearing black shirt",
            "person wearing brown shirt",
        ],
        "floorplan": [
            *("kitchen", "office", "meeting room"),
            *("desk for students", "workspace for robots"),
        ],
    }
    for robot, goal, scene, seed, answer in (
        ("tabletop", "place the black block in the black bowl", tabletop, 117, None),
        ("cooking", "cook something with fruit", office, 111, "the apple"),
        ("tabletop", "clean the kitchen", tabletop, 0, None),
    ):
        body = (
            await http.post(
                f"{gateway}/v1/clara/classify",
                headers=headers,
                json={"goal": goal, "scene": scene, "robot": robot, "seed": seed},
            )
        ).json()
        detail = body.get("plan") or body.get("question") or body.get("explanation")
        print(
            f"  [{robot}] {goal!r}: {body['label']} (sigma {body['sigma']:.2f}, threshold "
            f"{body['threshold']:.2f}, {body['timing_ms']['total'] / 1000:.1f} s) -> {detail}"
        )
        if body.get("session_id") and answer:
            after = (
                await http.post(
                    f"{gateway}/v1/clara/sessions/{body['session_id']}/answer",
                    headers=headers,
                    json={"answer": answer},
                )
            ).json()
            last = after["last"]
            detail = last.get("plan") or last.get("question") or last.get("explanation")
            how = (
                f" (read off the samples that chose {last['answered_option']})"
                if last.get("answered_option")
                else ""
            )
            print(f"      user: {answer!r} -> {after['status']}: {detail}{how}")


async def step_sim(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    # The scripted teleoperator plans the motions in-process; the session runs in the
    # simulator service and is driven over the gateway's WebSocket stream.
    from websockets.asyncio.client import connect

    from shared import msgpack_numpy
    from sim.core.scripted.plug_insertion import scripted_actions

    headers = {"Authorization": f"Bearer {DEV_API_KEY}"}
    for order in (("small", "round", "rectangular"), ("rectangular", "small", "round")):
        actions, _ = scripted_actions("strip3-flap-next-centre", 0, order)
        session = (
            await http.post(
                f"{gateway}/v1/sim/sessions",
                headers=headers,
                json={"task": "plug_insertion", "config": "strip3-flap-next-centre", "seed": 0},
            )
        ).json()
        url = gateway.replace("http", "ws") + f"/v1/sim/sessions/{session['id']}/stream"
        started = time.perf_counter()
        async with connect(url, additional_headers=headers, max_size=None) as ws:
            await ws.recv()
            for seq, chunk in enumerate(np.array_split(actions, len(actions) // 20)):
                await ws.send(msgpack_numpy.packb({"seq": seq, "actions": chunk}))
                frame = await ws.recv()
                assert isinstance(frame, bytes)  # msgpack encoding answers in binary
                reply = msgpack_numpy.unpackb(frame)
        outcome = reply["obs"]["outcome"]
        print(
            f"  order {' -> '.join(order)}: {outcome['status']} ({outcome['reason']}) after "
            f"{outcome['tick']} ticks, streamed in {time.perf_counter() - started:.1f} s"
        )
        await http.delete(f"{gateway}/v1/sim/sessions/{session['id']}", headers=headers)


async def step_vine(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    """VINE on an unseen config: plan (System 2), execute (System 1) over the stream."""
    headers = {"Authorization": f"Bearer {DEV_API_KEY}"}
    planners = (await http.get(f"{gateway}/v1/planner/planners", headers=headers)).json()
    policies = (await http.get(f"{gateway}/v1/controller/policies", headers=headers)).json()
    have = {(p["task"], p["variant"]) for p in planners["data"]}
    if ("plug_insertion", "full") not in have or not policies["count"]:
        print("  no trained VINE checkpoints here: run `make train` (about an hour on 2 cores)")
        return
    body = {"task": "plug_insertion", "config": "unseen-strip-colour", "seed": 1_000_003}
    session = (await http.post(f"{gateway}/v1/sim/sessions", headers=headers, json=body)).json()
    instruction = "plug the chargers into the power strip, from right to left"
    started = time.perf_counter()
    plan = (
        await http.post(
            f"{gateway}/v1/planner/plans",
            headers=headers,
            json={
                "instruction": instruction,
                "task": "plug_insertion",
                "session_id": session["id"],
            },
        )
    ).json()
    print(
        f"  plan in {time.perf_counter() - started:.1f} s ({len(plan['tree']['nodes'])} nodes, "
        f"complete={plan['complete']}): {plan['edges']}"
    )
    execution = (
        await http.post(
            f"{gateway}/v1/controller/executions",
            headers=headers,
            json={
                "session_id": session["id"],
                "task": "plug_insertion",
                "instruction": instruction,
                "plan_id": plan["id"],
                "options": {"record_video": True},
            },
        )
    ).json()
    while execution["finished_at"] is None:
        await asyncio.sleep(0.5)
        execution = (
            await http.get(f"{gateway}/v1/controller/executions/{execution['id']}", headers=headers)
        ).json()
    print(
        f"  execution {execution['status']} after {execution['ticks']} ticks, edges done "
        f"{execution['edges_done']}; {execution['reason']}"
    )
    print(
        f"  chunk inference p50 {execution['query_ms_p50']} ms, p99 {execution['query_ms_p99']} "
        f"ms; video at /v1/controller/executions/{execution['id']}/video.mp4, tree at "
        f"/v1/planner/plans/{plan['id']}/tree.svg"
    )


STEPS: list[tuple[str, Step]] = [
    ("gateway readiness", step_health),
    ("API keys", step_auth),
    ("LLM: batched sampling (CLARA's context sampling runs on this)", step_sampling),
    ("LLM: chat", step_chat),
    ("LLM: embeddings (CLARA's sigma is built on these)", step_embeddings),
    ("CLARA: clear, ambiguous (with an answer) and infeasible commands", step_clara),
    ("simulator: plug insertion over the action stream (order matters)", step_sim),
    ("VINE: plan by tree search, execute flow-matching chunks (unseen strip colour)", step_vine),
    ("MASK: a persona's behaviour database, and a person approaching its robot", step_persona),
    ("MoLaM: text to motion, motion to text, an edit, a chat about a motion", step_motionlm),
    ("bad input and the API document", step_errors),
]


async def _run(gateway: str) -> int:
    async with httpx.AsyncClient(timeout=120, trust_env=False) as http:
        llm = LLMClient(f"{gateway}/v1/llm/v1", api_key=DEV_API_KEY, client=http)
        for title, step in STEPS:
            print(f"\n== {title}")
            await step(gateway, http, llm)
    print("\ndemo finished")
    return 0


def run_demo(gateway: str) -> int:
    return asyncio.run(_run(gateway))
