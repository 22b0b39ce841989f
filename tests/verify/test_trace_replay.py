"""Trace files and their replay: six environments bit for bit, tampering, forgeries.

For each environment a small tree is synthesised, its trace recorded and
replayed with every implementation that applies (the IR with plain Python
kernels, the imported Python export, gcc's C in the loop through ctypes,
gymnasium itself). Edited traces must be refused by the digest, and edits
whose digest was recomputed must be caught by the replay at the exact step
and field.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any

import pytest

from romanesco import synthesise
from romanesco.envs import make
from romanesco.search import Result
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import (
    IMPLEMENTATIONS,
    TraceDigestError,
    TraceFormatError,
    loads_trace,
    read_trace,
    record_trace,
    replay_trace,
    trace_of_result,
)
from romanesco.verify import replay as replay_module
from romanesco.verify.trace import canonical_bytes

FAITHFUL = ("MountainCarContinuous-v0", "Pendulum-v1", "CartPoleContinuous-v1")
PAPER = ("broccoli/mcc", "broccoli/penc", "broccoli/cpc")
# Small searches (depth 2, two or three thresholds per feature, short horizons).
SEARCHES: dict[str, dict[str, Any]] = {
    "MountainCarContinuous-v0": dict(grid="count:3", initial_states="gym-seeds:0-2", horizon=200),
    "Pendulum-v1": dict(grid="count:2", initial_states="gym-seeds:0-2", horizon=40),
    # Forces +-1 only, so gymnasium's CartPole-v1 (actions 1 and 0) applies.
    "CartPoleContinuous-v1": dict(
        grid="count:2", actions="list:-1,1", initial_states="gym-seeds:0-2", horizon=80
    ),
    "broccoli/mcc": dict(grid="count:3", initial_states="list:-0.5,0;-0.4,0", horizon=300),
    "broccoli/penc": dict(grid="count:2", initial_states="list:0.5,0;-0.3,0", horizon=40),
    "broccoli/cpc": dict(grid="count:2", initial_states="list:0,0,0.05,0;0,0,-0.05,0", horizon=80),
}


@functools.cache
def result_of(env_id: str) -> Result:
    options = {"actions": "uniform:3", **SEARCHES[env_id]}
    return synthesise(env_id, depth=2, **options)


@functools.cache
def trace_text(env_id: str) -> str:
    return trace_of_result(result_of(env_id)).dumps()


def edited(text: str, change: Any, *, recompute: bool) -> str:
    """``text`` with ``change(document)`` applied; the digest recomputed or left."""
    document = json.loads(text)
    change(document)
    if recompute:
        body = {key: value for key, value in document.items() if key != "digest"}
        document["digest"] = hashlib.sha256(canonical_bytes(body)).hexdigest()
    return json.dumps(document, indent=1)


def statuses(results: list[Any]) -> dict[str, str]:
    return {result.implementation: result.status for result in results}


@pytest.mark.parametrize("env_id", FAITHFUL + PAPER)
def test_synthesised_tree_replays_bit_identically(env_id: str) -> None:
    result = result_of(env_id)
    assert isinstance(result.tree.root, Split)  # the decisions depend on the observation
    trace = loads_trace(trace_text(env_id))
    assert trace.config.env == env_id and trace.config.tree == result.tree
    assert [episode.final_return for episode in trace.episodes] == list(result.returns)
    assert sum(len(episode.steps) for episode in trace.episodes) > 10
    expected = {name: "ok" for name in IMPLEMENTATIONS} | {"result": "ok"}
    if env_id in PAPER:
        expected["gymnasium"] = "not applicable"
    results = replay_trace(trace)
    assert statuses(results) == expected, [str(r) for r in results]
    if env_id in PAPER:
        (gym,) = [r for r in results if r.implementation == "gymnasium"]
        assert gym.detail == f"{env_id} has no gymnasium counterpart"


@pytest.mark.parametrize("env_id", ["MountainCarContinuous-v0", "broccoli/penc"])
def test_trace_round_trips_exactly(env_id: str, tmp_path: Path) -> None:
    trace = trace_of_result(result_of(env_id))
    path = tmp_path / "trace.json"
    trace.write(path)
    assert path.read_text() == trace.dumps()
    again = read_trace(path)
    assert again == trace and again.dumps() == trace.dumps()
    assert json.loads(path.read_text())["digest"] == trace.digest
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_floats_are_stored_as_exact_hex_strings() -> None:
    # -0.0, a float32 value and a value with no short decimal survive exactly.
    document = TreeDocument(Split(1, -0.0, Leaf(-0.0), Leaf(0.1)), ("position", "velocity"))
    trace = record_trace(document, "broccoli/mcc", [(-0.5, 0.0)], horizon=3)
    data = json.loads(trace.dumps())
    first = data["episodes"][0]["steps"][0]
    assert first["action"] == "-0x0.0p+0"  # velocity 0.0 <= -0.0: the le leaf
    assert data["config"]["initial_states"] == [["-0x1.0000000000000p-1", "0x0.0p+0"]]
    step = trace.episodes[0].steps[0]
    assert first["reward"] == step.reward.hex() and first["state"][1] == step.state[1].hex()


def test_reformatting_the_json_is_not_tampering() -> None:
    # The digest covers the canonical bytes, not the layout.
    text = trace_text("broccoli/mcc")
    compact = json.dumps(json.loads(text), separators=(",", ":"))
    assert compact != text
    assert loads_trace(compact) == loads_trace(text)


def one_hex_digit_changed(value: str) -> str:
    """The next float up: for a normal number, the last hex digit of the mantissa changes."""
    return math.nextafter(float.fromhex(value), math.inf).hex()


def test_tampered_reward_is_refused_by_the_digest(tmp_path: Path) -> None:
    text = trace_text("Pendulum-v1")
    recorded = json.loads(text)["digest"]

    def change(document: dict[str, Any]) -> None:
        step = document["episodes"][1]["steps"][7]
        step["reward"] = one_hex_digit_changed(step["reward"])

    path = tmp_path / "trace.json"
    path.write_text(edited(text, change, recompute=False))
    actual = hashlib.sha256(
        canonical_bytes({k: v for k, v in json.loads(path.read_text()).items() if k != "digest"})
    ).hexdigest()
    assert actual != recorded
    with pytest.raises(TraceDigestError) as error:
        read_trace(path)
    message = str(error.value)
    assert f"trace {str(path)!r} was altered" in message
    assert f"its digest says sha256 {recorded}" in message
    assert f"its contents hash to sha256 {actual}" in message


@pytest.mark.parametrize(
    "change",
    [
        lambda d: d["episodes"][0]["steps"][0].update(terminated=True),
        lambda d: d["config"].update(horizon=d["config"]["horizon"] - 1),
        lambda d: d["episodes"][0]["steps"].pop(),
        lambda d: d.update(digest=d["digest"].upper()),
    ],
    ids=["flag", "horizon", "dropped step", "digest spelling"],
)
def test_any_edit_is_refused_by_the_digest(change: Any) -> None:
    with pytest.raises(TraceDigestError, match="was altered"):
        loads_trace(edited(trace_text("broccoli/cpc"), change, recompute=False))


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPoleContinuous-v1", "broccoli/mcc"])
def test_consistent_forgery_of_a_reward_is_caught_at_its_step(env_id: str) -> None:
    text = trace_text(env_id)
    original = json.loads(text)["episodes"][1]["steps"][5]["reward"]
    forged = one_hex_digit_changed(original)

    def change(document: dict[str, Any]) -> None:
        document["episodes"][1]["steps"][5]["reward"] = forged

    trace = loads_trace(edited(text, change, recompute=True))  # the digest now agrees
    results = replay_trace(trace)
    applicable = [
        r for r in results if r.status != "not applicable" and r.implementation != "result"
    ]
    assert len(applicable) == (4 if env_id in FAITHFUL else 3)
    for result in applicable:
        assert result.status == "diverged"
        divergence = result.divergence
        assert divergence is not None
        assert (divergence.episode, divergence.step, divergence.field) == (1, 5, "reward")
        assert (divergence.trace, divergence.replay) == (forged, original)
        assert f"reward is {original} in the replay, {forged} in the trace" in result.detail


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (lambda s: s[3]["state"].__setitem__(1, "0x1.0000000000000p+0"), (3, "state[1]")),
        (lambda s: s[4].update(action="0x1.8000000000000p+0"), (4, "action")),
        (lambda s: s[2]["observation"].__setitem__(0, "-0x0.0p+0"), (2, "observation[0]")),
        (lambda s: s[6].update(terminated=True), (6, "terminated")),
        (lambda s: s.pop(), (None, "number of actions")),
    ],
    ids=["state", "action", "observation", "terminated", "dropped step"],
)
def test_consistent_forgery_of_other_fields(change: Any, where: tuple[Any, str]) -> None:
    text = trace_text("MountainCarContinuous-v0")

    def apply(document: dict[str, Any]) -> None:
        change(document["episodes"][0]["steps"])

    trace = loads_trace(edited(text, apply, recompute=True))
    step, field = where
    if step is None:  # the replay takes one action more than the trace lists
        step = len(trace.episodes[0].steps)
    implementations = replay_trace(trace, IMPLEMENTATIONS)[: len(IMPLEMENTATIONS)]
    for result in implementations:
        assert result.status == "diverged" and result.divergence is not None
        assert (result.divergence.episode, result.divergence.step) == (0, step)
        assert result.divergence.field == field


def test_forged_search_returns_are_caught() -> None:
    text = trace_text("broccoli/penc")

    def change(document: dict[str, Any]) -> None:
        returns = document["config"]["source"]["returns"]
        returns[0] = one_hex_digit_changed(returns[0])

    results = replay_trace(loads_trace(edited(text, change, recompute=True)))
    assert statuses(results)["result"] == "diverged"
    assert all(r.status != "diverged" for r in results if r.implementation != "result")


@pytest.mark.parametrize(
    "change",
    [
        lambda source: source["config"].update(horizon=source["config"]["horizon"] + 1),
        lambda source: source["config"]["initial_states"]["states"][0].__setitem__(0, 0.25),
        lambda source: source["config"].update(env="broccoli/mcc"),
    ],
    ids=["horizon", "initial state", "env"],
)
def test_a_trace_of_another_config_than_its_result_is_caught(change: Any) -> None:
    text = trace_text("broccoli/penc")
    results = replay_trace(
        loads_trace(edited(text, lambda d: change(d["config"]["source"]), recompute=True))
    )
    (result,) = [r for r in results if r.implementation == "result"]
    assert (result.status, result.detail) == (
        "diverged",
        "the source result's env, horizon and initial states are not the trace's",
    )


def test_c_and_python_really_decide(monkeypatch: pytest.MonkeyPatch) -> None:
    # An export that swaps the root's branches must diverge at the first action,
    # in the implementation that runs that export and in no other.
    trace = loads_trace(trace_text("broccoli/mcc"))
    root = trace.config.tree.root
    assert isinstance(root, Split)
    swapped = TreeDocument(
        Split(root.feature, root.threshold, root.gt, root.le), trace.config.tree.features
    )
    real_export = replay_module.export
    for target in ("python", "c"):

        def wrong(document: TreeDocument, to: str, target: str = target, **options: Any) -> Any:
            return real_export(swapped if to == target else document, to, **options)

        monkeypatch.setattr(replay_module, "export", wrong)
        results = {r.implementation: r for r in replay_trace(trace, ["ir", "python", "c"])}
        assert results["ir"].status == "ok"
        other = "c" if target == "python" else "python"
        assert results[other].status == "ok"
        divergence = results[target].divergence
        assert divergence is not None and divergence.field == "action"
        assert trace.episodes[divergence.episode].steps[divergence.step].action != float.fromhex(
            divergence.replay
        )


def test_gymnasium_really_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    # gymnasium with a stronger engine must diverge on the state, while the rest agree.
    real = replay_module.from_gymnasium

    def stronger(gym_id: str, **options: Any) -> Any:
        env = real(gym_id, **options)
        env._unwrapped.power = 0.0016
        return env

    monkeypatch.setattr(replay_module, "from_gymnasium", stronger)
    results = {
        r.implementation: r
        for r in replay_trace(loads_trace(trace_text("MountainCarContinuous-v0")))
    }
    assert [name for name, r in results.items() if r.status != "ok"] == ["gymnasium"]
    divergence = results["gymnasium"].divergence
    assert divergence is not None and (divergence.step, divergence.field[:5]) == (0, "state")


def test_cartpole_with_other_forces_has_no_gymnasium_counterpart() -> None:
    document = TreeDocument(
        Split(2, 0.0, Leaf(-0.5), Leaf(1.0)), make("CartPoleContinuous-v1").spec.features
    )
    states = make("CartPoleContinuous-v1").initial_states("gym-seeds:0-1")
    trace = record_trace(document, "CartPoleContinuous-v1", states, horizon=30)
    results = {r.implementation: r for r in replay_trace(trace)}
    assert {name: r.status for name, r in results.items()} == {
        "ir": "ok", "python": "ok", "c": "ok", "gymnasium": "not applicable"
    }  # fmt: skip
    assert results["gymnasium"].detail == (
        "action -0.5 has no CartPole-v1 counterpart (only -1.0, 1.0)"
    )


def test_an_initial_state_that_ends_the_episode_is_recorded() -> None:
    # broccoli/mcc starts at the goal with return 100 and no action.
    document = TreeDocument(Leaf(1.0), make("broccoli/mcc").spec.features)
    trace = record_trace(document, "broccoli/mcc", [(0.5, 0.0), (-0.5, 0.0)], horizon=5)
    first, second = trace.episodes
    assert (first.initial_return, first.initial_terminated, first.steps) == (100.0, True, ())
    assert first.final_return == 100.0 and first.terminated
    assert len(second.steps) == 5 and not second.terminated
    assert second.steps[-1].return_ == second.final_return
    assert all(r.ok for r in replay_trace(trace))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", r"t\.json': \$: expected JSON text, got a syntax error"),
        ("[]", r"\$: expected a romanesco.trace/1 object, got \[\]"),
        ('{"format": "romanesco.tree/1"}', r"\$\.format: expected 'romanesco.trace/1'"),
        ('{"format": "romanesco.trace/1"}', r"\$: expected the key 'version', got an object"),
        (
            '{"format": "romanesco.trace/1", "format": "romanesco.trace/1"}',
            r"\$: expected each key once, got 'format' twice",
        ),
    ],
)
def test_malformed_files_are_format_errors(text: str, message: str) -> None:
    with pytest.raises(TraceFormatError, match=message):
        loads_trace(text, name="t.json")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda d: d["episodes"][0]["steps"][0].update(reward=0.5),
            r"steps\[0\]\.reward: expected a float.hex\(\) string, got 0.5",
        ),
        (
            lambda d: d["episodes"][0]["steps"][0].update(reward="0x1.8000p+0"),
            r"expected it written as '0x1.8000000000000p\+0', got '0x1.8000p\+0'",
        ),
        (lambda d: d.update(version=2), r"\$\.version: expected the integer 1, got 2"),
        (
            lambda d: d["config"].update(horizon=True),
            r"\$\.config\.horizon: expected an integer >= 0, got True",
        ),
    ],
    ids=["json number", "non-canonical hex", "version", "horizon"],
)
def test_well_signed_but_malformed_traces_are_format_errors(change: Any, message: str) -> None:
    with pytest.raises(TraceFormatError, match=message):
        loads_trace(edited(trace_text("broccoli/mcc"), change, recompute=True))


def test_record_trace_checks_its_arguments() -> None:
    features = make("broccoli/mcc").spec.features
    with pytest.raises(Exception, match=re.escape("tree features must be those of broccoli/mcc")):
        record_trace(TreeDocument(Leaf(1.0), ("x",)), "broccoli/mcc", [(-0.5, 0.0)], 5)
    with pytest.raises(Exception, match="horizon must be an integer >= 0, got -1"):
        record_trace(TreeDocument(Leaf(1.0), features), "broccoli/mcc", [(-0.5, 0.0)], -1)
    with pytest.raises(Exception, match=re.escape("initial_states must be rows of 2 values")):
        record_trace(TreeDocument(Leaf(1.0), features), "broccoli/mcc", [(-0.5,)], 5)
