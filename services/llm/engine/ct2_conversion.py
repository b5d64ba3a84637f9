"""The CTranslate2 model of the cached transformers checkpoint, converted once into the cache
dir with its manifest, and checked at every start.

CTranslate2 reads its own format (`model.bin`, `config.json`, `vocabulary.json`): its
`TransformersConverter` writes it from the checkpoint `shared/llm_weights.py` makes of the
packaged GGUF, quantizing the weights to int8 (~25 s on 2 cores, once). The conversion
goes to a `.partial` folder that is renamed when complete, and its `manifest.json` records
the source checkpoint's hash and every converted file's size and SHA-256. A start finds a
folder without a valid manifest, a file that differs from it, or a manifest written from
another source, and stops with `ConvertedModelInvalid` naming the folder: a server never
comes up half-working on a truncated or stale model.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import time
from pathlib import Path
from typing import Any

from shared.file_digest import file_sha256

log = logging.getLogger(__name__)

MANIFEST = "manifest.json"
MANIFEST_FORMAT = 1
# The checkpoint files a conversion reads (weights, architecture, vocabulary).
SOURCE_FILES = ("config.json", "model.safetensors", "tokenizer.json")


class ConvertedModelInvalid(RuntimeError):
    """The converted model in the cache dir is partial, corrupt or from another source."""

    def __init__(self, folder: Path, reason: str) -> None:
        super().__init__(
            f"the converted CTranslate2 model in {folder} is unusable: {reason}; delete the "
            "folder and start again to convert it anew"
        )
        self.folder = folder


def source_hash(checkpoint: Path) -> str:
    """One SHA-256 over the checkpoint files a conversion reads, each named."""
    digest = hashlib.sha256()
    for name in SOURCE_FILES:
        digest.update(name.encode() + b"\0" + file_sha256(checkpoint / name).encode())
    return digest.hexdigest()


def _source_stat(checkpoint: Path) -> dict[str, list[int]]:
    return {
        name: [(checkpoint / name).stat().st_size, (checkpoint / name).stat().st_mtime_ns]
        for name in SOURCE_FILES
    }


def converted_model(checkpoint: Path, cache_dir: Path, quantization: str) -> Path:
    """The folder of the CTranslate2 model of `checkpoint`, converting it on first use."""
    target = cache_dir / f"{checkpoint.name}-ct2-{quantization}"
    if target.exists():
        check_converted(target, checkpoint)
        return target
    _convert(checkpoint, target, quantization)
    return target


def check_converted(folder: Path, checkpoint: Path) -> dict[str, Any]:
    """The folder's manifest once every file matches it and it was written from
    `checkpoint` as it is now; ConvertedModelInvalid otherwise. The source is hashed again
    only when its files' sizes or times changed (538 MB take about a second)."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
        files: dict[str, dict[str, Any]] = manifest["files"]
        source = manifest["source"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConvertedModelInvalid(folder, f"no readable {MANIFEST} ({exc})") from None
    if manifest.get("format") != MANIFEST_FORMAT:
        raise ConvertedModelInvalid(folder, f"manifest format {manifest.get('format')!r}")
    for name, expected in files.items():
        path = folder / name
        if not path.is_file():
            raise ConvertedModelInvalid(folder, f"{name} is missing")
        if path.stat().st_size != expected["size"]:
            raise ConvertedModelInvalid(
                folder, f"{name} has {path.stat().st_size} bytes, not {expected['size']}"
            )
        if file_sha256(path) != expected["sha256"]:
            raise ConvertedModelInvalid(folder, f"{name} does not match its SHA-256")
    if source.get("stat") != _source_stat(checkpoint) and source_hash(checkpoint) != source.get(
        "sha256"
    ):
        raise ConvertedModelInvalid(folder, f"it was converted from another {checkpoint}")
    return dict(manifest)


def _convert(checkpoint: Path, target: Path, quantization: str) -> None:
    import ctranslate2
    from ctranslate2.converters import TransformersConverter

    log.info(
        "converting the checkpoint for CTranslate2 (first load only)",
        extra={"checkpoint": str(checkpoint), "quantization": quantization},
    )
    started = time.perf_counter()
    partial = target.with_name(target.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    converter = TransformersConverter(str(checkpoint), low_cpu_mem_usage=True)
    converter.convert(str(partial), quantization=quantization, force=True)
    manifest = {
        "format": MANIFEST_FORMAT,
        "ctranslate2": ctranslate2.__version__,
        "quantization": quantization,
        "source": {
            "checkpoint": checkpoint.name,
            "sha256": source_hash(checkpoint),
            "stat": _source_stat(checkpoint),
        },
        "files": {
            path.name: {"size": path.stat().st_size, "sha256": file_sha256(path)}
            for path in sorted(partial.iterdir())
            if path.is_file()
        },
        "seconds": round(time.perf_counter() - started, 1),
    }
    (partial / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    partial.rename(target)
    log.info(
        "cached the converted model", extra={"path": str(target), "seconds": manifest["seconds"]}
    )
