"""The policy as an openpi-compatible WebSocket server, so `openpi_client`'s
`WebsocketClientPolicy` (and any robot or simulator that speaks its protocol) can query our
flow-matching policy unchanged:

1. on connect the server sends one msgpack frame of metadata;
2. the client sends observations, msgpack-numpy maps; the server answers each with
   `{"actions": (H, 8) float32, "p_done": float, "variance": float, "policy_timing": {...}}`;
3. an observation that cannot be used is answered with a text frame (openpi's client
   raises it as an error) and the socket is closed with 1007 and the reason.

Observation keys (either spelling):
    qpos (7,) | observation/state (9,) = [7 joints, gripper command, finger gap]
    gripper, gripper_opening            (with qpos)
    objects (n, 7) | observation/objects (n * 7,)   xyz + wxyz per object, n <= 3
    prompt: the instruction;  edge, node, next_node: System 1's subgoal (texts, optional)
    edge_ticks: control ticks since the edge began (optional, default 0)
    eef_pos (3,): the end effector's position (m; optional: computed from the joints by the
        task's robot model when absent)
    argument_object: the slot in objects the edge's first argument names (optional: matched
        in `node` through the scene camera when absent; send the slot matched where the edge
        started, since the object moves during the edge)
    samples (1..16), flow_steps (1..50): optional
The executed chunk ("actions") starts from noise of std checkpoint.NOISE_SCALE (0.3), as
in the executions; the `samples` behind "variance" from std 1.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import replace
from typing import Any

import numpy as np
from fastapi import WebSocket, WebSocketDisconnect

from services.controller.engine.checkpoint import LoadedPolicy
from services.controller.engine.features import ARM_JOINTS, Condition, RobotState
from services.controller.engine.kinematics import forward_kinematics
from shared import msgpack_numpy

PROTOCOL = "hri-controller-policy/1 (openpi websocket-compatible)"
MAX_FRAME = 1024 * 1024
MAX_TEXT = 8000


class BadObservation(ValueError):
    pass


def observation_spec(max_objects: int) -> dict[str, dict[str, Any]]:
    n = max_objects
    return {
        "qpos": {"shape": [ARM_JOINTS], "dtype": "float", "note": "arm joints (rad)"},
        "gripper": {"shape": [], "dtype": "float", "note": "gripper command, 0 open .. 1"},
        "gripper_opening": {"shape": [], "dtype": "float", "note": "finger gap (m)"},
        "objects": {"shape": ["n", 7], "dtype": "float", "note": f"xyz + wxyz, n <= {n}"},
        "observation/state": {
            "shape": [ARM_JOINTS + 2],
            "dtype": "float",
            "note": "7 joints, gripper command, finger gap (instead of qpos and gripper)",
        },
        "observation/objects": {"shape": ["n * 7"], "dtype": "float", "note": "flat objects"},
        "prompt": {"type": "string", "note": "the instruction"},
        "edge": {"type": "string", "note": "the subgoal, verb(arg, ...); optional"},
        "node": {"type": "string", "note": "the scene-graph text the edge starts from"},
        "next_node": {"type": "string", "note": "the (predicted) scene-graph text after it"},
        "edge_ticks": {"type": "integer", "note": "ticks since the edge began; default 0"},
        "eef_pos": {"shape": [3], "dtype": "float", "note": "end effector (m); optional"},
        "argument_object": {"type": "integer", "note": "slot in objects; optional"},
        "samples": {"type": "integer", "note": "1..16; optional"},
        "flow_steps": {"type": "integer", "note": "1..50; optional"},
    }


def metadata(policy: LoadedPolicy, task: str, name: str) -> dict[str, Any]:
    spec = observation_spec(policy.spec.max_objects)
    return {
        "protocol": PROTOCOL,
        "task": task,
        "policy": name,
        "conditioning": policy.spec.conditioning,
        "horizon": policy.horizon,
        "action_dim": 8,
        "action_space": "absolute joint-position targets (rad) x 7, gripper 0 open .. 1 closed",
        "max_objects": policy.spec.max_objects,
        "observation_keys": list(spec),
        # What each key holds, so a client written from the metadata alone sends the right
        # shapes: "shape" for arrays (n: up to max_objects), "type" for the others.
        "observation_spec": spec,
    }


def _vector(obs: dict[str, Any], key: str, length: int | None = None) -> np.ndarray:
    try:
        value = np.asarray(obs[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise BadObservation(f"{key} must be numeric") from None
    if length is not None and value.shape != (length,):
        raise BadObservation(f"{key} must have shape ({length},), got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise BadObservation(f"{key} contains NaN or infinite values")
    return value


def _text(obs: dict[str, Any], key: str, required: bool = False) -> str:
    value = obs.get(key, "")
    if required and not value:
        raise BadObservation(f"{key} is required")
    if not isinstance(value, str) or len(value) > MAX_TEXT:
        raise BadObservation(f"{key} must be a string of at most {MAX_TEXT} characters")
    return value


def _int(obs: dict[str, Any], key: str, default: int, low: int, high: int) -> int:
    value = obs.get(key, default)
    if not isinstance(value, int | np.integer) or not low <= int(value) <= high:
        raise BadObservation(f"{key} must be an integer in [{low}, {high}]")
    return int(value)


def parse_observation(
    obs: Any, max_objects: int, task: str | None = None
) -> tuple[RobotState, Condition, int, int]:
    """The state, condition, samples and flow steps of one observation; with `task`, a
    missing `eef_pos` is computed from the joints on that task's robot."""
    if not isinstance(obs, dict):
        raise BadObservation("an observation must be a map")
    if "observation/state" in obs:
        state = _vector(obs, "observation/state", ARM_JOINTS + 2)
        qpos, gripper, opening = state[:ARM_JOINTS], state[ARM_JOINTS], state[ARM_JOINTS + 1]
    elif "qpos" in obs:
        qpos = _vector(obs, "qpos", ARM_JOINTS)
        gripper = float(_vector(obs, "gripper", None)) if "gripper" in obs else 0.0
        opening = float(_vector(obs, "gripper_opening", None)) if "gripper_opening" in obs else 0.0
    else:
        raise BadObservation("send qpos (7,) or observation/state (9,)")
    key = "observation/objects" if "observation/objects" in obs else "objects"
    objects = _vector(obs, key) if key in obs else np.zeros((0, 7))
    if objects.size % 7:
        raise BadObservation(f"{key} must hold 7 numbers (xyz, wxyz) per object")
    objects = objects.reshape(-1, 7)
    if len(objects) > max_objects:
        raise BadObservation(f"{key}: at most {max_objects} objects")
    if "eef_pos" in obs:
        eef = _vector(obs, "eef_pos", 3).astype(np.float32)
    elif task is not None:
        eef = forward_kinematics(task).eef(qpos)
    else:
        eef = None
    robot = RobotState(
        qpos.astype(np.float32),
        float(gripper),
        float(opening),
        list(objects),
        edge_ticks=_int(obs, "edge_ticks", 0, 0, 100_000),
        eef=eef,
        argument_object=(
            _int(obs, "argument_object", 0, 0, max_objects - 1)
            if "argument_object" in obs
            else None
        ),
    )
    condition = Condition(
        _text(obs, "prompt", required=True),
        _text(obs, "edge"),
        _text(obs, "node"),
        _text(obs, "next_node"),
    )
    return robot, condition, _int(obs, "samples", 1, 1, 16), _int(obs, "flow_steps", 10, 1, 50)


async def serve_policy(websocket: WebSocket, policy: LoadedPolicy, task: str, name: str) -> None:
    await websocket.accept()
    await websocket.send_bytes(msgpack_numpy.packb(metadata(policy, task, name)))
    try:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            raw = message.get("bytes")
            try:
                if raw is None:
                    raise BadObservation("send observations as binary msgpack frames")
                if len(raw) > MAX_FRAME:
                    raise BadObservation(f"frame exceeds {MAX_FRAME} bytes")
                try:
                    obs = msgpack_numpy.unpackb(raw, max_bytes=MAX_FRAME)
                except Exception as exc:
                    raise BadObservation(f"bad msgpack frame ({type(exc).__name__})") from None
                state, condition, samples, steps = parse_observation(
                    obs, policy.spec.max_objects, task if policy.spec.eef_relative else None
                )
                where = policy.edge_geometry(condition, state)
                if state.argument_object is not None:  # the client's match, from the edge's start
                    where = replace(where, argument_object=state.argument_object)
                state = where.on(state)
            except BadObservation as exc:
                await websocket.send_text(f"bad observation: {exc}")
                await websocket.close(1007, str(exc)[:120])
                return
            began = time.perf_counter()
            prediction = await asyncio.to_thread(
                policy.predict, state, condition, samples=samples, steps=steps
            )
            infer_ms = (time.perf_counter() - began) * 1000
            await websocket.send_bytes(
                msgpack_numpy.packb(
                    {
                        "actions": prediction.actions.astype(np.float32),
                        "p_done": prediction.p_done,
                        "variance": prediction.variance,
                        "policy_timing": {"infer_ms": round(infer_ms, 3)},
                    }
                )
            )
    except WebSocketDisconnect:
        return
