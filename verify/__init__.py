"""Verification: proofs that exports, replays and searches are what they claim.

Installed as :mod:`romanesco.verify`. :func:`check_export` proves with z3
that an export computes exactly the tree's function on its input domain,
then runs the real artifact (compiled C through ctypes, the imported Python
module, z3 on the SMT-LIB) on the tree's boundary points and compares the
results bit for bit.
"""

from .exports import (
    VERIFIABLE_TARGETS,
    Counterexample,
    ExportCheck,
    Outcome,
    check_export,
    check_exports,
)

__all__ = [
    "VERIFIABLE_TARGETS",
    "Counterexample",
    "ExportCheck",
    "Outcome",
    "check_export",
    "check_exports",
]
