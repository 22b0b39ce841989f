"""Exporters: the tree IR as Python, C, SMT-LIB, rules and pictures.

Installed as :mod:`romanesco.exporters`. Each target is a walk over the IR
(:mod:`romanesco.exporters._walk`) plus a syntax table for its language, in
a module of its own; :data:`EXPORTERS` maps each target's name to it. Every
export computes exactly the tree's function on its input domain, which
:mod:`romanesco.verify` proves.

Examples
--------
>>> from romanesco.exporters import export
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("velocity",))
>>> print(export(document, "rules").splitlines()[-1])
if velocity > 0.1 then action = 1.0
>>> print(export(document, "smtlib").splitlines()[-4])
  (ite (<= obs_0 (/ 3602879701896397 36028797018963968))  ; 'velocity' <= 0.1
"""

from __future__ import annotations

from romanesco.errors import SpecError
from romanesco.tree import TreeDocument

from . import (
    c,
    c_main,
    dot,
    png,
    python,
    rules,
    smtlib,
    smtlib_fp,
    smtlib_rules,
)
from ._names import check_name
from ._numbers import (
    CType,
    FixedThreshold,
    Float32Threshold,
    c_hex,
    fixed_action,
    fixed_threshold,
    float32_action,
    float32_threshold,
    parse_c_type,
)
from ._target import C_COMPARES, ExportOptions, Target
from .c import GUARD_CONDITIONS, bits_prelude, constant_probe

__all__ = [
    "C_COMPARES",
    "EXPORTERS",
    "GUARD_CONDITIONS",
    "CType",
    "ExportOptions",
    "FixedThreshold",
    "Float32Threshold",
    "Target",
    "bits_prelude",
    "c_hex",
    "check_name",
    "constant_probe",
    "export",
    "fixed_action",
    "fixed_threshold",
    "float32_action",
    "float32_threshold",
    "parse_c_type",
]

#: Every export target by name; the command line's ``--to`` choices.
EXPORTERS: dict[str, Target] = {
    target.name: target
    for target in (
        python.TARGET,
        c.TARGET,
        c_main.TARGET,
        smtlib.TARGET,
        smtlib_fp.TARGET,
        smtlib_rules.TARGET,
        rules.TARGET,
        dot.TARGET,
        png.TARGET,
    )
}


def export(
    document: TreeDocument,
    to: str,
    *,
    name: str = "policy",
    c_type: str | CType = "double",
    c_compare: str = "fp",
) -> str | bytes:
    """Export ``document`` to the target ``to``; bytes for ``png``, text otherwise.

    Parameters
    ----------
    document : TreeDocument
        The tree and its feature names.
    to : str
        A key of :data:`EXPORTERS`.
    name : str
        The function's name, a C and Python identifier.
    c_type : str or CType
        ``double``, ``float`` or ``fixed:Qm.n``; only the C targets take
        anything but ``double``.
    c_compare : str
        ``fp`` or ``bits`` (the C targets' integer compare of IEEE bit patterns).

    Raises
    ------
    SpecError
        For an unknown target, a bad name or a C type the target does not take.
    ExportError
        When the target cannot hold the tree exactly (an action beyond the
        fixed-point range).
    """
    if to not in EXPORTERS:
        raise SpecError(f"to must be one of {', '.join(EXPORTERS)}, got {to!r}")
    target = EXPORTERS[to]
    options = ExportOptions(name=name, c_type=parse_c_type(c_type), c_compare=c_compare)
    if options.c_type.kind not in target.c_types:
        raise SpecError(
            f"c_type applies only to the C targets (c, c-main); "
            f"{to} takes only double, got {str(options.c_type)!r}"
        )
    if options.c_compare not in target.c_compares:
        raise SpecError(
            f"c_compare applies only to the C targets (c, c-main); "
            f"{to} takes only fp, got {options.c_compare!r}"
        )
    return target.render(document, options)
