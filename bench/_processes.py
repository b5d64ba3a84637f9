"""Start the real processes a benchmark measures (the same code the tests use)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.support.processes import free_port, redis_answers, start_app

LOG_DIR = Path(tempfile.mkdtemp(prefix="hri-bench-"))

__all__ = ["LOG_DIR", "free_port", "redis_answers", "start_app"]
