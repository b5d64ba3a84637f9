"""Export and import of demonstrations in the LeRobotDataset v3.0 layout:

    meta/info.json                         codebase_version v3.0, fps, features, paths
    meta/stats.json                        per-feature mean, std, min, max
    meta/tasks.parquet                     task_index -> instruction
    meta/episodes/chunk-000/file-000.parquet   one row per episode (+ outcome, path, subgoals)
    data/chunk-000/file-000.parquet        one row per frame

Beyond LeRobot's standard features, each frame carries the outcome and subgoal annotations
the controller trains on: `subgoal.index`, `subgoal.done` (last frame of its edge) and
`episode.success`; the episode rows carry the subgoal labels and keyframe scene graphs.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from shared.conventions import CONTROL_HZ

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"


def _vector(values: np.ndarray) -> pa.Array:
    values = np.asarray(values, dtype=np.float32)
    flat = pa.array(values.reshape(-1), type=pa.float32())
    return pa.FixedSizeListArray.from_arrays(flat, values.shape[1])


def _features(
    action_dim: int, state_dim: int, n_objects: int, action_names: list[str]
) -> dict[str, Any]:
    scalar = {"shape": [1], "names": None}
    return {
        "observation.state": {
            "dtype": "float32",
            "shape": [state_dim],
            # What the policy endpoint takes as `observation/state`: the joints, the gripper
            # command in effect (the previous action's; open at the start) and the finger gap.
            "names": [*action_names[:-1], action_names[-1], "gripper_opening"],
        },
        "observation.objects": {"dtype": "float32", "shape": [n_objects * 7], "names": None},
        "action": {"dtype": "float32", "shape": [action_dim], "names": action_names},
        "timestamp": {"dtype": "float32", **scalar},
        "frame_index": {"dtype": "int64", **scalar},
        "episode_index": {"dtype": "int64", **scalar},
        "index": {"dtype": "int64", **scalar},
        "task_index": {"dtype": "int64", **scalar},
        "subgoal.index": {"dtype": "int64", **scalar},
        "subgoal.done": {"dtype": "bool", **scalar},
        "episode.success": {"dtype": "bool", **scalar},
    }


def _tasks_table(tasks: list[str]) -> pa.Table:
    """`meta/tasks.parquet` as LeRobot writes it with pandas: the task text is the frame's
    index (so `dataset[i]["task"]` is the instruction and `get_task_index(text)` finds it)
    and `task_index` its one column. The pandas metadata says which column is the index."""
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": tasks})
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


def _frame_subgoals(episode: dict[str, Any], length: int) -> tuple[np.ndarray, np.ndarray]:
    index = np.zeros(length, dtype=np.int64)
    done = np.zeros(length, dtype=bool)
    for k, subgoal in enumerate(episode["subgoals"]):
        start, end = subgoal["start"], min(subgoal["end"], length)
        index[start:end] = k
        if end > start:
            done[end - 1] = True
    return index, done


def export_lerobot(
    root: Path, episodes: list[dict[str, Any]], action_names: list[str], robot: str = "panda"
) -> dict[str, Any]:
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    (root / "data" / "chunk-000").mkdir(parents=True, exist_ok=True)
    tasks = sorted({e["instruction"] for e in episodes})
    task_index = {t: i for i, t in enumerate(tasks)}
    columns: dict[str, list[Any]] = {
        k: []
        for k in (
            "observation.state",
            "observation.objects",
            "action",
            "timestamp",
            "frame_index",
            "episode_index",
            "index",
            "task_index",
            "subgoal.index",
            "subgoal.done",
            "episode.success",
        )
    }
    episode_rows = []
    cursor = 0
    # Configs may hold fewer objects (a 2-socket strip has two chargers): object slots are
    # padded with NaN to the largest count, and each episode row names its objects.
    slots = max(len(e["objects"]) for e in episodes)
    for e in episodes:
        n = len(e["action"])
        command = np.concatenate([[0.0], e["action"][:-1, -1]]).astype(np.float32)[:n]
        state = np.concatenate(
            [e["qpos"], command[:, None], e["gripper_opening"][:, None]], axis=1
        ).astype(np.float32)
        sub_index, sub_done = _frame_subgoals(e, n)
        columns["observation.state"].append(state)
        poses = np.full((n, slots, 7), np.nan, dtype=np.float32)
        poses[:, : len(e["objects"])] = e["object_poses"]
        columns["observation.objects"].append(poses.reshape(n, -1))
        columns["action"].append(e["action"])
        columns["timestamp"].append(np.arange(n, dtype=np.float32) / CONTROL_HZ)
        columns["frame_index"].append(np.arange(n))
        columns["episode_index"].append(np.full(n, e["index"]))
        columns["index"].append(np.arange(cursor, cursor + n))
        columns["task_index"].append(np.full(n, task_index[e["instruction"]]))
        columns["subgoal.index"].append(sub_index)
        columns["subgoal.done"].append(sub_done)
        columns["episode.success"].append(np.full(n, e["outcome"]["status"] == "success"))
        episode_rows.append(
            {
                "episode_index": e["index"],
                "tasks": [e["instruction"]],
                "length": n,
                "data/chunk_index": 0,
                "data/file_index": 0,
                "dataset_from_index": cursor,
                "dataset_to_index": cursor + n,
                "config": e["config"],
                "split": e["split"],
                "seed": e["seed"],
                "operator": e["operator"],
                "path": e["path"],
                "objects": e["objects"],
                "outcome": e["outcome"]["status"],
                "outcome_reason": e["outcome"]["reason"],
                "subgoals": json.dumps(e["subgoals"]),
                "keyframes": json.dumps(e["keyframes"]),
            }
        )
        cursor += n
    table = pa.table(
        {
            name: (
                _vector(np.concatenate(values))
                if name in ("observation.state", "observation.objects", "action")
                else pa.array(np.concatenate(values))
            )
            for name, values in columns.items()
        }
    )
    pq.write_table(table, root / DATA_PATH.format(chunk_index=0, file_index=0))
    pq.write_table(pa.Table.from_pylist(episode_rows), root / EPISODES_PATH)
    pq.write_table(_tasks_table(tasks), root / "meta" / "tasks.parquet")
    stats = {}
    for name in ("observation.state", "observation.objects", "action"):
        values = np.concatenate(columns[name]).astype(np.float64)
        stats[name] = {
            "mean": np.nanmean(values, 0).tolist(),
            "std": np.nanstd(values, 0).tolist(),
            "min": np.nanmin(values, 0).tolist(),
            "max": np.nanmax(values, 0).tolist(),
            "count": [len(values)],
        }
    (root / "meta" / "stats.json").write_text(json.dumps(stats))
    first = episodes[0]
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot,
        "total_episodes": len(episodes),
        "total_frames": cursor,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 500,
        "fps": int(CONTROL_HZ),
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": _features(
            first["action"].shape[1],
            first["qpos"].shape[1] + 2,
            slots,
            action_names,
        ),
    }
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    return info


def import_lerobot(root: Path) -> list[dict[str, Any]]:
    """Episodes back from the layout above (what export_lerobot wrote, or another writer's
    dataset with the same standard features: extras are then absent)."""
    info = json.loads((root / "meta" / "info.json").read_text())
    if info.get("codebase_version") != CODEBASE_VERSION:
        raise ValueError(
            f"expected a {CODEBASE_VERSION} dataset, got {info.get('codebase_version')}"
        )
    frames = pq.read_table(root / DATA_PATH.format(chunk_index=0, file_index=0))
    meta = pq.read_table(root / EPISODES_PATH).to_pylist()
    state = np.asarray(frames.column("observation.state").to_pylist(), dtype=np.float32)
    action = np.asarray(frames.column("action").to_pylist(), dtype=np.float32)
    objects = np.asarray(frames.column("observation.objects").to_pylist(), dtype=np.float32)
    episodes = []
    for row in meta:
        sl = slice(row["dataset_from_index"], row["dataset_to_index"])
        n = row["length"]
        episodes.append(
            {
                "index": row["episode_index"],
                "instruction": row["tasks"][0],
                "config": row.get("config"),
                "split": row.get("split"),
                "seed": row.get("seed"),
                "operator": row.get("operator"),
                "path": row.get("path"),
                "objects": row.get("objects"),
                "outcome": {"status": row.get("outcome"), "reason": row.get("outcome_reason")},
                "action": action[sl],
                "qpos": state[sl, :-2],
                "gripper_opening": state[sl, -1],
                "object_poses": objects[sl].reshape(n, -1, 7)[:, : len(row.get("objects") or [])],
                "subgoals": json.loads(row["subgoals"]) if row.get("subgoals") else [],
                "keyframes": json.loads(row["keyframes"]) if row.get("keyframes") else [],
            }
        )
    return episodes
