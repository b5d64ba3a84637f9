"""The `make demo` step of MASK: a persona's behaviour database written by the embedded LLM
(once; it is kept in Redis), then a scripted person approaching and waving, streamed to a
persona session that drives the simulated persona robot, all through the gateway."""

from __future__ import annotations

import asyncio
import json
import time
from typing import Any

import httpx
import numpy as np

from shared.clients.llm import LLMClient
from shared.settings.gateway import DEV_API_KEY
from sim.core.people.behaviours import StreamOptions, pose_stream

DEMO_PERSONA = "cowardly-lion"
CUSTOM_PERSONA = "demo-curious"
CUSTOM_DESCRIPTION = "a curious robot who loves meeting new people"
HEADERS = {"Authorization": f"Bearer {DEV_API_KEY}"}


async def _database(gateway: str, http: httpx.AsyncClient, persona: str) -> dict[str, Any]:
    base = f"{gateway}/v1/persona/personas/{persona}"
    found = await http.get(f"{base}/database", headers=HEADERS)
    if found.status_code == 200:
        print("  behaviour database: complete (shipped in models/persona/, or infused before)")
        return dict(found.json())
    job = (await http.post(f"{base}/infusions", headers=HEADERS, json={})).json()
    started = time.perf_counter()
    while job["status"] in ("queued", "running"):
        await asyncio.sleep(2.0)
        job = (await http.get(f"{base}/infusions/{job['id']}", headers=HEADERS)).json()
        print(
            f"\r  infusing on the embedded LLM: {job['stage']} {job['done']}/{job['total']}",
            end="",
            flush=True,
        )
    print(f"  ({time.perf_counter() - started:.0f} s, answers by {job['method']})")
    if job["status"] != "done":
        raise RuntimeError(f"infusion failed: {job['error']}")
    return dict((await http.get(f"{base}/database", headers=HEADERS)).json())


async def _custom_infusion(gateway: str, http: httpx.AsyncClient, watch_s: float = 12.0) -> None:
    """A custom persona's infusion, watched for a few seconds: it goes on in the background,
    and a stopped platform resumes it at its next start."""
    base = f"{gateway}/v1/persona/personas"
    body = {"name": CUSTOM_PERSONA, "title": "Curious", "description": CUSTOM_DESCRIPTION}
    await http.post(base, headers=HEADERS, json=body)  # 409 when an earlier demo made it
    job = (await http.post(f"{base}/{CUSTOM_PERSONA}/infusions", headers=HEADERS, json={})).json()
    started = time.perf_counter()
    while job["status"] in ("queued", "running") and time.perf_counter() - started < watch_s:
        await asyncio.sleep(2.0)
        job = (
            await http.get(f"{base}/{CUSTOM_PERSONA}/infusions/{job['id']}", headers=HEADERS)
        ).json()
    print(
        f"  custom persona {CUSTOM_PERSONA!r} ({CUSTOM_DESCRIPTION}): infusion {job['status']}, "
        f"{job['stage']} {job['done']}/{job['total']} answers by {job['method']} after "
        f"{time.perf_counter() - started:.0f} s; it goes on in the background"
    )


async def step_persona(gateway: str, http: httpx.AsyncClient, llm: LLMClient) -> None:
    from websockets.asyncio.client import connect

    personas = (await http.get(f"{gateway}/v1/persona/personas", headers=HEADERS)).json()
    print(f"  {personas['count']} personas: {', '.join(p['name'] for p in personas['data'])}")
    database = await _database(gateway, http, DEMO_PERSONA)
    states = ", ".join(f"{s['motion']} + {s['face']}" for s in database["states"])
    print(f"  {DEMO_PERSONA}: {len(database['transitions'])} transitions over states {states}")
    session = (
        await http.post(
            f"{gateway}/v1/persona/sessions",
            headers=HEADERS,
            json={"persona": DEMO_PERSONA, "drive_sim": True},
        )
    ).json()
    url = gateway.replace("http", "ws", 1) + session["stream_path"] + "?encoding=json"
    shown = None
    async with connect(url, additional_headers=HEADERS, max_size=None) as ws:
        await ws.recv()
        frames = pose_stream("approach_and_wave", 3, StreamOptions(fps=15, duration_s=8.0))
        for seq, (t, people) in enumerate(frames):
            frame = {
                "seq": seq,
                "t": t,
                "layout": "coco17",
                "people": {str(k): np.asarray(v).round(4).tolist() for k, v in people.items()},
            }
            await ws.send(json.dumps(frame))
            decision = json.loads(await ws.recv())
            state = (decision["state"]["motion"], decision["state"]["face"])
            if state != shown and decision["type"] == "decision":
                poi = decision["person_of_interest"]
                cues = decision["people"].get(poi, {}).get("cues") if poi else None
                seen = ", ".join(str(v) for v in cues.values()) if cues else "nobody"
                print(
                    f"  t={t:4.1f} s  sees ({seen}) -> {state[0]} with a {state[1]} face, "
                    f"waist yaw {decision['yaw_index']}, sim tick {decision['sim_tick']}"
                )
                shown = state
    sim_state = (
        await http.get(
            f"{gateway}/v1/sim/sessions/{session['sim_session_id']}/state", headers=HEADERS
        )
    ).json()
    print(
        f"  the simulated robot shows {sim_state.get('face')!r} to people {sim_state.get('people')}"
    )
    await http.delete(f"{gateway}/v1/persona/sessions/{session['id']}", headers=HEADERS)
    await _custom_infusion(gateway, http)
