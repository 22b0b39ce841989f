"""What every export target provides: the registry's entry type and the export options."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from romanesco.tree import TreeDocument

from ._names import check_name
from ._numbers import CType, parse_c_type

__all__ = ["ExportOptions", "Target"]


@dataclass(frozen=True, slots=True)
class ExportOptions:
    """Options every target receives.

    Parameters
    ----------
    name : str
        The exported function's name (checked by :func:`check_name`).
    c_type : CType or str
        The C variant: ``double``, ``float`` or ``fixed:Qm.n``.
    """

    name: str = "policy"
    c_type: CType = field(default_factory=lambda: CType("double"))

    def __post_init__(self) -> None:
        check_name(self.name)
        object.__setattr__(self, "c_type", parse_c_type(self.c_type))


@dataclass(frozen=True, slots=True)
class Target:
    """One export target: its name, how to render it, and what it produces.

    ``render`` gets a document and options and returns text, or bytes when
    ``binary``. ``c_types`` lists the C variants it accepts; targets that
    are not C accept only ``double``, the default.
    """

    name: str
    description: str
    suffix: str
    render: Callable[[TreeDocument, ExportOptions], str | bytes]
    binary: bool = False
    c_types: tuple[str, ...] = ("double",)
