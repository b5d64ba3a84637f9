"""LoRA adapters served as models of their own: each named adapter folder (peft's
`adapter_config.json` and `adapter_model.safetensors`, as `make train-clara` writes the
CLARA planner into `models/clara-planner/`) is merged into the base checkpoint once and
cached, so either engine loads it like any checkpoint and `GET /v1/models` lists it.

The merged folder's name carries a hash of the base's and the adapter's files, so a
retrained adapter or another base is merged anew instead of serving stale weights; the
merge writes a `.partial` folder renamed when complete, so an interrupted first start
leaves nothing half-written. An adapter folder that is missing, incomplete or does not fit
the base stops the server at start with `AdapterInvalid` naming it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import time
from pathlib import Path

from shared.file_digest import file_sha256

log = logging.getLogger(__name__)

ADAPTER_FILES = ("adapter_config.json", "adapter_model.safetensors")
BASE_FILES = ("config.json", "model.safetensors")


class AdapterInvalid(RuntimeError):
    """A configured adapter cannot be served: missing files, or weights not of the base."""

    def __init__(self, name: str, folder: Path, reason: str) -> None:
        super().__init__(f"adapter {name!r} in {folder} cannot be served: {reason}")
        self.folder = folder


def merge_key(base: Path, adapter: Path) -> str:
    """One hash over the adapter's files and the base's (its weights by size and name, as
    the base is a cache of a packaged file that does not change in place)."""
    digest = hashlib.sha256()
    for name in ADAPTER_FILES:
        digest.update(name.encode() + b"\0" + file_sha256(adapter / name).encode())
    for name in BASE_FILES:
        digest.update(f"{name}\0{(base / name).stat().st_size}".encode())
    digest.update(base.name.encode())
    return digest.hexdigest()[:16]


def check_adapter(name: str, folder: Path) -> None:
    missing = [f for f in ADAPTER_FILES if not (folder / f).is_file()]
    if missing:
        raise AdapterInvalid(name, folder, f"missing {', '.join(missing)}")
    try:
        config = json.loads((folder / "adapter_config.json").read_text())
    except ValueError as exc:
        raise AdapterInvalid(name, folder, f"adapter_config.json is not JSON ({exc})") from None
    if config.get("peft_type") != "LORA":
        raise AdapterInvalid(name, folder, f"peft_type {config.get('peft_type')!r}, not LORA")


def merged_checkpoint(name: str, adapter: Path, base: Path, cache_dir: Path) -> Path:
    """The transformers checkpoint of `base` with adapter `name` merged in, cached."""
    check_adapter(name, adapter)
    target = cache_dir / f"{base.name}+{name}-{merge_key(base, adapter)}"
    if (target / "config.json").is_file():
        return target
    from peft import PeftModel
    from transformers import AutoModelForCausalLM, AutoTokenizer

    log.info("merging the adapter into the base (first load only)", extra={"adapter": name})
    started = time.perf_counter()
    model = AutoModelForCausalLM.from_pretrained(base)
    try:
        merged = PeftModel.from_pretrained(model, adapter).merge_and_unload()
    except (RuntimeError, ValueError, KeyError, OSError) as exc:
        raise AdapterInvalid(name, adapter, f"it does not fit {base.name} ({exc})") from None
    partial = target.with_name(target.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    merged.save_pretrained(partial)
    AutoTokenizer.from_pretrained(base).save_pretrained(partial)
    partial.rename(target)
    log.info(
        "cached the merged adapter",
        extra={"path": str(target), "seconds": round(time.perf_counter() - started, 1)},
    )
    return target
