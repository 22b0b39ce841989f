"""Export equivalence: prove with z3 that each artifact computes the tree, then run it.

For every target the artifact is read back (Python with :mod:`ast`, C with
pycparser, SMT-LIB with z3's parser, rules and DOT with their own small
grammars; each reader accepts exactly its documented grammar and anything
else is "cannot check") and z3 searches for an input on which it differs
from the tree:

==============  =================================================================
python, c       float64 inputs, NaN going to ``gt``; bit-level equality of the
(double),       result (``-0.0`` differs from ``0.0``)
smtlib-fp, dot
c (double,      every 64-bit (32-bit) input pattern, every NaN among them; the
bits), c        returned bit pattern must be the tree's (float) action's
(float, bits)
c (float)       float32 inputs; the result must be ``(float)`` of the tree's action
c (fixed:Qm.n)  int32 inputs ``q`` meaning ``q / 2**n``; the result must be the
                nearest Qm.n value of the tree's action on ``q / 2**n``
smtlib          every real input (so every finite double)
smtlib-rules,   for every float64 input some rule applies, and every rule that
rules           applies gives the tree's action
==============  =================================================================

The differential run then evaluates the real artifact on the boundary points
of :func:`~romanesco.verify._points.boundary_points`: the C compiled by gcc
and clang (strict flags, ``-O2``) and called through ctypes (the bits
variant also built with ``-O3 -ffast-math``, and run with flush-to-zero and
denormals-are-zero set, each in a child process), the Python module
imported and called with floats, NumPy float64 and NumPy float32 scalars,
the SMT-LIB evaluated by z3, the rules and DOT by their readers. Results are
compared bit for bit with :meth:`Node.act_batch`.

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> from romanesco.verify import check_export
>>> document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("velocity",))
>>> check = check_export(document, "smtlib-fp", differential=False)
>>> check.proof.ok, check.proof.detail
(True, 'proved')
"""

from __future__ import annotations

import io
import re
import time
import tokenize
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt
import z3

from romanesco.errors import ExportError, SpecError
from romanesco.exporters import (
    EXPORTERS,
    GUARD_CONDITIONS,
    CType,
    ExportOptions,
    export,
    parse_c_type,
)
from romanesco.exporters.c import c_input_count, variant_label
from romanesco.tree import TreeDocument

from ._c_reader import CPolicy, read_c
from ._domain import Domain, value_of, z3_value
from ._points import boundary_points
from ._program import (
    Action,
    Condition,
    Program,
    condition_term,
    evaluate,
    features_read,
    holds,
    program_term,
)
from ._python_reader import read_python
from ._run import available_compilers, ftz_daz_available, run_c, run_python
from ._semantics import Semantics
from ._smt_reader import read_smt_function, read_smt_rules
from ._text_reader import read_dot, read_rules

__all__ = [
    "VERIFIABLE_TARGETS",
    "Counterexample",
    "ExportCheck",
    "Outcome",
    "artifact_text",
    "check_export",
    "check_exports",
]

#: Targets whose artifacts are read back and checked (png is a picture; c-main calls c).
VERIFIABLE_TARGETS = ("python", "c", "smtlib", "smtlib-fp", "smtlib-rules", "rules", "dot")

_TOO_DEEP = "the artifact nests deeper than the reader follows (Python's recursion limit)"
# z3 evaluates SMT-LIB terms one point at a time, so those runs take fewer points.
_SMT_POINTS = 256


@dataclass(frozen=True, slots=True)
class Counterexample:
    """An input on which the artifact and the tree disagree, shown exactly."""

    inputs: tuple[str, ...]
    artifact: str
    tree: str

    def __str__(self) -> str:
        observation = ", ".join(self.inputs)
        return f"obs = [{observation}]: the artifact gives {self.artifact}, the tree {self.tree}"


@dataclass(frozen=True, slots=True)
class Outcome:
    """One check's result: ``ok``, a short ``detail``, and the counterexample on failure."""

    ok: bool
    detail: str
    counterexample: Counterexample | None = None
    seconds: float = 0.0


@dataclass(frozen=True, slots=True)
class ExportCheck:
    """The proof and (unless skipped) the differential run of one target.

    ``unexportable`` says why nothing was checked when the exporter cannot
    write the tree in this target at all (an action beyond the fixed-point
    range); ``c_type`` is the C variant's label (``double, bits``).
    """

    target: str
    c_type: str | None
    proof: Outcome | None
    differential: Outcome | None
    unexportable: str | None = None

    @property
    def label(self) -> str:
        """``c (float)`` for a C variant, the target's name otherwise."""
        return f"{self.target} ({self.c_type})" if self.c_type else self.target

    @property
    def ok(self) -> bool:
        """True when every check that ran passed."""
        return all(outcome.ok for outcome in (self.proof, self.differential) if outcome)


def check_exports(
    document: TreeDocument,
    targets: Sequence[str] = VERIFIABLE_TARGETS,
    *,
    c_types: Sequence[str | CType] = ("double", "float", "fixed:Q16.16"),
    c_compares: Sequence[str] = ("fp",),
    name: str = "policy",
    proof: bool = True,
    differential: bool = True,
    compilers: Sequence[str] | None = None,
) -> list[ExportCheck]:
    """Check every target in ``targets``.

    For ``c``, each variant in ``c_types`` with each mode in ``c_compares``
    (``bits`` only for ``double`` and ``float``). A variant the exporter
    cannot write the tree in is reported with ``unexportable`` set, and the
    other targets are still checked.
    """
    checks = []
    for target in targets:
        variants = [
            (c_type, compare)
            for c_type in (c_types if target == "c" else ("double",))
            for compare in (c_compares if target == "c" else ("fp",))
            if compare == "fp" or parse_c_type(c_type).kind != "fixed"
        ]
        for c_type, compare in variants:
            checks.append(
                check_export(
                    document,
                    target,
                    c_type=c_type,
                    c_compare=compare,
                    name=name,
                    proof=proof,
                    differential=differential,
                    compilers=compilers,
                )
            )
    return checks


def check_export(
    document: TreeDocument,
    to: str,
    *,
    c_type: str | CType = "double",
    c_compare: str = "fp",
    name: str = "policy",
    artifact: str | bytes | None = None,
    proof: bool = True,
    differential: bool = True,
    compilers: Sequence[str] | None = None,
    points: int = 2048,
) -> ExportCheck:
    """Prove and run one export of ``document``.

    Parameters
    ----------
    document : TreeDocument
        The tree the artifact must equal.
    to : str
        One of :data:`VERIFIABLE_TARGETS`.
    c_type : str or CType
        The C variant (``c`` only).
    c_compare : str
        ``fp`` or ``bits``, the C variant's comparisons (``c`` only).
    name : str
        The function name to export with (ignored when ``artifact`` is given:
        the reader finds the name in it).
    artifact : str or bytes, optional
        The artifact, for example a user-edited file, best as the file's bytes
        (see :func:`artifact_text` for what is refused); generated with
        :func:`romanesco.exporters.export` when omitted.
    proof, differential : bool
        Which checks to run.
    compilers : sequence of str, optional
        C compilers for the differential run; gcc and clang when on PATH.
    points : int
        Upper bound on the sampled part of the boundary points.

    Raises
    ------
    SpecError
        For a target that cannot be checked or a malformed C type.
    """
    if to not in VERIFIABLE_TARGETS:
        raise SpecError(
            f"to must be one of {', '.join(VERIFIABLE_TARGETS)} to be checked, got {to!r}"
        )
    options = ExportOptions(name=name, c_type=parse_c_type(c_type), c_compare=c_compare)
    variant = options.c_type
    if to != "c" and (variant.kind != "double" or c_compare != "fp"):
        raise SpecError(
            f"c_type and c_compare apply only to the c target, got {variant_label(options)!r} "
            f"for {to}"
        )
    label = variant_label(options) if to == "c" else None
    if artifact is None:
        try:
            text = export(document, to, name=name, c_type=variant, c_compare=c_compare)
        except ExportError as error:
            return ExportCheck(to, label, None, None, unexportable=str(error))
        assert isinstance(text, str)
    else:
        try:
            text = artifact_text(artifact, to)
        except ExportError as error:
            refused = Outcome(False, f"cannot check: {error}")
            return ExportCheck(
                to, label, refused if proof else None, refused if differential else None
            )
    checker = _CHECKERS[to](document, text, options)
    proof_outcome = _timed(checker.prove) if proof else None
    differential_outcome = _timed(lambda: checker.run(compilers, points)) if differential else None
    return ExportCheck(to, label, proof_outcome, differential_outcome)


# Characters on which the readers and the consumers (a C compiler, Python's import, z3,
# Graphviz) could split lines differently: every C0 control but tab and line feed (a
# carriage return only before a line feed), DEL, the C1 controls, U+2028, U+2029, and the
# byte-order mark.
_UNSAFE = re.compile("\r(?!\n)|[\x00-\x08\x0b-\x0c\x0e-\x1f\x7f-\x9f\u2028\u2029\ufeff]")


def artifact_text(artifact: str | bytes, to: str) -> str:
    """The text of an artifact exactly as its consumer reads the file.

    Only plain UTF-8 with LF or CRLF line ends is read: a lone carriage
    return ends a comment for one reader and not for another (z3 and
    Graphviz read on past it), form feeds and the Unicode line separators
    split lines for some, and a Python coding cookie other than UTF-8 makes
    ``import`` decode other code (``utf-7``, ``unicode_escape``) than the text
    the reader sees. ``artifact`` given as text is checked as its UTF-8 bytes.

    Raises
    ------
    ExportError
        Naming the line and the character, or the encoding.
    """
    if isinstance(artifact, str):
        try:
            data = artifact.encode("utf-8")
        except UnicodeEncodeError as error:
            raise ExportError(f"{to} artifact is not UTF-8: {error.reason}") from error
    else:
        data = artifact
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise ExportError(f"{to} artifact, line {line}: not UTF-8 ({error.reason})") from error
    unsafe = _UNSAFE.search(text)
    if unsafe:
        line = text.count("\n", 0, unsafe.start()) + 1
        raise ExportError(
            f"{to} artifact, line {line}: the character {unsafe.group(0)!r} (only plain UTF-8 "
            "text with LF or CRLF line ends is read: consumers differ on it)"
        )
    if to == "python":
        try:
            encoding, _ = tokenize.detect_encoding(io.BytesIO(data).readline)
        except SyntaxError as error:
            raise ExportError(f"python artifact: {error.msg}") from error
        if encoding != "utf-8":
            raise ExportError(
                f"python artifact: its coding cookie says {encoding}, so import decodes other "
                "text than UTF-8; only UTF-8 is read"
            )
    return text


def _timed(check: Callable[[], Outcome]) -> Outcome:
    start = time.perf_counter()
    try:
        outcome = check()
    except ExportError as error:
        outcome = Outcome(False, f"cannot check: {error}")
    except RecursionError:
        outcome = Outcome(False, f"cannot check: {_TOO_DEEP}")
    seconds = time.perf_counter() - start
    return Outcome(outcome.ok, outcome.detail, outcome.counterexample, seconds)


def _show(value: object, semantics: Semantics) -> str:
    if isinstance(value, Exception):
        return f"an exception, {value!r}"
    if semantics.domain == "i32" and isinstance(value, int | np.integer):
        return f"{int(value)} (= {Fraction(int(value), 2**semantics.fraction_bits)})"
    if isinstance(value, Fraction):
        return str(value)
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return repr(value)


def _solve(formula: Any) -> tuple[str, Any]:
    solver = z3.Solver()
    solver.add(formula)
    result = solver.check()
    if result == z3.unsat:
        return "unsat", None
    if result == z3.sat:
        return "sat", solver.model()
    return "unknown", solver.reason_unknown()


class _Checker:
    """Proof and differential run of one artifact; subclasses know one target each."""

    semantics = Semantics("f64")

    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        self.document = document
        self.text = text
        self.options = options
        self.variant: CType = options.c_type
        self.root = document.root

    # -- proof -------------------------------------------------------------------------------

    def prove(self) -> Outcome:
        inputs = self.inputs()
        expected, gap = self.semantics.tree_term_and_gap(self.root, inputs)
        formula, describe = self.disagreement(inputs, expected)
        verdict, model = _solve(z3.Or(formula, gap))
        if verdict == "unsat":
            return Outcome(True, "proved")
        if verdict == "unknown":
            return Outcome(False, f"z3 gave up: {model}")
        if z3.is_true(model.eval(gap, model_completion=True)):
            shown = tuple(
                _show(
                    value_of(model.eval(item, model_completion=True), self.semantics.domain),
                    self.semantics,
                )
                for item in inputs
            )
            return Outcome(
                False,
                "refuted",
                Counterexample(shown, "an input reaching it", "an action with no value here"),
            )
        shown = tuple(
            _show(
                value_of(model.eval(item, model_completion=True), self.semantics.domain),
                self.semantics,
            )
            for item in inputs
        )
        tree = _show(
            value_of(model.eval(expected, model_completion=True), self.semantics.output),
            self.semantics,
        )
        counterexample = Counterexample(shown, describe(model), tree)
        return Outcome(False, "refuted", counterexample)

    def width(self) -> int:
        return len(self.document.features)

    def inputs(self) -> list[Any]:
        return self.semantics.inputs(self.width())

    def disagreement(self, inputs: list[Any], expected: Any) -> tuple[Any, Callable[[Any], str]]:
        """A formula satisfiable exactly on disagreement, and how to show the artifact's side."""
        artifact = self.term(inputs)

        def describe(model: Any) -> str:
            value = model.eval(artifact, model_completion=True)
            return _show(value_of(value, self.semantics.output), self.semantics)

        return artifact != expected, describe

    def term(self, inputs: list[Any]) -> Any:
        raise NotImplementedError

    def check_features(self, program: Program | Condition) -> None:
        beyond = [index for index in features_read(program) if index >= self.width()]
        if beyond:
            raise ExportError(
                f"the artifact reads obs[{max(beyond)}], but the tree has {self.width()} features"
            )

    # -- differential run -------------------------------------------------------------------

    def run(self, compilers: Sequence[str] | None, limit: int) -> Outcome:
        points = boundary_points(self.root, self.width(), self.semantics, limit=limit)
        expected = self.semantics.tree_values(self.root, points)
        return self.compare(points, expected, compilers)

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        raise NotImplementedError

    def mismatch(
        self, point: npt.NDArray[Any], got: object, want: object, who: str = ""
    ) -> Outcome:
        shown = tuple(_show(value, self.semantics) for value in point.tolist())
        artifact = _show(got, self.semantics) + (f" ({who})" if who else "")
        return Outcome(
            False, "differs", Counterexample(shown, artifact, _show(want, self.semantics))
        )


def _same(got: object, want: object, domain: Domain) -> bool:
    """Bit-for-bit equality of two values of ``domain``."""
    if domain == "real":
        return isinstance(got, Fraction) and got == Fraction(float(want))  # type: ignore[arg-type]
    if domain == "i32":
        return isinstance(got, int | np.integer) and int(got) == int(want)  # type: ignore[call-overload]
    if not isinstance(got, float | np.floating) or isinstance(got, bool):
        return False
    dtype = np.float64 if domain == "f64" else np.float32
    return bool(np.array(got, dtype=dtype).tobytes() == np.array(want, dtype=dtype).tobytes())


class _PythonChecker(_Checker):
    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        self.policy = read_python(text)
        self.check_features(self.policy.program)

    def term(self, inputs: list[Any]) -> Any:
        return program_term(self.policy.program, inputs, "f64", "f64")

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        # Python floats, NumPy float64 scalars, and NumPy float32 scalars (the tree deciding on
        # their exact float64 value): all are observations the artifact must take.
        float32 = boundary_points(self.root, self.width(), Semantics("f32"), limit=len(points))
        runs = [
            (points, expected, None),
            (points, expected, np.float64),
            (float32, self.semantics.tree_values(self.root, float32), np.float32),
        ]
        for rows, wanted, scalar in runs:
            outputs = run_python(self.text, self.policy.name, rows, scalar=scalar)
            for point, got, want in zip(rows, outputs, wanted.tolist(), strict=True):
                if type(got) is not float or not _same(got, want, "f64"):
                    who = f"NumPy {np.dtype(scalar).name} input" if scalar else ""
                    return self.mismatch(point.astype(np.float64), got, want, who)
        return Outcome(
            True,
            f"ok ({len(points)} points as float and NumPy float64, {len(float32)} as float32)",
        )


#: The format guard each C variant must carry: (fast-math refusal, format, word order).
_REQUIRED_GUARDS = {
    ("double", "fp"): (GUARD_CONDITIONS[0], GUARD_CONDITIONS[1]),
    ("float", "fp"): (GUARD_CONDITIONS[0], GUARD_CONDITIONS[2]),
    ("double", "bits"): (GUARD_CONDITIONS[1], GUARD_CONDITIONS[3]),
    ("float", "bits"): (GUARD_CONDITIONS[2], GUARD_CONDITIONS[3]),
}
#: Builds the differential run of the bits variant also tries: its exactness under them is
#: what the variant is for. (flags, FTZ and DAZ set while it runs)
_HOSTILE_BUILDS: tuple[tuple[tuple[str, ...], bool], ...] = (
    (("-O3", "-ffast-math"), False),
    (("-O2",), True),
)


class _CChecker(_Checker):
    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        variant = self.variant
        domain: Domain = {"double": "f64", "float": "f32", "fixed": "i32"}[variant.kind]  # type: ignore[assignment]
        self.semantics = Semantics(domain, variant.fraction_bits)
        self.policy: CPolicy = read_c(text)
        spelled = {"f64": "double", "f32": "float", "i32": "int32_t"}
        for what, found in (
            ("inputs", self.policy.input_domain),
            ("result", self.policy.output_domain),
        ):
            if found != domain:
                raise ExportError(
                    f"the artifact's {what} are {spelled[found]}, but c_type {variant} "
                    f"needs {spelled[domain]}"
                )
        bits = options.c_compare == "bits"
        if bits != bool(self.policy.bits):
            found_mode = "bits" if self.policy.bits else "fp"
            raise ExportError(
                f"the artifact is the c_compare {found_mode} variant, but {options.c_compare} "
                "was asked for"
            )
        required = _REQUIRED_GUARDS.get((variant.kind, options.c_compare), ())
        missing = [condition for condition in required if condition not in self.policy.guards]
        if missing:
            raise ExportError(
                f"the artifact lacks the exporter's guard #if {missing[0]} / #error, which "
                "refuses the builds where it would decide differently"
            )
        if variant.kind == "double" and not bits and not self.policy.probe:
            raise ExportError(
                f"the artifact lacks the exporter's typedef {self.policy.name.upper()}"
                "_NEEDS_DOUBLE_CONSTANTS, which refuses gcc -fsingle-precision-constant"
            )
        wanted = c_input_count(document)
        if self.policy.n_inputs != wanted:
            raise ExportError(
                f"the artifact's obs has {self.policy.n_inputs} elements, but the tree has "
                f"{wanted}: a caller passes an array of {wanted}"
            )
        macro = self.policy.n_features_macro
        if macro is not None and macro != wanted:
            raise ExportError(
                f"the artifact's {self.policy.name.upper()}_N_FEATURES is {macro}, but the tree "
                f"has {wanted} features"
            )
        self.raw: list[Any] = []

    def width(self) -> int:
        return self.policy.n_inputs

    def inputs(self) -> list[Any]:
        if not self.policy.bits:
            return super().inputs()
        # Every bit pattern, every NaN among them: the key is computed from the bits.
        width = self.policy.bits
        sort = z3.Float64() if width == 64 else z3.Float32()
        self.raw = [z3.BitVec(f"bits{index}", width) for index in range(self.width())]
        return [z3.fpBVToFP(item, sort) for item in self.raw]

    def disagreement(self, inputs: list[Any], expected: Any) -> tuple[Any, Callable[[Any], str]]:
        if not self.policy.bits:
            return super().disagreement(inputs, expected)
        width = self.policy.bits
        keys = [_key(item, width) for item in self.raw]
        artifact = _bits_term(self.policy.program, keys, width)
        wanted = z3.fpToIEEEBV(expected)  # the tree's action is never NaN: one bit pattern
        sort = z3.Float64() if width == 64 else z3.Float32()

        def describe(model: Any) -> str:
            value = model.eval(z3.fpBVToFP(artifact, sort), model_completion=True)
            return _show(value_of(value, self.semantics.output), self.semantics)

        return artifact != wanted, describe

    def term(self, inputs: list[Any]) -> Any:
        return program_term(
            self.policy.program, inputs, self.semantics.domain, self.semantics.output
        )

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        chosen = list(compilers) if compilers is not None else available_compilers()
        if not chosen:
            return Outcome(False, "no C compiler (gcc or clang) on PATH")
        builds: list[tuple[tuple[str, ...], bool]] = [(("-O2",), False)]
        if self.policy.bits:
            builds += [build for build in _HOSTILE_BUILDS if not build[1] or ftz_daz_available()]
        for compiler in chosen:
            for flags, ftz_daz in builds:
                outputs = run_c(
                    self.text,
                    self.policy.name,
                    self.policy.input_domain,
                    self.policy.output_domain,
                    points,
                    compiler,
                    flags=flags,
                    ftz_daz=ftz_daz,
                )
                differs = np.flatnonzero(
                    outputs.view(_BITS[self.semantics.output])
                    != expected.view(_BITS[self.semantics.output])
                )
                if differs.size:
                    index = int(differs[0])
                    who = " ".join([compiler, *flags] + (["FTZ/DAZ"] if ftz_daz else []))
                    return self.mismatch(
                        points[index], outputs[index].item(), expected[index].item(), who
                    )
        hostile = ""
        if len(builds) > 1:
            hostile = "; also " + ", ".join(
                " ".join(flags) + (" with FTZ/DAZ" if ftz_daz else "")
                for flags, ftz_daz in builds[1:]
            )
        return Outcome(True, f"ok ({', '.join(chosen)}; {len(points)} points{hostile})")


def _key(bits: Any, width: int) -> Any:
    """The bits variant's key of one input, as its C prelude computes it."""
    sign = 1 << (width - 1)
    infinity = 0x7FF0000000000000 if width == 64 else 0x7F800000

    def word(value: int) -> Any:
        return z3.BitVecVal(value, width)

    return z3.If(
        z3.UGT(bits & word(sign - 1), word(infinity)),
        word(2 * sign - 1),
        z3.If(
            bits == word(sign),
            word(sign),
            z3.If(z3.LShR(bits, width - 1) != 0, ~bits, bits | word(sign)),
        ),
    )


def _bits_term(program: Program, keys: list[Any], width: int) -> Any:
    """The bit pattern the bits variant returns, over the inputs' keys."""
    if isinstance(program, Action):
        return z3.BitVecVal(int(program.value), width)
    return z3.If(
        condition_term(program.condition, keys, "i32"),
        _bits_term(program.then, keys, width),
        _bits_term(program.otherwise, keys, width),
    )


_BITS = {"f64": np.uint64, "f32": np.uint32, "i32": np.uint32}


class _SmtFunctionChecker(_Checker):
    real = False

    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        self.semantics = Semantics("real" if self.real else "f64")
        self.function = read_smt_function(text, self.width(), real=self.real)

    def inputs(self) -> list[Any]:
        return list(self.function.inputs)

    def term(self, inputs: list[Any]) -> Any:
        return self.function.term

    def run(self, compilers: Sequence[str] | None, limit: int) -> Outcome:
        return super().run(compilers, min(limit, _SMT_POINTS))

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        domain = self.semantics.domain
        for point, want in zip(points, expected.tolist(), strict=True):
            pairs = [
                (item, z3_value(Fraction(value) if self.real else value, domain))
                for item, value in zip(self.function.inputs, point.tolist(), strict=True)
            ]
            got = value_of(z3.simplify(z3.substitute(self.function.term, *pairs)), domain)
            if not _same(got, want, domain):
                return self.mismatch(point, got, Fraction(want) if self.real else want, "z3")
        return Outcome(True, f"ok (z3; {len(points)} points)")


class _SmtRealChecker(_SmtFunctionChecker):
    real = True


class _RulesChecker(_Checker):
    """Rules: for every input some rule applies and each that applies gives the tree's action."""

    def rule_terms(self, inputs: list[Any], output: Any) -> list[Any]:
        raise NotImplementedError

    def disagreement(self, inputs: list[Any], expected: Any) -> tuple[Any, Callable[[Any], str]]:
        output = z3.FP("romanesco_action", z3.Float64())
        rules = self.rule_terms(inputs, output)
        relation = z3.And(*rules) if rules else z3.BoolVal(True)
        with_tree = z3.substitute(relation, (output, expected))
        formula = z3.Or(z3.Not(with_tree), z3.And(relation, output != expected))

        def describe(model: Any) -> str:
            if z3.is_false(model.eval(with_tree, model_completion=True)):
                return "a rule that excludes the tree's action"
            other = value_of(model.eval(output, model_completion=True), "f64")
            return f"rules that allow {_show(other, self.semantics)}"

        return formula, describe


class _SmtRulesChecker(_RulesChecker):
    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        self.rules = read_smt_rules(text, self.width())

    def inputs(self) -> list[Any]:
        return list(self.rules.inputs)

    def rule_terms(self, inputs: list[Any], output: Any) -> list[Any]:
        return [z3.substitute(item, (self.rules.output, output)) for item in self.rules.assertions]

    def run(self, compilers: Sequence[str] | None, limit: int) -> Outcome:
        return super().run(compilers, min(limit, _SMT_POINTS))

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        relation = z3.And(*self.rules.assertions) if self.rules.assertions else z3.BoolVal(True)
        for point, want in zip(points, expected.tolist(), strict=True):
            pairs = [
                (item, z3_value(value, "f64"))
                for item, value in zip(self.rules.inputs, point.tolist(), strict=True)
            ]
            at_point = z3.simplify(z3.substitute(relation, *pairs))
            exact = z3_value(want, "f64")
            accepts = z3.simplify(z3.substitute(at_point, (self.rules.output, exact)))
            solver = z3.SolverFor("QF_FP")
            solver.add(at_point, self.rules.output != exact)
            if not z3.is_true(accepts) or solver.check() != z3.unsat:
                got = (
                    "rules that exclude it"
                    if not z3.is_true(accepts)
                    else "rules that allow others"
                )
                return self.mismatch(point, got, want, "z3")
        return Outcome(True, f"ok (z3; {len(points)} points)")


class _TextRulesChecker(_RulesChecker):
    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        self.rules = read_rules(text, document.features)

    def rule_terms(self, inputs: list[Any], output: Any) -> list[Any]:
        return [
            z3.Implies(
                condition_term(rule.condition, inputs, "f64"),
                output == z3_value(rule.action, "f64"),
            )
            for rule in self.rules
        ]

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        for point, want in zip(points, expected.tolist(), strict=True):
            row = point.tolist()
            actions = [rule.action for rule in self.rules if holds(rule.condition, row)]
            if not actions or not all(_same(action, want, "f64") for action in actions):
                got = f"rules giving {[repr(action) for action in actions]}"
                return self.mismatch(point, got, want)
        return Outcome(True, f"ok ({len(points)} points)")


class _DotChecker(_Checker):
    def __init__(self, document: TreeDocument, text: str, options: ExportOptions) -> None:
        super().__init__(document, text, options)
        self.program = read_dot(text, document.features)

    def term(self, inputs: list[Any]) -> Any:
        return program_term(self.program, inputs, "f64", "f64")

    def compare(
        self, points: npt.NDArray[Any], expected: npt.NDArray[Any], compilers: Sequence[str] | None
    ) -> Outcome:
        for point, want in zip(points, expected.tolist(), strict=True):
            got = evaluate(self.program, point.tolist())
            if not _same(got, want, "f64"):
                return self.mismatch(point, got, want)
        return Outcome(True, f"ok ({len(points)} points)")


def _checker(cls: type[_Checker]) -> Callable[[TreeDocument, str, ExportOptions], _Checker]:
    def build(document: TreeDocument, text: str, options: ExportOptions) -> _Checker:
        return _Failed(document, text, options, cls)

    return build


class _Failed(_Checker):
    """Defers a reader's refusal to the checks, so a bad artifact is a failed check."""

    def __init__(
        self, document: TreeDocument, text: str, options: ExportOptions, cls: type[_Checker]
    ) -> None:
        super().__init__(document, text, options)
        self.inner: _Checker | None = None
        self.error: ExportError | None = None
        try:
            self.inner = cls(document, text, options)
        except ExportError as error:
            self.error = error
        except RecursionError:
            self.error = ExportError(_TOO_DEEP)

    def prove(self) -> Outcome:
        if self.inner is None:
            raise self.error  # type: ignore[misc]
        return self.inner.prove()

    def run(self, compilers: Sequence[str] | None, limit: int) -> Outcome:
        if self.inner is None:
            raise self.error  # type: ignore[misc]
        return self.inner.run(compilers, limit)


_CHECKERS: dict[str, Callable[[TreeDocument, str, ExportOptions], _Checker]] = {
    "python": _checker(_PythonChecker),
    "c": _checker(_CChecker),
    "smtlib": _checker(_SmtRealChecker),
    "smtlib-fp": _checker(_SmtFunctionChecker),
    "smtlib-rules": _checker(_SmtRulesChecker),
    "rules": _checker(_TextRulesChecker),
    "dot": _checker(_DotChecker),
}
assert set(_CHECKERS) == set(VERIFIABLE_TARGETS) and set(VERIFIABLE_TARGETS) <= set(EXPORTERS)
