"""Replay a trace with independent implementations and find the first divergence.

Four implementations replay a :class:`~romanesco.verify.trace.Trace`:

=============  ==================================================================
``ir``         the tree IR (:meth:`Node.act`) with the environment's plain Python
               kernels (the recorder used the numba-compiled ones)
``python``     the exported Python module, imported, deciding every action
``c``          the exported C (double) compiled by a real compiler and called
               through ctypes at every step; the environment stays romanesco's
``gymnasium``  gymnasium's own environment (``MountainCarContinuous-v0``,
               ``Pendulum-v1``, ``CartPole-v1``) through
               :func:`romanesco.envs.from_gymnasium`, the IR deciding
=============  ==================================================================

Each must reproduce every state, observation, action, reward, running return
and termination flag of the trace bit for bit (compared as :meth:`float.hex`
strings, so ``-0.0`` differs from ``0.0``). An implementation that does not
apply says why: the paper's environments have no gymnasium counterpart, and
``CartPoleContinuous-v1`` has one only when every action is ``+1`` or ``-1``
(CartPole-v1's actions 1 and 0). A trace that replays a search result is also
checked against the returns the search reported.

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> from romanesco.verify import record_trace, replay_trace
>>> document = TreeDocument(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)), ("position", "velocity"))
>>> trace = record_trace(document, "broccoli/mcc", [(-0.5, 0.0)], horizon=200)
>>> [(r.implementation, r.status) for r in replay_trace(trace, ["ir", "gymnasium"])]
[('ir', 'ok'), ('gymnasium', 'not applicable')]
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs import from_gymnasium, make
from romanesco.errors import ExportError, SpecError
from romanesco.exporters import export

from ._run import available_compilers, imported_python, loaded_c
from .trace import Episode, Trace, roll_out

__all__ = ["IMPLEMENTATIONS", "Divergence", "ReplayResult", "first_divergence", "replay_trace"]

#: Every replay implementation, in the order they run.
IMPLEMENTATIONS = ("ir", "python", "c", "gymnasium")


@dataclass(frozen=True, slots=True)
class Divergence:
    """Where a replay first differs from the trace, with both values as hex strings."""

    episode: int
    step: int | None  # None: before the first action (the start of the episode)
    field: str
    trace: str
    replay: str

    def __str__(self) -> str:
        where = "at the start" if self.step is None else f"at step {self.step}"
        return (
            f"episode {self.episode} {where}: {self.field} is {self.replay} in the replay, "
            f"{self.trace} in the trace"
        )


@dataclass(frozen=True, slots=True)
class ReplayResult:
    """One implementation's replay: ``ok``, ``diverged``, ``failed`` or ``not applicable``.

    ``failed`` means the implementation could not run (a compiler refused the
    C export, the Python export raised); ``detail`` says why.
    """

    implementation: str
    status: str
    detail: str = ""
    divergence: Divergence | None = None

    @property
    def ok(self) -> bool:
        """True when the replay agreed or does not apply."""
        return self.status in ("ok", "not applicable")


# A check of one field: the divergence, or None when the two runs agree.
Found = Divergence | None


def replay_trace(
    trace: Trace,
    implementations: Sequence[str] = IMPLEMENTATIONS,
    *,
    compiler: str | None = None,
) -> list[ReplayResult]:
    """Replay ``trace`` with each implementation; plus ``result`` for a search result's trace.

    Parameters
    ----------
    trace : Trace
        A trace, typically from :func:`~romanesco.verify.read_trace`.
    implementations : sequence of str
        Names from :data:`IMPLEMENTATIONS`.
    compiler : str, optional
        The C compiler (default: gcc, else clang).
    """
    for name in implementations:
        if name not in IMPLEMENTATIONS:
            raise SpecError(
                f"implementations must be among {', '.join(IMPLEMENTATIONS)}, got {name!r}"
            )
    spec = make(trace.config.env).spec  # an unknown environment is bad input, before any replay
    features = trace.config.tree.features
    if tuple(features) != tuple(spec.features):
        # A tree reading obs[i] under another name than the environment's is not the tree
        # that was recorded for it (swapped names read the same indices, meaning otherwise).
        return [
            ReplayResult(
                "features",
                "diverged",
                f"$.config.tree.features: {', '.join(features)}, "
                f"not {spec.id}'s {', '.join(spec.features)}",
            )
        ]
    results = [_replay_or_fail(trace, name, compiler) for name in implementations]
    source = trace.config.source
    if source is not None:
        results.append(_check_source(trace, source))
    return results


def _replay_or_fail(trace: Trace, name: str, compiler: str | None) -> ReplayResult:
    try:
        return _replay_one(trace, name, compiler)
    except (ExportError, SpecError) as error:
        return ReplayResult(name, "failed", f"cannot run: {error}")


def _replay_one(trace: Trace, name: str, compiler: str | None) -> ReplayResult:
    config = trace.config
    states = np.array(config.initial_states, dtype=np.float64)
    document = config.tree
    root = document.root

    def by_ir(observations: np.ndarray) -> list[float]:
        return [root.act(row) for row in observations]

    if name == "ir":
        episodes = roll_out(make(config.env, compiled=False), by_ir, states, config.horizon)
        return _compare(name, trace, episodes, "tree IR, plain Python kernels")
    if name == "python":
        text = str(export(document, "python", name="policy"))
        with imported_python(text, "policy") as policy:

            def by_python(observations: np.ndarray) -> list[float]:
                actions = []
                for row in observations.tolist():
                    action = policy(row)
                    if not isinstance(action, float):
                        raise SpecError(f"the python export returned {action!r}, not a float")
                    actions.append(action)
                return actions

            episodes = roll_out(make(config.env), by_python, states, config.horizon)
        return _compare(name, trace, episodes, "exported module, imported")
    if name == "c":
        compilers = [compiler] if compiler else available_compilers()[:1]
        if not compilers:
            return ReplayResult(name, "not applicable", "no C compiler (gcc or clang) on PATH")
        text = str(export(document, "c", name="policy", c_type="double"))
        with loaded_c(text, "policy", "f64", "f64", compilers[0]) as batch:
            episodes = roll_out(
                make(config.env), lambda obs: batch(obs).tolist(), states, config.horizon
            )
        return _compare(name, trace, episodes, f"{compilers[0]} -O2, ctypes, every step")
    return _replay_gymnasium(trace, by_ir)


def _replay_gymnasium(trace: Trace, by_ir: Callable[[np.ndarray], list[float]]) -> ReplayResult:
    config = trace.config
    ours = make(config.env)
    replay = ours.gymnasium_replay
    if replay is None:
        return ReplayResult(
            "gymnasium", "not applicable", f"{config.env} has no gymnasium counterpart"
        )
    gym_id = replay.id
    act = None
    values = replay.discrete_actions
    if values is not None:
        # Bit for bit: -0.0 is not the action 0.0.
        index = {float(value).hex(): i for i, value in enumerate(values)}
        for episode in trace.episodes:
            for step in episode.steps:
                if step.action.hex() not in index:
                    return ReplayResult(
                        "gymnasium",
                        "not applicable",
                        f"action {step.action!r} has no {gym_id} counterpart "
                        f"(only {', '.join(repr(v) for v in values)})",
                    )

        def act(actions: np.ndarray) -> np.ndarray:
            # The action's place in the declared values is gymnasium's action index.
            return np.array([float(index[float(a).hex()]) for a in actions])

    with _quiet_gymnasium():
        env = from_gymnasium(gym_id, goal=ours.spec.goal)
        # Whether our state already ends with the column the adapter adds (1.0 when
        # gymnasium holds the state as float32); otherwise it is appended, then dropped.
        flagged = ours.state_size == env.state_size
        states = np.array(config.initial_states, dtype=np.float64)
        if not flagged:
            # The adapter's last column says gymnasium holds float64 (0), as after reset.
            states = np.column_stack([states, np.zeros(states.shape[0])])
        episodes = roll_out(env, by_ir, states, config.horizon, act=act)
    if not flagged:
        episodes = tuple(_drop_flag(episode) for episode in episodes)
    return _compare("gymnasium", trace, episodes, f"gymnasium {gym_id}, the IR deciding")


@contextlib.contextmanager
def _quiet_gymnasium() -> Iterator[None]:
    import warnings

    with warnings.catch_warnings():
        # Stepping the unwrapped environment from a set state is the point here.
        warnings.simplefilter("ignore")
        yield


def _drop_flag(episode: Episode) -> Episode:
    from dataclasses import replace

    return replace(
        episode,
        initial_state=episode.initial_state[:-1],
        steps=tuple(replace(step, state=step.state[:-1]) for step in episode.steps),
    )


def _compare(name: str, trace: Trace, episodes: Sequence[Episode], how: str) -> ReplayResult:
    divergence = first_divergence(trace.episodes, episodes)
    if divergence is None:
        return ReplayResult(name, "ok", how)
    return ReplayResult(name, "diverged", str(divergence), divergence)


def first_divergence(recorded: Sequence[Episode], replayed: Sequence[Episode]) -> Divergence | None:
    """The first field, in the order the rollout produces them, where two runs differ."""
    if len(recorded) != len(replayed):
        return Divergence(0, None, "number of episodes", str(len(recorded)), str(len(replayed)))
    for index, (want, got) in enumerate(zip(recorded, replayed, strict=True)):
        found = _first_in_episode(index, want, got)
        if found is not None:
            return found
    return None


def _first_in_episode(index: int, want: Episode, got: Episode) -> Divergence | None:
    def row(step: int | None, field: str, a: Sequence[float], b: Sequence[float]) -> Found:
        if len(a) != len(b):
            return Divergence(index, step, f"{field} length", str(len(a)), str(len(b)))
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if _bits(x) != _bits(y):
                return Divergence(index, step, f"{field}[{i}]", _bits(x), _bits(y))
        return None

    def number(step: int | None, field: str, a: float, b: float) -> Found:
        return None if _bits(a) == _bits(b) else Divergence(index, step, field, _bits(a), _bits(b))

    def flag(step: int | None, field: str, a: bool, b: bool) -> Found:
        return None if a is b else Divergence(index, step, field, str(a), str(b))

    found = (
        row(None, "initial state", want.initial_state, got.initial_state)
        or number(None, "initial return", want.initial_return, got.initial_return)
        or flag(None, "initial terminated", want.initial_terminated, got.initial_terminated)
    )
    if found:
        return found
    for t, (a, b) in enumerate(zip(want.steps, got.steps, strict=False)):
        found = (
            row(t, "observation", a.observation, b.observation)
            or number(t, "action", a.action, b.action)
            or row(t, "state", a.state, b.state)
            or number(t, "reward", a.reward, b.reward)
            or number(t, "return", a.return_, b.return_)
            or flag(t, "terminated", a.terminated, b.terminated)
        )
        if found:
            return found
    if len(want.steps) != len(got.steps):
        step = min(len(want.steps), len(got.steps))
        return Divergence(
            index, step, "number of actions", str(len(want.steps)), str(len(got.steps))
        )
    return number(None, "final return", want.final_return, got.final_return) or flag(
        None, "terminated", want.terminated, got.terminated
    )


def _check_source(trace: Trace, source: dict[str, Any]) -> ReplayResult:
    """The trace must roll out the search result's own config and reach its returns.

    The trace's reader has checked the source's shape (a result's config and returns).
    """
    name = "result"
    config = source["config"]
    expected = (
        trace.config.env,
        trace.config.horizon,
        [[_bits(v) for v in row] for row in trace.config.initial_states],
    )
    claimed = (
        config["env"],
        config["horizon"],
        [[_bits(v) for v in row] for row in config["initial_states"]["states"]],
    )
    if claimed != expected:
        return ReplayResult(
            name,
            "diverged",
            "the source result's env, horizon and initial states are not the trace's",
        )
    returns = source["returns"]
    if len(returns) != len(trace.episodes):
        return ReplayResult(
            name, "diverged", f"the source result lists {len(returns)} returns, one per episode"
        )
    for index, (text, episode) in enumerate(zip(returns, trace.episodes, strict=True)):
        if text != _bits(episode.final_return):
            divergence = Divergence(
                index, None, "the search's return", _bits(episode.final_return), str(text)
            )
            return ReplayResult(name, "diverged", str(divergence), divergence)
    return ReplayResult(name, "ok", "the search's config and returns are the trace's")


def _bits(value: float) -> str:
    return float(value).hex()
