"""The romanesco.tree/1 document: bit-exact round trips, refusals with paths, atomic files."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given

from romanesco.errors import SpecError, TreeFormatError
from romanesco.tree import (
    TREE_FORMAT,
    Leaf,
    Node,
    Split,
    TreeDocument,
    dumps_tree,
    loads_tree,
    read_tree,
    write_tree,
)

from .strategies import documents, exactly


def bits(root: Node) -> list[tuple[str, ...]]:
    """Every node in preorder, numbers as float.hex so that -0.0 and 0.0 differ."""
    return [
        ("leaf", node.action.hex())
        if isinstance(node, Leaf)
        else ("split", str(node.feature), node.threshold.hex())
        for node in root.nodes()
    ]


SMALL = TreeDocument(
    Split(1, -0.0, Leaf(0.1), Split(0, 1e-300, Leaf(-0.0), Leaf(1.7976931348623157e308))),
    ("position", "velocity"),
)


@given(documents())
def test_text_round_trip_is_bit_exact(document: TreeDocument) -> None:
    again = loads_tree(dumps_tree(document))
    assert again == document
    assert bits(again.root) == bits(document.root)
    assert again.features == document.features


@given(documents())
def test_object_round_trip_is_bit_exact(document: TreeDocument) -> None:
    again = TreeDocument.from_json(json.loads(json.dumps(document.to_json())))
    assert bits(again.root) == bits(document.root)


def test_negative_zero_survives() -> None:
    again = loads_tree(dumps_tree(SMALL))
    assert bits(again.root) == bits(SMALL.root)
    assert isinstance(again.root, Split)
    assert again.root.threshold.hex() == "-0x0.0p+0"


def test_dumps_golden_text() -> None:
    assert dumps_tree(SMALL) == (
        "{\n"
        '  "format": "romanesco.tree/1",\n'
        '  "features": [\n'
        '    "position",\n'
        '    "velocity"\n'
        "  ],\n"
        '  "root": {\n'
        '    "feature": 1,\n'
        '    "threshold": -0.0,\n'
        '    "le": {\n'
        '      "action": 0.1\n'
        "    },\n"
        '    "gt": {\n'
        '      "feature": 0,\n'
        '      "threshold": 1e-300,\n'
        '      "le": {\n'
        '        "action": -0.0\n'
        "      },\n"
        '      "gt": {\n'
        '        "action": 1.7976931348623157e+308\n'
        "      }\n"
        "    }\n"
        "  }\n"
        "}"
    )


def test_integers_in_json_read_as_floats() -> None:
    document = TreeDocument.from_json(
        {
            "format": TREE_FORMAT,
            "features": ["x"],
            "root": {"feature": 0, "threshold": 1, "le": {"action": -2}, "gt": {"action": 0}},
        }
    )
    assert document.root == Split(0, 1.0, Leaf(-2.0), Leaf(0.0))
    assert isinstance(document.root, Split)
    assert type(document.root.threshold) is float


def test_document_constructor_validates() -> None:
    assert TreeDocument(Leaf(1.0), ["x"]).features == ("x",)  # type: ignore[arg-type]
    with pytest.raises(SpecError, match=exactly("root must be a Leaf or a Split, got 1.0")):
        TreeDocument(1.0, ("x",))  # type: ignore[arg-type]
    with pytest.raises(SpecError, match=exactly("features must be a tuple of names, got 'x'")):
        TreeDocument(Leaf(1.0), "x")  # type: ignore[arg-type]
    with pytest.raises(
        SpecError, match=exactly("features[1] must be a new name, got 'x' again (first at index 0)")
    ):
        TreeDocument(Leaf(1.0), ("x", "x"))
    with pytest.raises(
        SpecError,
        match=exactly("features must name every feature the tree reads (at least 3), got 2"),
    ):
        TreeDocument(Split(2, 0.0, Leaf(0.0), Leaf(1.0)), ("x", "y"))


def test_file_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "tree.json"
    write_tree(SMALL, path)
    assert path.read_text(encoding="utf-8") == dumps_tree(SMALL) + "\n"
    assert bits(read_tree(path).root) == bits(SMALL.root)
    assert bits(read_tree(str(path)).root) == bits(SMALL.root)
    assert sorted(os.listdir(tmp_path)) == ["tree.json"]


def test_rewrite_replaces_the_file_and_leaves_nothing_else(tmp_path: Path) -> None:
    path = tmp_path / "tree.json"
    write_tree(TreeDocument(Leaf(1.0), ("x",)), path)
    write_tree(SMALL, path)
    assert read_tree(path) == SMALL
    assert sorted(os.listdir(tmp_path)) == ["tree.json"]


@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, failing: str
) -> None:
    def fail(*arguments: object) -> None:
        raise OSError("disk full")

    old = tmp_path / "old.json"
    write_tree(TreeDocument(Leaf(1.0), ("x",)), old)
    before = old.read_bytes()
    monkeypatch.setattr(os, failing, fail)
    with pytest.raises(OSError, match="disk full"):
        write_tree(SMALL, old)
    with pytest.raises(OSError, match="disk full"):
        write_tree(SMALL, tmp_path / "new.json")
    assert old.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["old.json"]


def test_read_tree_refuses_a_bad_file(tmp_path: Path) -> None:
    path = tmp_path / "tree.json"
    path.write_text('{"format": "romanesco.tree/0"}', encoding="utf-8")
    with pytest.raises(
        TreeFormatError,
        match=exactly("$.format: expected 'romanesco.tree/1', got 'romanesco.tree/0'"),
    ):
        read_tree(path)


def test_read_tree_refuses_bytes_that_are_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "tree.json"
    path.write_bytes(b'{"format": "\xff"}')
    message = f"tree {str(path)!r}: " + (
        "$: expected UTF-8 text, got 'utf-8' codec can't decode byte 0xff in position 12: "
        "invalid start byte"
    )
    with pytest.raises(TreeFormatError, match=exactly(message)):
        read_tree(path)


def document(root: object, features: object = None) -> dict[str, Any]:
    names = ["x", "y"] if features is None else features
    return {"format": TREE_FORMAT, "features": names, "root": root}


def split(
    feature: object = 0, threshold: object = 0.5, le: object = None, gt: object = None
) -> dict[str, Any]:
    return {
        "feature": feature,
        "threshold": threshold,
        "le": {"action": -1.0} if le is None else le,
        "gt": {"action": 1.0} if gt is None else gt,
    }


def nested(depth: int) -> dict[str, Any]:
    node: dict[str, Any] = {"action": 0.0}
    for _ in range(depth):
        node = split(le=node)
    return node


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ([], "$: expected a romanesco.tree/1 object, got []"),
        ({}, "$.format: expected 'romanesco.tree/1', got no such key"),
        (
            {"format": "romanesco.tree/2"},
            "$.format: expected 'romanesco.tree/1', got 'romanesco.tree/2'",
        ),
        ({"format": None}, "$.format: expected 'romanesco.tree/1', got None"),
        (
            {"format": TREE_FORMAT, "root": {"action": 1.0}},
            "$: expected the key 'features', got an object without it",
        ),
        (
            {"format": TREE_FORMAT, "features": []},
            "$: expected the key 'root', got an object without it",
        ),
        (
            {**document({"action": 1.0}), "comment": "hi"},
            "$: expected only the keys format, features, root, got the key 'comment'",
        ),
        (document({"action": 1.0}, "xy"), "$.features: expected a list, got 'xy'"),
        (document({"action": 1.0}, ["x", 3]), "$.features[1]: expected a string, got 3"),
        (
            document({"action": 1.0}, ["x", ""]),
            "$.features[1]: expected a non-empty string, got ''",
        ),
        (
            document({"action": 1.0}, ["x", "y", "x"]),
            "$.features[2]: expected a new name, got 'x' again (first at index 0)",
        ),
        (
            document(1.0),
            "$.root: expected a leaf {action} or a split {feature, threshold, le, gt}, got 1.0",
        ),
        (
            document(split(le=[1])),
            "$.root.le: expected a leaf {action} or a split {feature, threshold, le, gt}, got [1]",
        ),
        (
            document({"action": 1.0, "note": "x"}),
            "$.root: expected only the keys action, got the key 'note'",
        ),
        (
            document({"action": 1.0, **split()}),
            "$.root: expected only the keys feature, threshold, le, gt, got the key 'action'",
        ),
        (
            document({"threshold": 0.5}),
            "$.root: expected the key 'feature', got an object without it",
        ),
        (
            document({"feature": 0, "threshold": 0.5, "le": {"action": 0.0}}),
            "$.root: expected the key 'gt', got an object without it",
        ),
        (
            document({**split(), "depth": 1}),
            "$.root: expected only the keys feature, threshold, le, gt, got the key 'depth'",
        ),
        (document({"action": math.nan}), "$.root.action: expected a finite number, got nan"),
        (
            document(split(gt=split(threshold=math.inf))),
            "$.root.gt.threshold: expected a finite number, got inf",
        ),
        (
            document(split(le=split(threshold=-math.inf))),
            "$.root.le.threshold: expected a finite number, got -inf",
        ),
        (document({"action": "1.0"}), "$.root.action: expected a finite number, got '1.0'"),
        (document({"action": True}), "$.root.action: expected a finite number, got True"),
        (document({"action": None}), "$.root.action: expected a finite number, got None"),
        (document(split(threshold=[0.5])), "$.root.threshold: expected a finite number, got [0.5]"),
        (
            document(split(feature=2)),
            "$.root.feature: expected an index into features (0 <= feature < 2), got 2",
        ),
        (
            document(split(gt=split(feature=-1))),
            "$.root.gt.feature: expected an integer >= 0, got -1",
        ),
        (
            document(split(feature=True)),
            "$.root.feature: expected an integer >= 0, got True",
        ),
        (
            document(split(feature=1.0)),
            "$.root.feature: expected an integer >= 0, got 1.0",
        ),
        (
            document(split(), []),
            "$.root.feature: expected an index into features (0 <= feature < 0), got 0",
        ),
        (
            document(nested(65)),
            "$.root" + ".le" * 64 + ": expected a tree at most 64 deep, got a split at depth 65",
        ),
    ],
)
def test_bad_documents_are_refused_with_their_path(bad: object, message: str) -> None:
    with pytest.raises(TreeFormatError, match=exactly(message)):
        TreeDocument.from_json(bad)


def test_the_deepest_allowed_tree_reads() -> None:
    assert TreeDocument.from_json(document(nested(64))).root.depth == 64


HUGE = "1" + "0" * 400


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "",
            "$: expected JSON text, got a syntax error: Expecting value: line 1 column 1 (char 0)",
        ),
        ("[" * 100_000, "$: expected JSON text, got text nested too deep to parse"),
        (
            '{"format": "romanesco.tree/1", "features": [], "root": {"action": NaN}}',
            "$.root.action: expected a finite number, got nan",
        ),
        (
            '{"format": "romanesco.tree/1", "features": [], "root": {"action": -Infinity}}',
            "$.root.action: expected a finite number, got -inf",
        ),
        (
            '{"format": "romanesco.tree/1", "features": [], "root": {"action": 1e400}}',
            "$.root.action: expected a finite number, got inf",
        ),
        (
            '{"format": "romanesco.tree/1", "features": [], "root": {"action": ' + HUGE + "}}",
            "$.root.action: expected a finite number, got " + HUGE[:57] + "...",
        ),
    ],
)
def test_bad_text_is_refused_with_its_path(text: str, message: str) -> None:
    with pytest.raises(TreeFormatError, match=exactly(message)):
        loads_tree(text)
