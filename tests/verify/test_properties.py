"""Every export of random trees is proved equal to the tree and agrees with it bit for bit."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings

from romanesco.tree import Leaf, TreeDocument
from romanesco.verify import VERIFIABLE_TARGETS, check_exports

from ..exporters.strategies import documents


def assert_all_ok(document: TreeDocument, **options: object) -> None:
    checks = check_exports(document, **options)  # type: ignore[arg-type]
    failures = [
        f"{check.label}: {outcome.detail} {outcome.counterexample or ''}"
        for check in checks
        for outcome in (check.proof, check.differential)
        if outcome is not None and not outcome.ok
    ]
    assert not failures, f"{document}\n" + "\n".join(failures)


# Each example builds six C libraries (three variants, gcc and clang) and runs nine proofs,
# about half a second in all; 40 examples of depth up to 6 take some 25 seconds.
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(document=documents(max_depth=6))
def test_random_trees_are_proved_and_run_equal_on_every_target(document: TreeDocument) -> None:
    assert_all_ok(document, c_types=("double", "float", "fixed:Q16.16"))


# Proofs alone are cheap: many more trees, and other fixed-point formats.
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(document=documents(max_depth=6))
def test_random_trees_are_proved_on_every_target_and_q_format(document: TreeDocument) -> None:
    c_types = ["double", "float", "fixed:Q16.16", "fixed:Q32.0"]
    actions = [node.action for node in document.root.nodes() if isinstance(node, Leaf)]
    if all(-2.0 <= action < 2.0 for action in actions):
        c_types.append("fixed:Q2.30")
    assert_all_ok(document, c_types=c_types, differential=False)


@pytest.mark.parametrize("target", VERIFIABLE_TARGETS)
def test_the_golden_tree_passes_every_check(target: str) -> None:
    from ..exporters.strategies import golden_document

    assert_all_ok(golden_document(), targets=(target,))
