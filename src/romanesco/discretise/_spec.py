"""Parsing the parameters of a discretiser spec."""

from __future__ import annotations

from romanesco.errors import SpecError

__all__ = ["parse_parameters"]


def parse_parameters(spec: str, body: str, *, positional: str | None = None) -> dict[str, str]:
    """Split ``key=value,...`` into a dict; a lone value without ``=`` is ``positional``.

    >>> parse_parameters("cheap-trees:n=4,k=2", "n=4,k=2")
    {'n': '4', 'k': '2'}
    >>> parse_parameters("uniform:5", "5", positional="n")
    {'n': '5'}
    """
    if not body:
        return {}
    if "=" not in body and positional is not None:
        return {positional: body}
    parameters: dict[str, str] = {}
    for part in body.split(","):
        key, sep, value = part.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise SpecError(
                f"actions parameters must look like key=value, got {part!r} in {spec!r}"
            )
        if key in parameters:
            raise SpecError(f"actions parameter {key} is given twice in {spec!r}")
        parameters[key] = value
    return parameters
