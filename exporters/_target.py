"""What every export target provides: the registry's entry type and the export options."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from romanesco.errors import SpecError
from romanesco.tree import TreeDocument

from ._names import check_name
from ._numbers import CType, parse_c_type

__all__ = ["C_COMPARES", "ExportOptions", "Target"]

#: The C comparison modes: floating-point (``fp``) or on IEEE bit patterns (``bits``).
C_COMPARES = ("fp", "bits")


@dataclass(frozen=True, slots=True)
class ExportOptions:
    """Options every target receives.

    Parameters
    ----------
    name : str
        The exported function's name (checked by :func:`check_name`).
    c_type : CType or str
        The C variant: ``double``, ``float`` or ``fixed:Qm.n``.
    c_compare : str
        How the C compares: ``fp`` (floating-point comparisons) or ``bits``
        (integer comparisons of the IEEE bit patterns; ``double`` and
        ``float`` only).

    Raises
    ------
    SpecError
        For a bad name, C type or comparison.
    """

    name: str = "policy"
    c_type: CType = field(default_factory=lambda: CType("double"))
    c_compare: str = "fp"

    def __post_init__(self) -> None:
        check_name(self.name)
        object.__setattr__(self, "c_type", parse_c_type(self.c_type))
        if self.c_compare not in C_COMPARES:
            raise SpecError(f"c_compare must be fp or bits, got {self.c_compare!r}")
        if self.c_compare == "bits" and self.c_type.kind == "fixed":
            raise SpecError(
                "c_compare bits applies to the double and float variants (fixed point "
                f"compares integers already), got c_type {str(self.c_type)!r}"
            )


@dataclass(frozen=True, slots=True)
class Target:
    """One export target: its name, how to render it, and what it produces.

    ``render`` gets a document and options and returns text, or bytes when
    ``binary``. ``c_types`` lists the C variants it accepts; targets that
    are not C accept only ``double``, the default; ``c_compares`` likewise
    lists the comparison modes.
    """

    name: str
    description: str
    suffix: str
    render: Callable[[TreeDocument, ExportOptions], str | bytes]
    binary: bool = False
    c_types: tuple[str, ...] = ("double",)
    c_compares: tuple[str, ...] = ("fp",)
