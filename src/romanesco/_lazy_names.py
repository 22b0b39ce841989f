"""A package's public names imported from their modules when first asked for (PEP 562).

A package whose ``__init__`` imported every module would make each user pay
for all of them: a command that runs one search in one process would import
the block kernel's machinery, the worker processes' and every discretiser.

>>> namespace = {}
>>> getter, _ = lazy_names("romanesco", namespace, {"dumps": "json"})
>>> getter("dumps")(1), "dumps" in namespace
('1', True)
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_names"]


def lazy_names(
    package: str, namespace: dict[str, Any], where: dict[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` whose names ``where`` places.

    ``where`` maps each name to its module: one of the package's own if it
    starts with "_" (``"_api"``), else any (``"romanesco.search"``). A name
    is looked up once, then kept in the package's ``namespace``.
    """

    def getattr_(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        full = f"{package}.{module}" if module.startswith("_") else module
        value = getattr(importlib.import_module(full), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted({*namespace, *where})

    return getattr_, dir_
