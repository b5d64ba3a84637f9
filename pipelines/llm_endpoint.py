"""Where an offline pipeline finds its language model: --llm-url, else LLM_BASE_URL, else the
platform's llm service if `make up` runs it, else an embedded one started for the run. A
pipeline that names a checkpoint folder always gets an embedded one serving it."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from shared.registry import SERVICES
from tools.launcher.processes import http_ready, start_app


@contextmanager
def language_model_url(
    explicit: str | None, purpose: str = "pipeline", checkpoint_dir: Path | None = None
) -> Iterator[str]:
    url = explicit or os.environ.get("LLM_BASE_URL")
    if url and checkpoint_dir is None:
        yield url
        return
    platform = SERVICES["llm"].default_url()
    if checkpoint_dir is None and http_ready(f"{platform}/healthz")():
        yield f"{platform}/v1"
        return
    log_dir = Path(tempfile.mkdtemp(prefix=f"{purpose}-"))
    print(f"starting an embedded llm service (log: {log_dir / 'llm.log'})", flush=True)
    # A checkpoint of its own is served alone: the default adapters fit the packaged base.
    env = (
        {}
        if checkpoint_dir is None
        else {"LLM_SERVER_CHECKPOINT_DIR": str(checkpoint_dir), "LLM_SERVER_ADAPTERS": "{}"}
    )
    process, started = start_app(
        "llm", "services.llm.app:create_app", log_dir, env=env, timeout_s=600
    )
    try:
        yield f"{started}/v1"
    finally:
        process.stop()
