"""The C exports on microcontrollers: Cortex-M0 (no FPU) and AVR, real cross compilers.

The bits variant must need no soft-float routine (no undefined symbol at
all); the floating-point variants do, which shows the check can fail. The
MISRA C:2012 findings of cppcheck's addon must be the recorded deviations.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
from pathlib import Path
from types import ModuleType

import pytest

from romanesco.exporters import export

from .strategies import golden_document

TOOLCHAINS = {
    "cortex-m0": ("arm-none-eabi-gcc", ["-mcpu=cortex-m0", "-mthumb"], "arm-none-eabi-nm"),
    "avr": ("avr-gcc", ["-mmcu=atmega328p"], "avr-nm"),
}
FLAGS = ["-std=c99", "-Os", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion"]


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # .ci/run installs the toolchains; a machine without them must not pass
        pytest.fail(f"{name} is not installed")
    return path


def build(target: str, c_type: str, compare: str, folder: Path) -> tuple[int, str, list[str]]:
    """Compile one call of the policy; return (exit code, stderr, undefined symbols)."""
    compiler, machine, nm = TOOLCHAINS[target]
    scalar = {"double": "double", "float": "float"}.get(c_type, "int32_t")
    (folder / "policy.h").write_text(
        str(export(golden_document(), "c", c_type=c_type, c_compare=compare))
    )
    (folder / "call.c").write_text(
        '#include <stdint.h>\n#include "policy.h"\n'
        f"{scalar} call(const {scalar} *obs);\n"
        f"{scalar} call(const {scalar} *obs) {{ return policy(obs); }}\n"
    )
    result = subprocess.run(
        [tool(compiler), *machine, *FLAGS, "-c", "call.c", "-o", "call.o"],
        cwd=folder,
        capture_output=True,
        text=True,
    )
    if result.returncode != 0:
        return result.returncode, result.stderr, []
    listed = subprocess.run(
        [tool(nm), "-u", "call.o"], cwd=folder, capture_output=True, text=True, check=True
    )
    return 0, result.stderr, [line.split()[-1] for line in listed.stdout.splitlines()]


@pytest.mark.parametrize(
    ("target", "c_type"), [("cortex-m0", "double"), ("cortex-m0", "float"), ("avr", "float")]
)
def test_bits_variant_needs_no_soft_float_routine(target: str, c_type: str, tmp_path: Path) -> None:
    code, stderr, undefined = build(target, c_type, "bits", tmp_path)
    assert (code, stderr, undefined) == (0, "", [])
    code, stderr, undefined = build(target, c_type, "fp", tmp_path)
    assert code == 0 and stderr == ""
    # Soft-float comparisons: __aeabi_dcmple, __aeabi_fcmple (ARM), __lesf2, __ltsf2 (AVR).
    assert undefined and all(re.search(r"cmp|le|lt", name) for name in undefined), undefined


@pytest.mark.parametrize("compare", ["fp", "bits"])
def test_double_variants_refuse_avr_where_double_is_32_bits(compare: str, tmp_path: Path) -> None:
    code, stderr, _ = build("avr", "double", compare, tmp_path)
    assert code != 0 and "double is not IEEE 754 binary64" in stderr


def _misra() -> ModuleType:
    path = Path(__file__).parents[2] / "bench" / "misra.py"
    spec = importlib.util.spec_from_file_location("bench_misra", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(("c_type", "compare"), [("double", "fp"), ("float", "bits")])
def test_misra_findings_are_the_recorded_deviations(c_type: str, compare: str) -> None:
    tool("cppcheck")
    misra = _misra()
    found = misra.findings(c_type, compare)
    assert found, "cppcheck's MISRA addon reported nothing: is it running?"
    assert {item.split()[0] for item in found} <= set(misra.DEVIATIONS), found
