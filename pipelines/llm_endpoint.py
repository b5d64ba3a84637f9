"""Where an offline pipeline finds its language model: --llm-url, else LLM_BASE_URL, else the
platform's llm service if `make up` runs it, else an embedded one started for the run. A
pipeline that names weights of its own (a transformers checkpoint folder or a GGUF file)
always gets an embedded one serving them alone."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from shared.registry import SERVICES
from tools.launcher.processes import http_ready, start_app


def own_weights_env(
    checkpoint_dir: Path | None = None, gguf_path: Path | None = None
) -> dict[str, str]:
    """The embedded service's settings for weights of a pipeline's own: served alone (the
    default adapters fit the packaged base only); a GGUF under its file's stem as model id."""
    if checkpoint_dir is not None and gguf_path is not None:
        raise ValueError("serve either a checkpoint folder or a GGUF file, not both")
    if checkpoint_dir is not None:
        return {"LLM_SERVER_CHECKPOINT_DIR": str(checkpoint_dir), "LLM_SERVER_ADAPTERS": "{}"}
    if gguf_path is not None:
        return {
            "LLM_SERVER_GGUF_PATH": str(gguf_path),
            "LLM_SERVER_MODEL_NAME": gguf_path.stem,
            "LLM_SERVER_ADAPTERS": "{}",
        }
    return {}


@contextmanager
def language_model_url(
    explicit: str | None,
    purpose: str = "pipeline",
    checkpoint_dir: Path | None = None,
    gguf_path: Path | None = None,
) -> Iterator[str]:
    env = own_weights_env(checkpoint_dir, gguf_path)
    url = explicit or os.environ.get("LLM_BASE_URL")
    if url and not env:
        yield url
        return
    platform = SERVICES["llm"].default_url()
    if not env and http_ready(f"{platform}/healthz")():
        yield f"{platform}/v1"
        return
    log_dir = Path(tempfile.mkdtemp(prefix=f"{purpose}-"))
    print(f"starting an embedded llm service (log: {log_dir / 'llm.log'})", flush=True)
    process, started = start_app(
        "llm", "services.llm.app:create_app", log_dir, env=env, timeout_s=600
    )
    try:
        yield f"{started}/v1"
    finally:
        process.stop()
