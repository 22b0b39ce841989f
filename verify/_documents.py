"""The shapes of the verifiers' own documents: ``reach.json`` and ``verify-report.json``.

Declared here for :mod:`romanesco._documents`, which reads every format
through one :class:`~romanesco._documents.Reader` and ships each shape as a
JSON Schema. :meth:`ReachReport.from_json <romanesco.verify.reach.ReachReport.from_json>`
checks a report against :data:`REACH_DOCUMENT` before it reads it.
"""

from __future__ import annotations

from romanesco._documents import (
    AnyOf,
    Array,
    Boolean,
    Document,
    Integer,
    Null,
    Number,
    Object,
    Text,
    document_schema,
)
from romanesco.tree import TREE_FORMAT

__all__ = ["REACH_DOCUMENT", "REPORT_DOCUMENT"]

_TREE = document_schema(TREE_FORMAT)
_NUMBERS = Array(Number())


def _or_null(schema: Number | Text | Integer | Object | Array, name: str) -> AnyOf:
    return AnyOf((schema, Null()), name)


#: The shape of ``romanesco.reach/1`` (``verify reach``'s ``reach.json``).
REACH_DOCUMENT = Document(
    "romanesco.reach/1",
    Object(
        {
            "format": Text(("romanesco.reach/1",)),
            "env": Text(non_empty=True),
            "tree": _TREE.root,
            "state_variables": Array(Text(non_empty=True), min_items=1),
            "box": Object({"lo": _NUMBERS, "hi": _NUMBERS}),
            "property": Object(
                {
                    "goal": Boolean(),
                    "safe": _or_null(Text(), "a safe-set spec or null"),
                    "horizon": Integer(minimum=0),
                    "min_return": _or_null(Number(), "a number or null"),
                }
            ),
            "budget_seconds": Number(minimum=0.0),
            "max_boxes": _or_null(Integer(minimum=1), "an integer >= 1 or null"),
            "seconds": Number(minimum=0.0),
            "proved_fraction": Number(minimum=0.0),
            "refuted_fraction": Number(minimum=0.0),
            "unknown_fraction": Number(minimum=0.0),
            "by_method": Object(values=Number(minimum=0.0)),
            "interrupted": Boolean(),
            "boxes": Array(
                Object(
                    {
                        "lo": _NUMBERS,
                        "hi": _NUMBERS,
                        "verdict": Text(("proved", "refuted", "unknown")),
                        "counterexample": _or_null(_NUMBERS, "a state or null"),
                        "reason": Text(),
                        "fraction": Number(minimum=0.0),
                    },
                    {"method": Text()},
                )
            ),
        },
        # The pole's and the pendulum's cells resolution (--cells); reports before it have none.
        {"cells_resolution": _or_null(Integer(minimum=0), "an integer >= 0 or null")},
    ),
    "What verify reach found: the tree, the box of initial states and the property (reach "
    "the goal, or stay in the safe set, within horizon actions, perhaps with a least "
    "return), then the sub-boxes it split the box into, each proved, refuted (with a "
    "counterexample state) or unknown, and the share of the box's volume each verdict and "
    "method covers.",
    _TREE.refs,
)

_OUTCOME = _or_null(
    Object(
        {
            "ok": Boolean(),
            "detail": Text(),
            "counterexample": _or_null(Text(), "a counterexample or null"),
            "seconds": Number(minimum=0.0),
        }
    ),
    "a check's outcome or null",
)

#: The shape of ``romanesco.verify-report/1`` (``synth``'s ``verify-report.json``).
REPORT_DOCUMENT = Document(
    "romanesco.verify-report/1",
    Object(
        {
            "format": Text(("romanesco.verify-report/1",)),
            "ok": Boolean(),
            "seconds": Number(minimum=0.0),
            "exports": Array(
                Object(
                    {
                        "target": Text(non_empty=True),
                        "ok": Boolean(),
                        "proof": _OUTCOME,
                        "differential": _OUTCOME,
                    }
                )
            ),
            "replay": Object(
                {
                    "trace_digest": Text(),
                    "results": Array(
                        Object(
                            {
                                "implementation": Text(non_empty=True),
                                "status": Text(("ok", "diverged", "failed", "not applicable")),
                                "detail": Text(),
                                "divergence": _or_null(
                                    Object(
                                        {
                                            "episode": Integer(minimum=0),
                                            "step": _or_null(Integer(minimum=0), "a step or null"),
                                            "field": Text(),
                                            "trace": Text(),
                                            "replay": Text(),
                                        }
                                    ),
                                    "where a replay diverged, or null",
                                ),
                            }
                        )
                    ),
                }
            ),
        }
    ),
    "The self-check synth runs after a search: per export target (python, c) the proof "
    "that the exported code decides like the tree and the differential run, and the "
    "replay of the result's trace (identified by its digest) by each implementation.",
)
