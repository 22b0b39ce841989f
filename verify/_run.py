"""Run exports for real: compile the C with a real compiler and call it through ctypes;
import the Python module and call it.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import platform
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from romanesco.errors import ExportError

from ._domain import Domain

__all__ = [
    "STRICT_FLAGS",
    "available_compilers",
    "ftz_daz_available",
    "imported_python",
    "loaded_c",
    "run_c",
    "run_python",
]

#: The flags the C exports promise to compile under without a warning.
STRICT_FLAGS = (
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Werror",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wcast-qual",
)

_C_TYPES = {"f64": "double", "f32": "float", "i32": "int32_t"}
_NUMPY = {"f64": np.float64, "f32": np.float32, "i32": np.int32}


def available_compilers() -> list[str]:
    """The compilers on PATH among ``gcc`` and ``clang``."""
    return [name for name in ("gcc", "clang") if shutil.which(name)]


def ftz_daz_available() -> bool:
    """True on x86, where MXCSR's flush-to-zero and denormals-are-zero bits can be set."""
    return platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


def run_c(
    text: str,
    name: str,
    input_domain: Domain,
    output_domain: Domain,
    points: npt.NDArray[Any],
    compiler: str,
    *,
    flags: Sequence[str] = ("-O2",),
    ftz_daz: bool = False,
) -> npt.NDArray[Any]:
    """Compile ``text`` (a header defining ``name``) into a shared library; return its outputs.

    The library wraps ``name`` in a loop over the rows of ``points``, built
    with :data:`STRICT_FLAGS` and ``flags``; a compiler error or warning is an
    :class:`ExportError` carrying the compiler's message. A build whose flags
    change the floating-point environment of the process that loads it
    (``-ffast-math`` links ``crtfastmath.o``, which sets flush-to-zero), and a
    run with ``ftz_daz`` (flush-to-zero and denormals-are-zero set by a
    ``-ffast-math`` helper library, as any such library loaded into a process
    does), run in a child process, so this one keeps IEEE arithmetic.
    """
    if ftz_daz or any(flag in _PROCESS_WIDE for flag in flags):
        return _run_isolated(
            text, name, input_domain, output_domain, points, compiler, flags, ftz_daz
        )
    with loaded_c(text, name, input_domain, output_domain, compiler, flags=flags) as batch:
        return batch(points)


# Flags with which gcc links crtfastmath.o, whose constructor sets FTZ/DAZ in the loader.
_PROCESS_WIDE = frozenset({"-ffast-math", "-Ofast", "-funsafe-math-optimizations"})
_FTZ_DAZ_HELPER = """#include <xmmintrin.h>
unsigned int romanesco_set_ftz_daz(void);
unsigned int romanesco_set_ftz_daz(void)
{
    _mm_setcsr(_mm_getcsr() | 0x8040u); /* FTZ (bit 15) and DAZ (bit 6) */
    return _mm_getcsr();
}
"""
_CHILD = """
import ctypes, sys
import numpy as np
library, points_file, outputs_file, output_dtype, helper = sys.argv[1:6]
if helper:
    csr = ctypes.CDLL(helper).romanesco_set_ftz_daz()
    if csr & 0x8040 != 0x8040:
        sys.exit(f"FTZ/DAZ did not stick: MXCSR = {csr:#x}")
points = np.load(points_file)
outputs = np.zeros(len(points), dtype=output_dtype)
function = ctypes.CDLL(library).romanesco_batch
function.restype = None
function.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_void_p]
function(points.ctypes.data, points.shape[0], points.shape[1], outputs.ctypes.data)
np.save(outputs_file, outputs)
"""


def _run_isolated(
    text: str,
    name: str,
    input_domain: Domain,
    output_domain: Domain,
    points: npt.NDArray[Any],
    compiler: str,
    flags: Sequence[str],
    ftz_daz: bool,
) -> npt.NDArray[Any]:
    with tempfile.TemporaryDirectory(prefix="romanesco-c-") as folder:
        directory = Path(folder)
        library = _build(directory, text, name, input_domain, output_domain, compiler, flags)
        helper = ""
        if ftz_daz:
            if not ftz_daz_available():
                raise ExportError(f"FTZ/DAZ runs need x86, not {platform.machine()}")
            (directory / "ftz_daz.c").write_text(_FTZ_DAZ_HELPER)
            command = [compiler, "-O2", "-ffast-math", "-fPIC", "-shared", "ftz_daz.c"]
            command += ["-o", "ftz_daz.so"]
            _compile(command, directory, compiler)
            helper = str(directory / "ftz_daz.so")
        np.save(directory / "points.npy", np.ascontiguousarray(points, _NUMPY[input_domain]))
        result = subprocess.run(
            [
                sys.executable,
                "-c",
                _CHILD,
                str(library),
                str(directory / "points.npy"),
                str(directory / "outputs.npy"),
                np.dtype(_NUMPY[output_domain]).str,
                helper,
            ],
            capture_output=True,
            text=True,
        )
        if result.returncode != 0:
            raise ExportError(f"the C run in a child process failed: {result.stderr.strip()}")
        outputs: npt.NDArray[Any] = np.load(directory / "outputs.npy")
        return outputs


def _build(
    directory: Path,
    text: str,
    name: str,
    input_domain: Domain,
    output_domain: Domain,
    compiler: str,
    flags: Sequence[str],
) -> Path:
    """Write the artifact and its batch wrapper into ``directory`` and build ``run.so``."""
    tin, tout = _C_TYPES[input_domain], _C_TYPES[output_domain]
    (directory / "artifact.h").write_bytes(text.encode("utf-8"))  # the bytes, as checked
    (directory / "run.c").write_text(
        "#include <stddef.h>\n#include <stdint.h>\n"
        '#include "artifact.h"\n'
        f"void romanesco_batch(const {tin} *obs, size_t n, size_t d, {tout} *out);\n"
        f"void romanesco_batch(const {tin} *obs, size_t n, size_t d, {tout} *out)\n"
        "{\n    size_t i;\n"
        f"    for (i = 0; i < n; i++) {{\n        out[i] = {name}(obs + i * d);\n    }}\n}}\n"
    )
    library = directory / "run.so"
    command = [compiler, *STRICT_FLAGS, *flags, "-fPIC", "-shared", "run.c", "-o", str(library)]
    _compile(command, directory, compiler)
    return library


def _compile(command: list[str], directory: Path, compiler: str) -> None:
    result = subprocess.run(command, cwd=directory, capture_output=True, text=True)
    if result.returncode != 0:
        raise ExportError(
            f"{compiler} refused the C artifact ({' '.join(command[1:-4])}):\n"
            f"{result.stderr.strip()}"
        )


@contextlib.contextmanager
def loaded_c(
    text: str,
    name: str,
    input_domain: Domain,
    output_domain: Domain,
    compiler: str,
    *,
    flags: Sequence[str] = ("-O2",),
) -> Iterator[Callable[[npt.NDArray[Any]], npt.NDArray[Any]]]:
    """Compile ``text`` as :func:`run_c` does and yield the batch function, loaded.

    The yielded function maps the rows of a points array to ``name``'s outputs;
    it can be called many times (a replay calls it once per step). The library
    is unloaded on exit. ``flags`` must not change the process's floating-point
    environment (see :func:`run_c`).
    """
    if any(flag in _PROCESS_WIDE for flag in flags):
        raise ExportError(f"{' '.join(flags)} would change this process's arithmetic; use run_c")
    with tempfile.TemporaryDirectory(prefix="romanesco-c-") as folder:
        library = _build(Path(folder), text, name, input_domain, output_domain, compiler, flags)
        handle = ctypes.CDLL(str(library))
        try:
            function = handle.romanesco_batch
            function.restype = None
            function.argtypes = [
                ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_void_p
            ]  # fmt: skip

            def batch(points: npt.NDArray[Any]) -> npt.NDArray[Any]:
                n_rows, width = points.shape
                inputs = np.ascontiguousarray(points, dtype=_NUMPY[input_domain])
                outputs = np.zeros(n_rows, dtype=_NUMPY[output_domain])
                function(inputs.ctypes.data, n_rows, width, outputs.ctypes.data)
                return outputs

            yield batch
        finally:
            _unload(handle)


def _unload(handle: ctypes.CDLL) -> None:
    import _ctypes

    dlclose = getattr(_ctypes, "dlclose", None)
    if dlclose is not None:
        dlclose(handle._handle)


def run_python(
    text: str,
    name: str,
    points: npt.NDArray[Any],
    *,
    scalar: type[np.floating[Any]] | None = None,
) -> list[object]:
    """Import ``text`` as a module and call ``name`` on each row.

    Each row is a list of Python floats, or of NumPy scalars of type
    ``scalar`` (``np.float32``, ``np.float64``). Returns what each call
    returned, unconverted, so a non-float result shows.
    """
    rows: list[list[Any]] = points.tolist()
    if scalar is not None:
        rows = [[scalar(value) for value in row] for row in points.astype(scalar)]
    with imported_python(text, name) as function:
        outputs: list[object] = []
        for row in rows:
            try:
                outputs.append(function(row))
            except Exception as error:
                outputs.append(error)
    return outputs


@contextlib.contextmanager
def imported_python(text: str, name: str) -> Iterator[Callable[..., object]]:
    """Import ``text`` as a module from a temporary file and yield its function ``name``."""
    with tempfile.TemporaryDirectory(prefix="romanesco-py-") as folder:
        path = Path(folder) / "romanesco_artifact.py"
        path.write_bytes(text.encode("utf-8"))  # the bytes, as checked
        spec = importlib.util.spec_from_file_location(f"romanesco_artifact_{id(path)}", path)
        if spec is None or spec.loader is None:  # pragma: no cover - a .py path always has one
            raise ExportError(f"cannot import {path}")
        module = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(module)
        except Exception as error:
            raise ExportError(f"python artifact fails on import: {error!r}") from error
        finally:
            sys.modules.pop(spec.name, None)
        function = getattr(module, name, None)
        if not callable(function):
            raise ExportError(f"python artifact defines no function {name}")
        yield function
