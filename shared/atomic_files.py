"""Files written so that a killed process never leaves a half-written one: into a
`.partial` sibling, then renamed over the target (atomic on one filesystem)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_json_atomic(path: Path, data: Any, *, indent: int | None = 2) -> None:
    partial = path.with_suffix(path.suffix + ".partial")
    partial.write_text(json.dumps(data, indent=indent, ensure_ascii=False))
    os.replace(partial, path)
