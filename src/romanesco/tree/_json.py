"""The ``romanesco.tree/1`` JSON document: reading, writing, validation."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from romanesco._atomic import check_member, write_text_atomic
from romanesco._documents import (
    AnyOf,
    Array,
    Document,
    Integer,
    Number,
    Object,
    Reader,
    Ref,
    Schema,
    Text,
    check_format,
    parse,
    show,
)
from romanesco.errors import SpecError, TreeFormatError
from romanesco.tree._nodes import (
    MAX_DEPTH,
    Leaf,
    Node,
    Split,
)

__all__ = ["TREE_FORMAT", "TreeDocument", "dumps_tree", "loads_tree", "read_tree", "write_tree"]

#: The format tag every tree document carries.
TREE_FORMAT = "romanesco.tree/1"


def _node() -> Schema:
    leaf = Object({"action": Number()})
    split = Object({"feature": Integer(minimum=0), "threshold": Number(), "le": _NODE, "gt": _NODE})
    return AnyOf((leaf, split), "a leaf {action} or a split {feature, threshold, le, gt}")


_NODE = Ref("node", _node)

#: The shape of ``romanesco.tree/1`` (see :mod:`romanesco._documents`).
TREE_DOCUMENT = Document(
    TREE_FORMAT,
    Object({"format": Text((TREE_FORMAT,)), "features": Array(Text()), "root": _NODE}),
    "A decision tree: the names of the features it reads and its nodes. A leaf holds an "
    "action; a split sends an observation obs to le when obs[feature] <= threshold, else "
    "to gt. features are distinct non-empty names, feature is an index into them, and the "
    f"tree is at most {MAX_DEPTH} splits deep. Numbers are JSON numbers written with "
    "Python's repr, which reads back to the same float64 (-0.0 included).",
    (_NODE,),
)


@dataclass(frozen=True, slots=True)
class TreeDocument:
    """A tree together with the names of the features it reads.

    Parameters
    ----------
    root : Node
        The tree.
    features : tuple of str
        Distinct non-empty names; ``features[i]`` names ``obs[i]``. There must
        be a name for every feature index the tree reads.

    Examples
    --------
    >>> document = TreeDocument(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)), ("position", "velocity"))
    >>> TreeDocument.from_json(document.to_json()) == document
    True
    """

    root: Node
    features: tuple[str, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.root, Leaf | Split):
            raise SpecError(f"root must be a Leaf or a Split, got {self.root!r}")
        if not isinstance(self.features, tuple | list):
            raise SpecError(f"features must be a tuple of names, got {self.features!r}")
        problem = _names_problem(self.features)
        if problem is not None:
            index, what, got = problem
            raise SpecError(f"features[{index}] must be {what}, got {got}")
        if self.root.n_features_required > len(self.features):
            raise SpecError(
                f"features must name every feature the tree reads "
                f"(at least {self.root.n_features_required}), got {len(self.features)}"
            )
        object.__setattr__(self, "features", tuple(self.features))

    def to_json(self) -> dict[str, Any]:
        """Return the document as JSON-ready Python objects (dicts, lists, floats).

        Examples
        --------
        >>> TreeDocument(Leaf(0.5), ("x",)).to_json()
        {'format': 'romanesco.tree/1', 'features': ['x'], 'root': {'action': 0.5}}
        """
        return {
            "format": TREE_FORMAT,
            "features": list(self.features),
            "root": _node_to_json(self.root),
        }

    @classmethod
    def from_json(cls, document: object) -> TreeDocument:
        """Build a document from parsed JSON, refusing anything not ``romanesco.tree/1``.

        Raises
        ------
        TreeFormatError
            With the JSON path of the offending value first in the message.

        Examples
        --------
        >>> TreeDocument.from_json({"format": "romanesco.tree/1", "features": ["x"],
        ...                         "root": {"action": 1}})
        TreeDocument(root=Leaf(action=1.0), features=('x',))
        >>> TreeDocument.from_json({"format": "romanesco.tree/1", "features": ["x"],
        ...                         "root": {"action": float("nan")}})
        Traceback (most recent call last):
        ...
        romanesco.errors.TreeFormatError: $.root.action: expected a finite number, got nan
        """
        reader = Reader(TreeFormatError, "")
        check_format(reader, document, TREE_FORMAT)
        data = reader.check(TREE_DOCUMENT.root, document)
        features = data["features"]
        problem = _names_problem(features)
        if problem is not None:
            index, what, got = problem
            raise reader.expected(f"$.features[{index}]", what, got)
        return cls(
            _node_from_json(reader, data["root"], "$.root", 0, len(features)), tuple(features)
        )


def dumps_tree(document: TreeDocument) -> str:
    """Return the JSON text of ``document``, indented, numbers written repr-exact.

    Examples
    --------
    >>> print(dumps_tree(TreeDocument(Leaf(-0.0), ("x",))))
    {
      "format": "romanesco.tree/1",
      "features": [
        "x"
      ],
      "root": {
        "action": -0.0
      }
    }
    """
    # json writes floats with repr, the shortest text that reads back to the same float64.
    return json.dumps(document.to_json(), indent=2, allow_nan=False)


def loads_tree(text: str) -> TreeDocument:
    """Parse JSON text into a :class:`TreeDocument`.

    Raises
    ------
    TreeFormatError
        If the text is not JSON or not a valid ``romanesco.tree/1`` document.

    Examples
    --------
    >>> loads_tree('{"format": "romanesco.tree/1", "features": ["x"], "root": {"action": 2}}').root
    Leaf(action=2.0)
    """
    return TreeDocument.from_json(parse(text, Reader(TreeFormatError, "")))


def write_tree(document: TreeDocument, path: str | os.PathLike[str]) -> None:
    """Write ``document`` as JSON to ``path``, atomically.

    The text goes to a temporary file in the same directory, which then
    replaces ``path`` in one step: a reader sees the old file or the new one,
    never a partial one, and a failed write leaves no temporary file behind.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tree.json"
    >>> write_tree(TreeDocument(Leaf(1.0), ("x",)), path)
    >>> read_tree(path).root
    Leaf(action=1.0)
    """
    write_text_atomic(path, dumps_tree(document) + "\n")


def read_tree(path: str | os.PathLike[str]) -> TreeDocument:
    """Read a :class:`TreeDocument` from a JSON file written by :func:`write_tree`.

    Raises
    ------
    TreeFormatError
        If the file is not UTF-8 text holding a valid ``romanesco.tree/1`` document.
    """
    data = Path(path).read_bytes()
    check_member(path, data)  # a result folder's file must be the one its manifest lists
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        reader = Reader(TreeFormatError, f"tree {str(path)!r}")
        raise reader.expected("$", "UTF-8 text", str(error)) from None
    return loads_tree(text)


def _node_to_json(node: Node) -> dict[str, Any]:
    if isinstance(node, Leaf):
        return {"action": node.action}
    return {
        "feature": node.feature,
        "threshold": node.threshold,
        "le": _node_to_json(node.le),
        "gt": _node_to_json(node.gt),
    }


def _node_from_json(reader: Reader, node: dict[str, Any], path: str, level: int, n: int) -> Node:
    # The shape is TREE_DOCUMENT's already; what remains is what a JSON Schema cannot say.
    if "action" in node:
        return Leaf(float(node["action"]))
    if level >= MAX_DEPTH:
        raise reader.expected(
            path, f"a tree at most {MAX_DEPTH} deep", f"a split at depth {level + 1}"
        )
    if node["feature"] >= n:
        raise reader.expected(
            f"{path}.feature", f"an index into features (0 <= feature < {n})", show(node["feature"])
        )
    return Split(
        node["feature"],
        float(node["threshold"]),
        _node_from_json(reader, node["le"], f"{path}.le", level + 1, n),
        _node_from_json(reader, node["gt"], f"{path}.gt", level + 1, n),
    )


def _names_problem(names: Sequence[object]) -> tuple[int, str, str] | None:
    """The index of the first bad feature name, what it must be and what it is; or None."""
    seen: dict[str, int] = {}
    for index, name in enumerate(names):
        if not isinstance(name, str) or not name:
            return index, "a non-empty string", show(name)
        if name in seen:
            return index, "a new name", f"{name!r} again (first at index {seen[name]})"
        seen[name] = index
    return None
