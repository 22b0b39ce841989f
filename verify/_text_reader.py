"""Read the ``rules`` and ``dot`` exports back.

Both name features as the exporters do: a plain name from the document's
feature list, or ``obs[i]``. A comparison is ``name op number`` with ``op``
one of ``<= < >= > == !=`` and the number read by :func:`float` (correctly
rounded, so the shortest repr reads back to the exact double).

- rules: ``if COND then action = NUMBER`` lines, ``COND`` being ``true`` or
  comparisons joined by ``and``; ``#`` starts a comment. As the file's
  header says, ``x > t`` is the tree's second branch, ``not x <= t``, and
  ``x >= t`` is ``not x < t``: NaN satisfies both.
- dot: ``nI [shape=box|ellipse, label="..."];`` and
  ``nI -> nJ [label="yes"|"no"];`` lines inside ``digraph NAME { }``; the
  root is the node nothing points to.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from romanesco.errors import ExportError

from ._program import Action, All, Choose, Compare, Condition, Not, Operator, Program, Truth

__all__ = ["Rule", "read_dot", "read_rules"]

_NUMBER = r"[-+]?(?:[0-9]+\.?[0-9]*(?:[eE][-+]?[0-9]+)?|\.[0-9]+(?:[eE][-+]?[0-9]+)?|inf|nan)"
_NEGATED: dict[str, Operator] = {">": "<=", ">=": "<"}
_ATOM = re.compile(rf"(\S+) (<=|<|>=|>|==|!=) ({_NUMBER})")


@dataclass(frozen=True, slots=True)
class Rule:
    """``condition`` implies the action is ``action``."""

    condition: Condition
    action: float
    line: int


def _names(features: tuple[str, ...]) -> dict[str, int]:
    plain = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
    taken = {"if", "then", "and", "action", "true", "obs", "yes", "no"}
    table = {name: index for index, name in enumerate(features) if plain.fullmatch(name)}
    return {name: index for name, index in table.items() if name not in taken}


def _feature(token: str, names: dict[str, int], n_features: int, where: str) -> int:
    match = re.fullmatch(r"obs\[([0-9]+)\]", token)
    if match:
        index = int(match.group(1))
    elif token in names:
        index = names[token]
    else:
        raise ExportError(f"{where}: unknown feature {token!r}")
    if index >= n_features:
        raise ExportError(f"{where}: obs[{index}] is beyond the {n_features} features")
    return index


def _atom(
    text: str, names: dict[str, int], n_features: int, where: str, negations: bool
) -> Condition:
    match = _ATOM.fullmatch(text)
    if match is None:
        raise ExportError(f"{where}: a comparison must be 'feature op number', got {text!r}")
    token, op, number = match.groups()
    feature = _feature(token, names, n_features, where)
    if negations and op in _NEGATED:
        return Not(Compare(feature, _NEGATED[op], float(number), "f64"))
    operator: Operator = op  # type: ignore[assignment]
    return Compare(feature, operator, float(number), "f64")


def read_rules(text: str, features: tuple[str, ...]) -> list[Rule]:
    """Parse a ``rules`` export; ``features`` are the document's names."""
    names = _names(features)
    rules: list[Rule] = []
    for number, raw in enumerate(text.split("\n"), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"rules artifact, line {number}"
        match = re.fullmatch(rf"if (.+) then action = ({_NUMBER})", line)
        if match is None:
            raise ExportError(f"{where}: expected 'if ... then action = NUMBER', got {line!r}")
        condition_text, action_text = match.groups()
        condition: Condition
        if condition_text == "true":
            condition = Truth(True)
        else:
            atoms = [
                _atom(part, names, len(features), where, negations=True)
                for part in condition_text.split(" and ")
            ]
            condition = atoms[0] if len(atoms) == 1 else All(tuple(atoms))
        rules.append(Rule(condition, float(action_text), number))
    if not rules:
        raise ExportError("rules artifact holds no rule")
    return rules


def read_dot(text: str, features: tuple[str, ...]) -> Program:
    """Parse a ``dot`` export into a decision program."""
    names = _names(features)
    labels: dict[int, tuple[str, str, int]] = {}
    edges: dict[int, dict[str, int]] = {}
    targets: set[int] = set()
    opened = closed = False
    for number, raw in enumerate(text.split("\n"), start=1):
        line = raw.split("//", 1)[0].strip()
        where = f"dot artifact, line {number}"
        if not line:
            continue
        if re.fullmatch(r"digraph [A-Za-z_][A-Za-z0-9_]* \{", line) and not opened:
            opened = True
            continue
        if line == "}" and opened and not closed:
            closed = True
            continue
        if not opened or closed:
            raise ExportError(f"{where}: text outside 'digraph NAME {{ ... }}'")
        if re.fullmatch(r"node \[[^\]]*\];", line):
            continue
        node = re.fullmatch(r'n([0-9]+) \[shape=(box|ellipse), label="([^"\\]*)"\];', line)
        if node:
            index = int(node.group(1))
            if index in labels:
                raise ExportError(f"{where}: node n{index} is declared twice")
            labels[index] = (node.group(2), node.group(3), number)
            continue
        edge = re.fullmatch(r'n([0-9]+) -> n([0-9]+) \[label="(yes|no)"\];', line)
        if edge:
            parent, child, side = int(edge.group(1)), int(edge.group(2)), edge.group(3)
            if side in edges.setdefault(parent, {}):
                raise ExportError(f"{where}: n{parent} has two '{side}' edges")
            edges[parent][side] = child
            targets.add(child)
            continue
        raise ExportError(f"{where}: unsupported line {line!r}")
    if not closed:
        raise ExportError("dot artifact: 'digraph NAME { ... }' is missing or not closed")
    roots = sorted(set(labels) - targets)
    if len(roots) != 1:
        raise ExportError(f"dot artifact must have exactly one root node, got {len(roots)}")

    def build(index: int, depth: int) -> Program:
        if index not in labels:
            raise ExportError(f"dot artifact: edge to undeclared node n{index}")
        if depth > len(labels):
            raise ExportError("dot artifact: the edges form a cycle")
        shape, label, line = labels[index]
        where = f"dot artifact, line {line}"
        sides = edges.get(index, {})
        if shape == "ellipse":
            if sides:
                raise ExportError(f"{where}: leaf n{index} has outgoing edges")
            if re.fullmatch(_NUMBER, label) is None:
                raise ExportError(f"{where}: a leaf label must be a number, got {label!r}")
            return Action(float(label))
        if set(sides) != {"yes", "no"}:
            raise ExportError(f"{where}: split n{index} needs one 'yes' and one 'no' edge")
        return Choose(
            _atom(label, names, len(features), where, negations=False),
            build(sides["yes"], depth + 1),
            build(sides["no"], depth + 1),
        )

    return build(roots[0], 0)
