"""The fast checks ``romanesco synth`` runs on its own result.

Two claims are checked: the Python and C (double) exports of the tree are
proved equal to it by z3 and agree with it bit for bit on its boundary
points (:func:`~romanesco.verify.check_exports`), and the result's trace
replays bit-identically in every implementation that applies
(:func:`~romanesco.verify.replay_trace`), the search's own returns included.

Examples
--------
>>> from romanesco import synthesise
>>> from romanesco.verify import self_check
>>> result = synthesise("broccoli/mcc", depth=1, actions="uniform:2",
...                     grid="count:3", initial_states="list:-0.5,0")
>>> report = self_check(result)
>>> report.ok, report.to_json()["format"]
(True, 'romanesco.verify-report/1')
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from romanesco._budget import check_trace
from romanesco.search import Result

from .exports import ExportCheck, Outcome, check_exports
from .replay import ReplayResult, replay_trace
from .trace import Trace, trace_of_result

__all__ = ["REPORT_FORMAT", "SelfCheck", "self_check"]

#: The format tag of ``verify-report.json``.
REPORT_FORMAT = "romanesco.verify-report/1"

# The export targets synth proves: the ones a user runs directly.
_TARGETS = ("python", "c")


@dataclass(frozen=True, slots=True)
class SelfCheck:
    """What :func:`self_check` found, and the trace it replayed."""

    exports: tuple[ExportCheck, ...]
    replay: tuple[ReplayResult, ...]
    trace: Trace
    seconds: float

    @property
    def ok(self) -> bool:
        """True when every export check and every replay passed."""
        return all(check.ok for check in self.exports) and all(r.ok for r in self.replay)

    def to_json(self) -> dict[str, Any]:
        """The report as ``verify-report.json`` holds it."""
        return {
            "format": REPORT_FORMAT,
            "ok": self.ok,
            "seconds": self.seconds,
            "exports": [
                {
                    "target": check.label,
                    "ok": check.ok,
                    "proof": _outcome(check.proof),
                    "differential": _outcome(check.differential),
                }
                for check in self.exports
            ],
            "replay": {
                "trace_digest": self.trace.digest,
                "results": [
                    {
                        "implementation": result.implementation,
                        "status": result.status,
                        "detail": result.detail,
                        "divergence": None
                        if result.divergence is None
                        else {
                            "episode": result.divergence.episode,
                            "step": result.divergence.step,
                            "field": result.divergence.field,
                            "trace": result.divergence.trace,
                            "replay": result.divergence.replay,
                        },
                    }
                    for result in self.replay
                ],
            },
        }

    def summary(self) -> list[str]:
        """A few lines for a person: one per export check, one for the replay."""
        lines = []
        for check in self.exports:
            if check.ok:
                lines.append(f"export {check.label}: proved equal to the tree, runs agree")
            else:
                failed = [
                    f"{kind} failed: {outcome.detail}"
                    for kind, outcome in (("proof", check.proof), ("run", check.differential))
                    if outcome is not None and not outcome.ok
                ]
                lines.append(f"export {check.label}: FAILED: {'; '.join(failed)}")
        agreed = [r.implementation for r in self.replay if r.status == "ok"]
        if "result" in agreed:
            agreed[agreed.index("result")] = "the search's returns"
        diverged = [r for r in self.replay if not r.ok]
        skipped = [r for r in self.replay if r.status == "not applicable"]
        line = f"replay bit-identical in {', '.join(agreed) or 'nothing'}"
        if skipped:
            line += "; not applicable: " + ", ".join(
                f"{r.implementation} ({r.detail})" for r in skipped
            )
        lines.append(line)
        lines.extend(f"replay {r.implementation}: {r.status.upper()}: {r.detail}" for r in diverged)
        return lines


def self_check(result: Result, *, compilers: Any = None) -> SelfCheck:
    """Prove the Python and C exports of ``result.tree`` and replay its trace.

    ``compilers`` is passed to :func:`~romanesco.verify.check_exports` (default:
    gcc and clang when on PATH); the replay uses the first of them.
    """
    config = result.config
    check_trace(len(config.initial_states), config.horizon, self_check=True)
    start = time.perf_counter()
    exports = check_exports(result.tree, _TARGETS, c_types=("double",), compilers=compilers)
    trace = trace_of_result(result)
    replay = replay_trace(trace, compiler=compilers[0] if compilers else None)
    return SelfCheck(tuple(exports), tuple(replay), trace, time.perf_counter() - start)


def _outcome(outcome: Outcome | None) -> dict[str, Any] | None:
    if outcome is None:
        return None
    return {
        "ok": outcome.ok,
        "detail": outcome.detail,
        "counterexample": None if outcome.counterexample is None else str(outcome.counterexample),
        "seconds": outcome.seconds,
    }
