"""The CPU feature check behind `--precision auto`: flags parsed from /proc/cpuinfo texts
of x86 and Arm machines, and the precision each resolves to."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.cpu_features import cpu_flags, cpu_has_bf16, resolve_precision

ZEN4 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: fpu sse2 avx2 avx512f avx512_bf16\n"
ZEN2 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: fpu sse2 avx2 fma\n"
SAPPHIRE = "processor\t: 0\nflags\t\t: avx2 avx512f amx_tile amx_bf16 amx_int8\n"
GRAVITON3 = "processor\t: 0\nFeatures\t: fp asimd sve bf16 i8mm\nCPU implementer\t: 0x41\n"


@pytest.mark.parametrize(
    ("cpuinfo", "has"), [(ZEN4, True), (ZEN2, False), (SAPPHIRE, True), (GRAVITON3, True)]
)
def test_bf16_units_are_read_from_the_flags(tmp_path: Path, cpuinfo: str, has: bool) -> None:
    path = tmp_path / "cpuinfo"
    path.write_text(cpuinfo)
    assert cpu_has_bf16(path) is has
    assert resolve_precision("auto", has) == ("bfloat16" if has else "float32")


def test_flags_are_whole_words_of_the_first_processor() -> None:
    assert cpu_flags("flags : avx512_bf16x\n") == {"avx512_bf16x"}
    assert cpu_flags(ZEN2 + "\nprocessor : 1\nflags : avx512_bf16\n") == cpu_flags(ZEN2)
    assert cpu_flags("model name : no flags here\n") == frozenset()


def test_a_machine_without_cpuinfo_trains_in_float32(tmp_path: Path) -> None:
    assert cpu_has_bf16(tmp_path / "missing") is False


def test_an_explicit_precision_is_kept_and_a_wrong_one_refused() -> None:
    assert resolve_precision("float32", True) == "float32"
    assert resolve_precision("bfloat16", False) == "bfloat16"
    with pytest.raises(ValueError, match="unknown precision"):
        resolve_precision("fp16")
