"""Golden outputs: one hand-built tree, every target, compared byte for byte.

Regenerate after an intended change with ``ROMANESCO_REGENERATE_GOLDEN=1``
and review the diff.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import pytest

from romanesco.exporters import export

from .strategies import golden_document

GOLDEN = Path(__file__).parent / "golden"

CASES = [
    ("python", "double", "policy.py.txt"),  # not .py: formatters must not touch it
    ("c", "double", "policy_double.h"),
    ("c", "float", "policy_float.h"),
    ("c", "fixed:Q16.16", "policy_q16_16.h"),
    ("c", "double,bits", "policy_double_bits.h"),
    ("c", "float,bits", "policy_float_bits.h"),
    ("c-main", "double", "policy_main.c"),
    ("smtlib", "double", "policy_real.smt2"),
    ("smtlib-fp", "double", "policy_fp.smt2"),
    ("smtlib-rules", "double", "policy_rules.smt2"),
    ("rules", "double", "policy_rules.txt"),
    ("dot", "double", "policy.dot"),
]


@pytest.mark.parametrize(("target", "c_type", "filename"), CASES)
def test_output_matches_the_golden_file(target: str, c_type: str, filename: str) -> None:
    c_type, _, c_compare = c_type.partition(",")
    text = export(golden_document(), target, c_type=c_type, c_compare=c_compare or "fp")
    assert isinstance(text, str)
    path = GOLDEN / filename
    if os.environ.get("ROMANESCO_REGENERATE_GOLDEN") == "1":
        path.write_text(text)
    assert text == path.read_text()


def _png_chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, offset = [], 8
    while offset < len(data):
        (length,) = struct.unpack(">I", data[offset : offset + 4])
        kind = data[offset + 4 : offset + 8]
        body = data[offset + 8 : offset + 8 + length]
        (crc,) = struct.unpack(">I", data[offset + 8 + length : offset + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"bad CRC in chunk {kind!r}"
        chunks.append((kind, body))
        offset += 12 + length
    return chunks


def test_png_is_a_valid_picture_of_sensible_size() -> None:
    data = export(golden_document(), "png")
    assert isinstance(data, bytes)
    chunks = _png_chunks(data)
    assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
    width, height = struct.unpack(">II", chunks[0][1][:8])
    # Five leaves side by side, four rows: wider than tall, and not a thumbnail.
    assert 600 <= width <= 4800 and 250 <= height <= 1000 and width > height
    # Real content: the compressed image is more than a blank canvas.
    assert sum(len(body) for kind, body in chunks if kind == b"IDAT") > 10_000
    assert export(golden_document(), "png") == data  # the same tree gives the same bytes


def test_png_of_a_single_leaf_and_of_a_deep_tree(tmp_path: Path) -> None:
    from romanesco.tree import Leaf, Split, TreeDocument

    deep = Leaf(0.0)
    for level in range(6):
        deep = Split(0, float(level), deep, deep)
    for document in (TreeDocument(Leaf(1.0), ("x",)), TreeDocument(deep, ("x",))):
        data = export(document, "png")
        assert isinstance(data, bytes)
        width, height = struct.unpack(">II", _png_chunks(data)[0][1][:8])
        assert 300 <= width <= 4800 and 200 <= height <= 1000
