"""Verification: proofs that exports, replays and searches are what they claim.

Installed as :mod:`romanesco.verify`. :func:`check_export` proves with z3
that an export computes exactly the tree's function on its input domain,
then runs the real artifact (compiled C through ctypes, the imported Python
module, z3 on the SMT-LIB) on the tree's boundary points and compares the
results bit for bit. :func:`record_trace` records a rollout as a
``romanesco.trace/1`` file and :func:`replay_trace` replays it with the IR,
the exported Python, the compiled C in the loop and gymnasium itself;
:func:`self_check` runs the fast checks ``romanesco synth`` makes of its result.
"""

from .exports import (
    VERIFIABLE_TARGETS,
    Counterexample,
    ExportCheck,
    Outcome,
    check_export,
    check_exports,
)
from .replay import IMPLEMENTATIONS, Divergence, ReplayResult, first_divergence, replay_trace
from .report import REPORT_FORMAT, SelfCheck, self_check
from .trace import (
    TRACE_FORMAT,
    Episode,
    Step,
    Trace,
    TraceConfig,
    TraceDigestError,
    TraceFormatError,
    loads_trace,
    read_trace,
    record_trace,
    trace_of_result,
)

__all__ = [
    "IMPLEMENTATIONS",
    "REPORT_FORMAT",
    "TRACE_FORMAT",
    "VERIFIABLE_TARGETS",
    "Counterexample",
    "Divergence",
    "Episode",
    "ExportCheck",
    "Outcome",
    "ReplayResult",
    "SelfCheck",
    "Step",
    "Trace",
    "TraceConfig",
    "TraceDigestError",
    "TraceFormatError",
    "check_export",
    "check_exports",
    "first_divergence",
    "loads_trace",
    "read_trace",
    "record_trace",
    "replay_trace",
    "self_check",
    "trace_of_result",
]
