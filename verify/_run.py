"""Run exports for real: compile the C with a real compiler and call it through ctypes;
import the Python module and call it.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from romanesco.errors import ExportError

from ._domain import Domain

__all__ = [
    "STRICT_FLAGS",
    "available_compilers",
    "imported_python",
    "loaded_c",
    "run_c",
    "run_python",
]

#: The flags the C exports promise to compile under without a warning.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion")

_C_TYPES = {"f64": "double", "f32": "float", "i32": "int32_t"}
_NUMPY = {"f64": np.float64, "f32": np.float32, "i32": np.int32}


def available_compilers() -> list[str]:
    """The compilers on PATH among ``gcc`` and ``clang``."""
    return [name for name in ("gcc", "clang") if shutil.which(name)]


def run_c(
    text: str,
    name: str,
    input_domain: Domain,
    output_domain: Domain,
    points: npt.NDArray[Any],
    compiler: str,
) -> npt.NDArray[Any]:
    """Compile ``text`` (a header defining ``name``) into a shared library; return its outputs.

    The library wraps ``name`` in a loop over the rows of ``points``, built
    with :data:`STRICT_FLAGS` and ``-O2``; a compiler error or warning is an
    :class:`ExportError` carrying the compiler's message.
    """
    with loaded_c(text, name, input_domain, output_domain, compiler) as batch:
        return batch(points)


@contextlib.contextmanager
def loaded_c(
    text: str, name: str, input_domain: Domain, output_domain: Domain, compiler: str
) -> Iterator[Callable[[npt.NDArray[Any]], npt.NDArray[Any]]]:
    """Compile ``text`` as :func:`run_c` does and yield the batch function, loaded.

    The yielded function maps the rows of a points array to ``name``'s outputs;
    it can be called many times (a replay calls it once per step). The library
    is unloaded on exit.
    """
    tin, tout = _C_TYPES[input_domain], _C_TYPES[output_domain]
    with tempfile.TemporaryDirectory(prefix="romanesco-c-") as folder:
        directory = Path(folder)
        (directory / "artifact.h").write_text(text)
        (directory / "run.c").write_text(
            "#include <stddef.h>\n#include <stdint.h>\n"
            '#include "artifact.h"\n'
            f"void romanesco_batch(const {tin} *obs, size_t n, size_t d, {tout} *out);\n"
            f"void romanesco_batch(const {tin} *obs, size_t n, size_t d, {tout} *out)\n"
            "{\n    size_t i;\n"
            f"    for (i = 0; i < n; i++) {{\n        out[i] = {name}(obs + i * d);\n    }}\n}}\n"
        )
        library = directory / "run.so"
        command = [compiler, *STRICT_FLAGS, "-O2", "-fPIC", "-shared", "run.c", "-o", str(library)]
        result = subprocess.run(command, cwd=directory, capture_output=True, text=True)
        if result.returncode != 0:
            raise ExportError(
                f"{compiler} refused the C artifact ({' '.join(STRICT_FLAGS)}):\n"
                f"{result.stderr.strip()}"
            )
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


def run_python(text: str, name: str, points: npt.NDArray[np.float64]) -> list[object]:
    """Import ``text`` as a module and call ``name`` on each row (as a list of floats).

    Returns what each call returned, unconverted, so a non-float result shows.
    """
    with imported_python(text, name) as function:
        outputs: list[object] = []
        for row in points.tolist():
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
        path.write_text(text)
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
