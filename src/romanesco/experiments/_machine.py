"""A description of the machine a measurement ran on, for the recorded results."""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

from romanesco import __version__, _compiled

__all__ = ["machine", "machine_text"]


def machine() -> dict[str, Any]:
    """CPU model, core count, platform and the versions that matter to the timings."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "romanesco": __version__,
        # What a fresh process's start-up depends on: Python's bytecode cache written
        # (PYTHONDONTWRITEBYTECODE unset) and the kernels' extensions (ROMANESCO_AOT).
        "bytecode_cache": not sys.dont_write_bytecode,
        "kernel_extensions": _compiled.aot_enabled(),
    }


def machine_text() -> str:
    """:func:`machine` as one Markdown line."""
    return "Machine: " + ", ".join(f"{key} {value}" for key, value in machine().items()) + "."
