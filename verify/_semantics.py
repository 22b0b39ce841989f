"""What the tree means on each export's input domain, in z3 and on concrete points.

This is the reference side of every check, written from the tree IR alone
and independently of the exporters: the C float variant must return
``(float)tree(x)`` for every float ``x`` (widened exactly to float64); the
fixed-point variant must return the Qm.n value nearest to ``tree(q / 2**n)``
for every int32 ``q``; the Real variant must equal the tree on every real.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt
import z3

from romanesco.errors import ExportError
from romanesco.tree import Leaf, Node

from ._domain import Domain, float_of_fraction, z3_value

__all__ = ["Semantics"]


def _leaves(root: Node) -> list[Leaf]:
    return [node for node in root.nodes() if isinstance(node, Leaf)]


@dataclass(frozen=True, slots=True)
class Semantics:
    """An input domain (``f64``, ``f32``, ``i32`` with ``fraction_bits``, or ``real``)."""

    domain: Domain
    fraction_bits: int = 0

    @property
    def output(self) -> Domain:
        """The domain of the action the export returns."""
        return self.domain

    def action(self, action: float) -> float | int | Fraction:
        """The value the export must return for a tree action."""
        if self.domain == "f64":
            return action
        if self.domain == "f32":
            return float_of_fraction(action, "f32")
        if self.domain == "real":
            return Fraction(action)
        value = round(Fraction(action) * 2**self.fraction_bits)
        if not -(2**31) <= value < 2**31:
            raise ExportError(
                f"action {action!r} has no Q{32 - self.fraction_bits}.{self.fraction_bits} value"
            )
        return value

    def inputs(self, count: int) -> list[Any]:
        """Fresh z3 inputs, one per feature."""
        sort = {
            "f64": z3.Float64(),
            "f32": z3.Float32(),
            "i32": z3.BitVecSort(32),
            "real": z3.RealSort(),
        }[self.domain]
        return [z3.Const(f"x{index}", sort) for index in range(count)]

    def as_float64(self, value: Any) -> Any:
        """One input as a float64, exactly: a float widened, an int32 ``q`` itself.

        For fixed point the tree's ``q / 2**n <= t`` is compared as the
        equivalent ``q <= t * 2**n`` (see :meth:`scaled`): both sides exact.
        """
        if self.domain == "f32":
            return z3.fpFPToFP(z3.RNE(), value, z3.Float64())
        if self.domain == "i32":
            return z3.fpSignedToFP(z3.RNE(), value, z3.Float64())  # an int32 fits a double
        return value

    def scaled(self, threshold: float) -> float:
        """The threshold the tree compares ``as_float64`` inputs with: ``t * 2**n`` for Qm.n.

        Scaling a double by a power of two is exact (it can only overflow, to inf,
        which every finite input is below, as it is below the huge ``t``).
        """
        if self.domain != "i32":
            return threshold
        try:
            return math.ldexp(threshold, self.fraction_bits)
        except OverflowError:
            return math.copysign(math.inf, threshold)

    def tree_term(self, root: Node, inputs: list[Any]) -> Any:
        """The z3 term of what the export must return for ``inputs``.

        Raises
        ------
        ExportError
            When a leaf's action has no value in the output domain (see
            :meth:`tree_term_and_gap` for trees where no input reaches it).
        """
        term, gap = self.tree_term_and_gap(root, inputs)
        if not z3.is_false(z3.simplify(gap)):
            self.action(next(leaf.action for leaf in _leaves(root) if not self.holds(leaf)))
        return term

    def holds(self, leaf: Leaf) -> bool:
        """True when the leaf's action has a value in the output domain."""
        try:
            self.action(leaf.action)
        except ExportError:
            return False
        return True

    def tree_term_and_gap(self, root: Node, inputs: list[Any]) -> tuple[Any, Any]:
        """The z3 term of what the export must return, and a Bool true on the inputs
        that reach a leaf whose action has no value in the output domain (fixed point
        only; such a leaf is fine exactly when no input of the domain reaches it).
        """
        values = [self.as_float64(item) for item in inputs]
        cache: dict[float | int | Fraction, Any] = {}
        gaps: list[Any] = []

        def leaf(node: Leaf, path: Any) -> Any:
            if not self.holds(node):
                gaps.append(path)
                return z3_value(0, self.output)
            value = self.action(node.action)
            key = value if not isinstance(value, float) else float.hex(value)
            if key not in cache:
                cache[key] = z3_value(value, self.output)  # type: ignore[index]
            return cache[key]  # type: ignore[index]

        def walk(node: Node, path: Any) -> Any:
            if isinstance(node, Leaf):
                return leaf(node, path)
            x = values[node.feature]
            if self.domain == "real":
                goes_le = x <= z3_value(Fraction(node.threshold), "real")
            else:
                goes_le = z3.fpLEQ(x, z3.FPVal(self.scaled(node.threshold), z3.Float64()))
            return z3.If(
                goes_le,
                walk(node.le, z3.And(path, goes_le)),
                walk(node.gt, z3.And(path, z3.Not(goes_le))),
            )

        term = walk(root, z3.BoolVal(True))
        return term, z3.Or(*gaps) if gaps else z3.BoolVal(False)

    def tree_values(self, root: Node, points: npt.NDArray[Any]) -> npt.NDArray[Any]:
        """What the export must return on each row of ``points`` (the domain's dtype)."""
        if self.domain == "i32":
            as_float = points.astype(np.float64) / 2.0**self.fraction_bits
        else:
            as_float = points.astype(np.float64)
        actions = root.act_batch(as_float) if len(points) else np.empty(0)
        if self.domain in ("f64", "real"):
            return actions
        # Keyed by the exact hex text: a dict of floats would merge -0.0 with 0.0.
        mapped: dict[str, float | int | Fraction] = {}
        for value in actions.tolist():
            mapped.setdefault(value.hex(), self.action(value))
        dtype = np.float32 if self.domain == "f32" else np.int32
        return np.array([mapped[value.hex()] for value in actions.tolist()], dtype=dtype)
