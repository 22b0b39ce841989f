"""Read the ``rules`` and ``dot`` exports back.

Both name features as the exporters do: a plain name from the document's
feature list, or ``obs[i]``. A comparison is ``name op number`` with ``op``
one of ``<= < >= > == !=`` and the number read by :func:`float` (correctly
rounded, so the shortest repr reads back to the exact double).

- rules: ``if COND then action = NUMBER`` lines, ``COND`` being ``true`` or
  comparisons joined by ``and``; ``#`` starts a comment. As the file's
  header says, ``x > t`` is the tree's second branch, ``not x <= t``, and
  ``x >= t`` is ``not x < t``: NaN satisfies both.
- dot: read by a tokenizer of Graphviz's DOT language (``//``, ``/* */`` and
  ``#`` line comments; identifiers, numerals and ``"quoted"`` strings with
  ``\\"`` escapes, line continuations and ``+`` concatenation), so a node's
  identity is Graphviz's: the ID's text, ``"n1"`` being ``n1`` but ``n01``
  another node. The grammar is ``digraph [ID] { STMT* }`` with each
  statement, ``;`` optional, one of ``node [A]`` / ``edge [A]`` /
  ``graph [A]`` with only drawing attributes (font, colour, style),
  ``ID [shape=box|ellipse, label="..."]`` (a node, declared once) or
  ``ID -> ID [label=yes|no]`` (an edge between declared nodes). No
  ``strict``, subgraphs, edge chains, undirected edges, HTML labels or
  backslashes in labels. The root is the node nothing points to.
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


#: Attributes that change how a node or edge is drawn, never what it means.
_DRAWING = frozenset(
    {"fontname", "fontsize", "fontcolor", "color", "fillcolor", "style", "penwidth"}
)
_KEYWORDS = frozenset({"node", "edge", "graph", "digraph", "subgraph", "strict"})
_DOT_TOKEN = re.compile(
    r"""(?P<space>[ \t\r\f\v]+)
    |(?P<newline>\n)
    |(?P<comment>//[^\n]*|/\*.*?\*/)
    |(?P<arrow>->|--)
    |(?P<punct>[{}\[\]=;,+])
    |(?P<quoted>"(?:[^"\\]|\\.|\\\n)*")
    |(?P<html><)
    |(?P<numeral>-?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?))
    |(?P<name>[A-Za-z_\x80-\uffff][A-Za-z_0-9\x80-\uffff]*)
    """,
    re.X | re.S,
)


@dataclass(frozen=True, slots=True)
class _DotToken:
    kind: str  # "id", "keyword" or the punctuation itself
    text: str  # an ID's value (quotes removed, escapes resolved), a keyword in lower case
    line: int


def _dot_tokens(text: str) -> list[_DotToken]:
    """Graphviz's tokens for ``text``; quoted strings joined by ``+`` become one ID."""
    tokens: list[_DotToken] = []
    line, index = 1, 0
    at_line_start = True
    while index < len(text):
        if at_line_start and text.startswith("#", index):  # a preprocessor line: ignored
            end = text.find("\n", index)
            index = len(text) if end < 0 else end
            continue
        match = _DOT_TOKEN.match(text, index)
        where = f"dot artifact, line {line}"
        if match is None:
            raise ExportError(f"{where}: unexpected character {text[index]!r}")
        kind, value = match.lastgroup, match.group(0)
        at_line_start = kind == "newline"
        index = match.end()
        if kind == "html":
            raise ExportError(f"{where}: an HTML string (<...>) is outside the grammar")
        if kind == "quoted":
            resolved = value[1:-1].replace("\\\n", "").replace('\\"', '"')
            if tokens and tokens[-1].kind == "+":
                tokens.pop()
                if not tokens or tokens[-1].kind != "quoted":
                    raise ExportError(f"{where}: '+' joins only quoted strings")
                joined = tokens.pop()
                resolved = joined.text + resolved
            tokens.append(_DotToken("quoted", resolved, line))
        elif kind in ("numeral", "name"):
            if kind == "name" and value.lower() in _KEYWORDS:
                tokens.append(_DotToken("keyword", value.lower(), line))
            else:
                tokens.append(_DotToken("id", value, line))
        elif kind in ("arrow", "punct"):
            tokens.append(_DotToken(value, value, line))
        line += value.count("\n")
    # A quoted string is an ID like any other once joined.
    return [
        _DotToken("id", token.text, token.line) if token.kind == "quoted" else token
        for token in tokens
    ]


class _DotParser:
    """The statements of one ``digraph``: nodes with their attributes, and labelled edges."""

    def __init__(self, tokens: list[_DotToken]) -> None:
        self.tokens = tokens
        self.index = 0
        self.nodes: dict[str, tuple[dict[str, str], int]] = {}
        self.edges: list[tuple[str, str, dict[str, str], int]] = []

    def peek(self) -> _DotToken | None:
        return self.tokens[self.index] if self.index < len(self.tokens) else None

    def take(self, kind: str, what: str) -> _DotToken:
        token = self.peek()
        if token is None or token.kind != kind:
            found = "the end" if token is None else repr(token.text)
            line = token.line if token is not None else self.tokens[-1].line
            raise ExportError(f"dot artifact, line {line}: expected {what}, got {found}")
        self.index += 1
        return token

    def graph(self) -> None:
        first = self.peek()
        if first is not None and first.kind == "keyword" and first.text == "strict":
            raise ExportError(
                f"dot artifact, line {first.line}: a strict graph is outside the grammar"
            )
        opening = self.take("keyword", "'digraph'")
        if opening.text != "digraph":
            raise ExportError(
                f"dot artifact, line {opening.line}: expected 'digraph', got {opening.text!r}"
            )
        token = self.peek()
        if token is not None and token.kind == "id":
            self.index += 1
        self.take("{", "'{'")
        while (token := self.peek()) is not None and token.kind != "}":
            self.statement()
        self.take("}", "'}'")
        if self.peek() is not None:
            extra = self.peek()
            assert extra is not None
            raise ExportError(f"dot artifact, line {extra.line}: text after the graph's '}}'")

    def statement(self) -> None:
        token = self.take_any()
        where = f"dot artifact, line {token.line}"
        if token.kind == "keyword" and token.text in ("node", "edge", "graph"):
            attributes = self.attributes(token.line)
            meaningful = set(attributes) - _DRAWING
            if meaningful:
                raise ExportError(
                    f"{where}: {token.text} defaults may set only drawing attributes, "
                    f"got {sorted(meaningful)}"
                )
        elif token.kind == "keyword":
            raise ExportError(f"{where}: {token.text} is outside the grammar")
        elif token.kind != "id":
            raise ExportError(f"{where}: unexpected {token.text!r}")
        elif (arrow := self.peek()) is not None and arrow.kind in ("->", "--"):
            self.index += 1
            if arrow.kind == "--":
                raise ExportError(f"{where}: an undirected edge (--)")
            child = self.take("id", "a node ID after '->'")
            following = self.peek()
            if following is not None and following.kind in ("->", "--"):
                raise ExportError(f"{where}: an edge chain (a -> b -> c) is outside the grammar")
            self.edges.append((token.text, child.text, self.attributes(token.line), token.line))
        else:
            if token.text in self.nodes:
                raise ExportError(f"{where}: node {token.text} is declared twice")
            self.nodes[token.text] = (self.attributes(token.line), token.line)
        following = self.peek()
        if following is not None and following.kind == ";":
            self.index += 1

    def take_any(self) -> _DotToken:
        token = self.peek()
        assert token is not None
        self.index += 1
        return token

    def attributes(self, line: int) -> dict[str, str]:
        """One ``[a=b, ...]`` list (required), each attribute set once."""
        self.take("[", "an attribute list '['")
        found: dict[str, str] = {}
        while (token := self.peek()) is not None and token.kind != "]":
            key = self.take("id", "an attribute name")
            self.take("=", "'='")
            value = self.take("id", "an attribute value")
            if key.text in found:
                raise ExportError(f"dot artifact, line {key.line}: {key.text} is set twice")
            found[key.text] = value.text
            separator = self.peek()
            if separator is not None and separator.kind in (",", ";"):
                self.index += 1
        self.take("]", "']'")
        return found


def read_dot(text: str, features: tuple[str, ...]) -> Program:
    """Parse a ``dot`` export into a decision program."""
    names = _names(features)
    tokens = _dot_tokens(text)
    if not tokens:
        raise ExportError("dot artifact: 'digraph NAME { ... }' is missing")
    parser = _DotParser(tokens)
    parser.graph()
    labels: dict[str, tuple[str, str, int]] = {}
    for node, (attributes, line) in parser.nodes.items():
        where = f"dot artifact, line {line}"
        extra = set(attributes) - _DRAWING - {"shape", "label"}
        if extra:
            raise ExportError(f"{where}: node {node} sets {sorted(extra)}, outside the grammar")
        shape, label = attributes.get("shape"), attributes.get("label")
        if shape not in ("box", "ellipse") or label is None:
            raise ExportError(f"{where}: node {node} needs shape=box or ellipse and a label")
        if "\\" in label:
            raise ExportError(f"{where}: a backslash in node {node}'s label (a DOT escape)")
        labels[node] = (shape, label, line)
    edges: dict[str, dict[str, str]] = {}
    targets: set[str] = set()
    for parent, child, attributes, line in parser.edges:
        where = f"dot artifact, line {line}"
        side = attributes.get("label")
        if side not in ("yes", "no") or set(attributes) - _DRAWING - {"label"}:
            raise ExportError(f"{where}: an edge needs label=yes or label=no and nothing else")
        for end in (parent, child):
            if end not in labels:
                raise ExportError(
                    f"{where}: the edge {parent} -> {child} names {end}, a node never declared "
                    "(Graphviz would draw it as a node of its own)"
                )
        if side in edges.setdefault(parent, {}):
            raise ExportError(f"{where}: {parent} has two '{side}' edges")
        edges[parent][side] = child
        targets.add(child)
    roots = [node for node in labels if node not in targets]
    if len(roots) != 1:
        raise ExportError(f"dot artifact must have exactly one root node, got {len(roots)}")

    def build(node: str, depth: int) -> Program:
        if depth > len(labels):
            raise ExportError("dot artifact: the edges form a cycle")
        shape, label, line = labels[node]
        where = f"dot artifact, line {line}"
        sides = edges.get(node, {})
        if shape == "ellipse":
            if sides:
                raise ExportError(f"{where}: leaf {node} has outgoing edges")
            if re.fullmatch(_NUMBER, label) is None:
                raise ExportError(f"{where}: a leaf label must be a number, got {label!r}")
            return Action(float(label))
        if set(sides) != {"yes", "no"}:
            raise ExportError(f"{where}: split {node} needs one 'yes' and one 'no' edge")
        return Choose(
            _atom(label, names, len(features), where, negations=False),
            build(sides["yes"], depth + 1),
            build(sides["no"], depth + 1),
        )

    return build(roots[0], 0)
