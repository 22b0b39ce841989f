"""Reading romanesco's JSON documents strictly: the format tag, then typed fields by JSON path.

Every document romanesco writes (``romanesco.result/1``, checkpoints, ...)
is read through a :class:`Reader`: :func:`load` reads the file (UTF-8
JSON) and checks its ``format``; the getters check one value each and
raise the document's own :class:`~romanesco.errors.RomanescoError`
subclass, the message starting with the file (when there is one) and the
JSON path of the value. Nothing is coerced: ``1.5`` is not an integer,
``"999"`` is not a number, ``true`` is neither.

Examples
--------
>>> from romanesco.errors import ResultFormatError
>>> reader = Reader(ResultFormatError, "result")
>>> data = reader.fields({"horizon": 200, "env": "x"}, "$", required=("horizon", "env"))
>>> reader.integer(data["horizon"], "$.horizon", minimum=0)
200
>>> reader.integer(1.5, "$.horizon")
Traceback (most recent call last):
...
romanesco.errors.ResultFormatError: result: $.horizon: must be an integer, got 1.5
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from romanesco._atomic import check_member
from romanesco.errors import RomanescoError

__all__ = ["Reader", "check_format", "load", "show"]


def show(value: object) -> str:
    """``repr(value)``, cut to 60 characters for messages.

    >>> show("ab"), len(show("x" * 100))
    ("'ab'", 60)
    """
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass(frozen=True, slots=True)
class Reader:
    """Typed getters over parsed JSON; each failure is an ``error`` naming ``name`` and the path.

    ``name`` says what is read (``"result 'out/result.json'"``); it starts
    every message.
    """

    error: type[RomanescoError]
    name: str

    def fail(self, path: str, message: str) -> RomanescoError:
        """The error to raise: ``NAME: PATH: MESSAGE``."""
        return self.error(f"{self.name}: {path}: {message}")

    def fields(
        self,
        value: object,
        path: str,
        *,
        required: Sequence[str],
        optional: Sequence[str] = (),
    ) -> dict[str, Any]:
        """``value`` as an object with the ``required`` keys and no others but ``optional``."""
        if not isinstance(value, dict):
            raise self.fail(path, f"must be an object, got {show(value)}")
        for key in required:
            if key not in value:
                raise self.fail(path, f"missing key {key!r}")
        allowed = (*required, *optional)
        for key in value:
            if key not in allowed:
                raise self.fail(
                    path, f"unknown key {show(key)} (expected only {', '.join(allowed)})"
                )
        return value

    def integer(self, value: object, path: str, *, minimum: int | None = None) -> int:
        """A JSON integer (not a boolean, not ``1.0``), at least ``minimum``."""
        # bool is an int in Python; a count must not be true or false.
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(path, f"must be an integer, got {show(value)}")
        if minimum is not None and value < minimum:
            raise self.fail(path, f"must be >= {minimum}, got {value}")
        return value

    def number(self, value: object, path: str) -> float:
        """A finite JSON number (integer or float, not a boolean), as a float."""
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.fail(path, f"must be a number, got {show(value)}")
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(path, f"must be a finite number, got {show(value)}")
        return number

    def number_or_nonfinite(self, value: object, path: str) -> float:
        """A finite number, or one of the strings ``"nan"``, ``"inf"``, ``"-inf"``.

        JSON has no NaN or infinities; romanesco writes them as these strings.
        """
        if isinstance(value, str) and value in ("nan", "inf", "-inf"):
            return float(value)
        if isinstance(value, str):
            raise self.fail(path, f"must be a number, 'nan', 'inf' or '-inf', got {show(value)}")
        return self.number(value, path)

    def string(self, value: object, path: str) -> str:
        """A JSON string."""
        if not isinstance(value, str):
            raise self.fail(path, f"must be a string, got {show(value)}")
        return value

    def optional_string(self, value: object, path: str) -> str | None:
        """A JSON string or null."""
        return None if value is None else self.string(value, path)

    def boolean(self, value: object, path: str) -> bool:
        """``true`` or ``false``."""
        if not isinstance(value, bool):
            raise self.fail(path, f"must be true or false, got {show(value)}")
        return value

    def array(self, value: object, path: str, *, non_empty: bool = False) -> list[Any]:
        """A JSON array (non-empty if asked)."""
        if not isinstance(value, list):
            raise self.fail(path, f"must be a list, got {show(value)}")
        if non_empty and not value:
            raise self.fail(path, "must not be empty")
        return value

    def numbers(self, value: object, path: str) -> tuple[float, ...]:
        """A list of finite numbers."""
        items = self.array(value, path)
        return tuple(self.number(item, f"{path}[{i}]") for i, item in enumerate(items))


def load(
    path: str | os.PathLike[str], format: str, error: type[RomanescoError], what: str
) -> tuple[Reader, dict[str, Any]]:
    """Read the JSON document at ``path`` and check that its ``format`` is ``format``.

    Returns the reader (named ``what`` and the path) and the document's top
    object. A missing or unreadable file, text that is not UTF-8 JSON, or
    another format all raise ``error``.
    """
    reader = Reader(error, f"{what} {str(path)!r}")
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as failure:
        raise error(f"{reader.name} cannot be read: {failure.strerror}") from None
    except UnicodeDecodeError as failure:
        raise reader.fail("$", f"must be UTF-8 text, got {failure}") from None
    check_member(path)  # a result folder's file must be the one its manifest lists
    try:
        data = json.loads(text)
    except json.JSONDecodeError as failure:
        raise reader.fail("$", f"must be JSON text, got a syntax error: {failure}") from None
    except RecursionError:
        raise reader.fail("$", "must be JSON text, got text nested too deep to parse") from None
    return reader, check_format(reader, data, format)


def check_format(reader: Reader, data: object, format: str) -> dict[str, Any]:
    """``data`` as an object whose ``format`` is ``format``."""
    if not isinstance(data, dict):
        raise reader.fail("$", f"must be an object, got {show(data)}")
    if "format" not in data:
        raise reader.fail("$", f"missing key 'format' (expected {format!r})")
    if data["format"] != format:
        raise reader.fail("$.format", f"must be {format!r}, got {show(data['format'])}")
    return data
