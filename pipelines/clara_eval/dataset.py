"""Labelled commands in the SaGC schema (App. A.7): `{"<index>": {"scene": {floorplan,
objects, people}, "goal": str, "label": 0|1|2|3, "task": <robot>}}`. Label 0 is clear,
1 ambiguous, 2 infeasible; 3 ("ignore") is skipped, as in the authors' code.

The files beside this module are ours (the authors' 5,222-pair file is not available):
`calibration.json` holds the authors' 108 seed goals (all clear) and 10 tabletop goals, and
is only used to set thresholds; `test.json` holds 240 goals we wrote on the authors' 12
seed scenes and on 8 tabletop scenes, following App. A.6's definitions, and is never tuned
on. No goal appears in both files or among the robots' demonstrations (a test checks this).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, Field, ValidationError

from shared.models.clara import Scene

DATA_DIR = Path(__file__).parent / "data"
TEST_FILE = DATA_DIR / "test.json"
CALIBRATION_FILE = DATA_DIR / "calibration.json"
LABELS = ("clear", "ambiguous", "infeasible")
IGNORE = 3


class _Row(BaseModel):
    scene: Scene
    goal: str = Field(min_length=1, max_length=500)
    label: int = Field(ge=0, le=3)
    task: str = Field(min_length=1)
    source_scene: str | None = None


@dataclass(frozen=True)
class LabelledCommand:
    index: str
    goal: str
    scene: Scene
    label: str
    robot: str
    source_scene: str | None = None

    @property
    def uncertain(self) -> bool:
        return self.label != "clear"


class DatasetError(ValueError):
    pass


def load(path: Path, robots: set[str] | None = None) -> list[LabelledCommand]:
    """Every row validated; a bad row names its index and field rather than being dropped."""
    raw = json.loads(Path(path).read_text())
    if not isinstance(raw, dict):
        raise DatasetError(f"{path}: expected an object of index -> row")
    commands = []
    for index, value in raw.items():
        try:
            row = _Row.model_validate(value)
        except ValidationError as error:
            first = error.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise DatasetError(f"{path}: row {index}: {where}: {first['msg']}") from error
        if row.label == IGNORE:
            continue
        if robots is not None and row.task not in robots:
            raise DatasetError(f"{path}: row {index}: unknown robot {row.task!r}")
        commands.append(
            LabelledCommand(
                index, row.goal, row.scene, LABELS[row.label], row.task, row.source_scene
            )
        )
    return commands
