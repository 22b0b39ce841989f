"""Every box the recorded benchmark reports call proved holds at concrete starts.

``bench/results/reach/*/reach.json`` are the published rows (Verisig's and
gymnasium's mountain car, VeriTree's and gymnasium's cart-pole, the
pendulum near upright). Their proofs are too slow to redo in a test, so
hypothesis draws start states inside each proved box (its corners included)
and rolls them out with the exact kernel: every one satisfies the row's
property, and where gymnasium has the tree's actions its own environment
replays the rollout bit for bit (gymnasium's own, where it has the tree's
actions).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.verify.reach import ReachReport

RECORDED = Path(__file__).parents[2] / "bench" / "results" / "reach"
REPORTS = sorted(RECORDED.glob("*/reach.json"))


def _report(path: Path) -> ReachReport:
    return ReachReport.from_json(json.loads(path.read_text()))


def test_the_recorded_rows_are_there_and_read_back() -> None:
    rows = {path.parent.name for path in REPORTS}
    assert {"mc-gym", "mc-verisig", "cartpole-gym", "cartpole-veritree-a"} <= rows
    for path in REPORTS:
        report = _report(path)
        assert report.to_json()["boxes"] == json.loads(path.read_text())["boxes"]
    assert _report(RECORDED / "cartpole-gym" / "reach.json").proved


@st.composite
def _starts(draw: st.DrawFn, report: ReachReport) -> list[tuple[float, ...]]:
    proved = [box for box in report.boxes if box.verdict == "proved"]
    starts = []
    for _ in range(draw(st.integers(1, 4))):
        box = draw(st.sampled_from(proved))
        start = []
        for low, high in zip(box.lo, box.hi, strict=True):
            value = draw(st.one_of(st.sampled_from([low, high]), st.floats(low, high)))
            start.append(value)
        starts.append(tuple(start))
    return starts


@pytest.mark.parametrize(
    "path",
    [p for p in REPORTS if any(box.verdict == "proved" for box in _report(p).boxes)],
    ids=lambda p: p.parent.name,
)
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_starts_in_a_proved_box_satisfy_the_property(path: Path, data: st.DataObject) -> None:
    report = _report(path)
    starts = data.draw(_starts(report), label="starts")
    failures, statuses = report.replay(starts)
    assert failures == [None] * len(starts)
    assert statuses["ir"] == "ok"
    # gymnasium's CartPole has no zero force, which the cart-pole trees act.
    if report.env == "CartPoleContinuous-v1":
        assert statuses["gymnasium"] in ("ok", "not applicable"), statuses
    else:
        assert statuses["gymnasium"] == "ok", statuses
