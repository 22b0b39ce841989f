"""The ``romanesco.tree/1`` JSON document: reading, writing, validation."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from romanesco._atomic import check_member, write_text_atomic
from romanesco.errors import SpecError, TreeFormatError
from romanesco.tree._nodes import (
    MAX_DEPTH,
    Leaf,
    Node,
    Split,
    finite_float_or_none,
    index_or_none,
)

__all__ = ["TREE_FORMAT", "TreeDocument", "dumps_tree", "loads_tree", "read_tree", "write_tree"]

#: The format tag every tree document carries.
TREE_FORMAT = "romanesco.tree/1"

_LEAF_KEYS = ("action",)
_SPLIT_KEYS = ("feature", "threshold", "le", "gt")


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
            index, message = problem
            raise SpecError(f"features[{index}] {message}")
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
        romanesco.errors.TreeFormatError: $.root.action: must be a finite number, got nan
        """
        document = _object(document, "$")
        if "format" not in document:
            raise TreeFormatError(f"$: missing key 'format' (expected {TREE_FORMAT!r})")
        if document["format"] != TREE_FORMAT:
            raise TreeFormatError(
                f"$.format: must be {TREE_FORMAT!r}, got {_show(document['format'])}"
            )
        _expect_keys(document, ("format", "features", "root"), "$", "a tree document")
        features = document["features"]
        if not isinstance(features, list):
            raise TreeFormatError(f"$.features: must be a list of names, got {_show(features)}")
        problem = _names_problem(features)
        if problem is not None:
            index, message = problem
            raise TreeFormatError(f"$.features[{index}]: {message}")
        return cls(_node_from_json(document["root"], "$.root", 0, len(features)), tuple(features))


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
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise TreeFormatError(f"$: must be JSON text, got a syntax error: {error}") from error
    except RecursionError as error:
        raise TreeFormatError(
            f"$: must nest at most {MAX_DEPTH} splits deep, got text nested too deep to parse"
        ) from error
    return TreeDocument.from_json(document)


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
        raise TreeFormatError(f"$: must be UTF-8 text, got {error}") from error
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


def _node_from_json(node: object, path: str, level: int, n_features: int) -> Node:
    node = _object(node, path)
    if "action" in node and "feature" in node:
        raise TreeFormatError(
            f"{path}: must be a leaf ('action') or a split ('feature', ...), got both keys"
        )
    if "action" in node:
        _expect_keys(node, _LEAF_KEYS, path, "a leaf")
        return Leaf(_number(node["action"], f"{path}.action"))
    if "feature" not in node:
        raise TreeFormatError(
            f"{path}: must be a leaf {{'action'}} or a split "
            f"{{'feature', 'threshold', 'le', 'gt'}}, got keys {sorted(node)}"
        )
    _expect_keys(node, _SPLIT_KEYS, path, "a split")
    if level >= MAX_DEPTH:
        raise TreeFormatError(
            f"{path}: tree depth must be <= {MAX_DEPTH}, got a split at depth {level + 1}"
        )
    feature = index_or_none(node["feature"])
    if feature is None or feature >= n_features:
        raise TreeFormatError(
            f"{path}.feature: must be an index into features (0 <= feature < {n_features}), "
            f"got {_show(node['feature'])}"
        )
    return Split(
        feature,
        _number(node["threshold"], f"{path}.threshold"),
        _node_from_json(node["le"], f"{path}.le", level + 1, n_features),
        _node_from_json(node["gt"], f"{path}.gt", level + 1, n_features),
    )


def _object(value: object, path: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise TreeFormatError(f"{path}: must be an object, got {_show(value)}")
    return value


def _expect_keys(node: dict[str, Any], keys: Sequence[str], path: str, what: str) -> None:
    for key in keys:
        if key not in node:
            raise TreeFormatError(f"{path}: missing key {key!r} in {what}")
    for key in node:
        if key not in keys:
            raise TreeFormatError(
                f"{path}: unknown key {key!r} in {what} (expected only {', '.join(keys)})"
            )


def _number(value: object, path: str) -> float:
    number = finite_float_or_none(value)
    if number is None:
        raise TreeFormatError(f"{path}: must be a finite number, got {_show(value)}")
    return number


def _names_problem(names: Sequence[object]) -> tuple[int, str] | None:
    """Return the index and description of the first bad feature name, or None."""
    seen: dict[str, int] = {}
    for index, name in enumerate(names):
        if not isinstance(name, str) or not name:
            return index, f"must be a non-empty string, got {_show(name)}"
        if name in seen:
            return index, f"must be a new name, got {name!r} again (first at index {seen[name]})"
        seen[name] = index
    return None


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
