"""What this CPU can do fast, for choosing a training precision.

bfloat16 autocast pays only on CPUs with bf16 matrix units (x86 AVX512-BF16 or AMX-BF16,
Arm's BF16 extension); elsewhere PyTorch emulates it and a step becomes many times slower
than in float32. `resolve_precision("auto")` picks by what the CPU reports.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

# /proc/cpuinfo's "flags" (x86) or "Features" (Arm) entries that mean bf16 units.
BF16_FLAGS = frozenset({"avx512_bf16", "amx_bf16", "bf16"})
PRECISIONS = ("float32", "bfloat16")
CPUINFO = Path("/proc/cpuinfo")


def cpu_flags(cpuinfo: str) -> frozenset[str]:
    """The feature flags of the first processor listed in a /proc/cpuinfo text."""
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip().lower() in ("flags", "features"):
            return frozenset(value.split())
    return frozenset()


@cache
def cpu_has_bf16(cpuinfo_path: Path = CPUINFO) -> bool:
    """Whether this CPU has bf16 units; False where it cannot be told (no /proc/cpuinfo)."""
    try:
        text = cpuinfo_path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return bool(cpu_flags(text) & BF16_FLAGS)


def resolve_precision(requested: str, has_bf16: bool | None = None) -> str:
    """`requested` ("float32", "bfloat16" or "auto") as the precision to train in: "auto"
    is bfloat16 on a CPU with bf16 units and float32 elsewhere."""
    if requested == "auto":
        return "bfloat16" if (cpu_has_bf16() if has_bf16 is None else has_bf16) else "float32"
    if requested not in PRECISIONS:
        raise ValueError(f"unknown precision {requested!r}; known: auto, {', '.join(PRECISIONS)}")
    return requested
