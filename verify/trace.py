"""Trace files (``romanesco.trace/1``): a rollout recorded exactly, with a digest.

A trace records what a tree did in an environment from each initial state:
every state (all columns), the observation the tree saw, the action it took,
the reward, the running return and the termination flag, step by step.
:func:`record_trace` makes one by rolling the tree out with the IR and the
environment's kernels, with the rollout semantics of the search: the episode
starts with ``env.start``, then takes up to ``horizon`` actions while it has
not terminated.

The file is JSON. Every float is stored as its :meth:`float.hex` string
(``"-0x1.999999999999ap-4"``, ``"-0x0.0p+0"``, ``"inf"``, ``"nan"``), so it
reads back to the same float64 bits: ``-0.0`` and infinities survive, and
only a NaN's sign and payload are not kept. ``digest`` is the SHA-256 of the
canonical bytes of everything else: ``json.dumps(body, sort_keys=True,
separators=(",", ":"), ensure_ascii=True)`` encoded as UTF-8. :func:`read_trace`
checks the digest before anything else, so an edited file is refused
(:class:`TraceDigestError`) unless whoever edited it recomputed the digest;
replaying (:mod:`romanesco.verify.replay`) catches that too.

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> from romanesco.verify import loads_trace, record_trace
>>> document = TreeDocument(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)), ("position", "velocity"))
>>> trace = record_trace(document, "broccoli/mcc", [(-0.5, 0.0)], horizon=200)
>>> episode = trace.episodes[0]
>>> episode.terminated, len(episode.steps) < 200
(True, True)
>>> loads_trace(trace.dumps()) == trace
True
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from romanesco._atomic import check_member, write_text_atomic
from romanesco._budget import check_trace
from romanesco.envs import Environment, StepResult, make
from romanesco.envs import roll_out as roll_out_rows
from romanesco.errors import RomanescoError, SpecError, TraceDigestError, TraceFormatError
from romanesco.search import Result
from romanesco.tree import TreeDocument

__all__ = [
    "TRACE_FORMAT",
    "TRACE_VERSION",
    "Episode",
    "Step",
    "Trace",
    "TraceConfig",
    "TraceDigestError",
    "TraceFormatError",
    "canonical_bytes",
    "loads_trace",
    "read_trace",
    "record_trace",
    "trace_of_result",
]

#: The format tag every trace carries.
TRACE_FORMAT = "romanesco.trace/1"
#: The version of the layout below ``format``; readers refuse others.
TRACE_VERSION = 1


@dataclass(frozen=True, slots=True)
class Step:
    """One action of an episode.

    ``observation`` is what the tree saw of the state before the action;
    ``state``, ``reward``, ``return_`` (the running return, the reward
    included) and ``terminated`` are what the step produced.
    """

    observation: tuple[float, ...]
    action: float
    state: tuple[float, ...]
    reward: float
    return_: float
    terminated: bool


@dataclass(frozen=True, slots=True)
class Episode:
    """The rollout from one initial state.

    ``initial_return`` and ``initial_terminated`` are what ``env.start`` gave
    (an initial state may already end the episode); ``final_return`` and
    ``terminated`` describe the episode's end.
    """

    initial_state: tuple[float, ...]
    initial_return: float
    initial_terminated: bool
    steps: tuple[Step, ...]
    final_return: float
    terminated: bool


@dataclass(frozen=True, slots=True)
class TraceConfig:
    """What was rolled out: the tree, where, from which states, for how long.

    ``source`` is the ``romanesco.result/1`` document's config and returns
    when the trace replays a search result (``None`` for a bare tree).
    """

    env: str
    tree: TreeDocument
    initial_states: tuple[tuple[float, ...], ...]
    horizon: int
    source: dict[str, Any] | None = None


@dataclass(frozen=True, slots=True)
class Trace:
    """A recorded rollout: the config and one :class:`Episode` per initial state."""

    config: TraceConfig
    episodes: tuple[Episode, ...]
    version: str

    def body(self) -> dict[str, Any]:
        """Everything but the digest, as JSON-ready objects (floats as hex strings)."""
        config = self.config
        return {
            "format": TRACE_FORMAT,
            "version": TRACE_VERSION,
            "romanesco_version": self.version,
            "config": {
                "env": config.env,
                "tree": config.tree.to_json(),
                "initial_states": [_hex_row(state) for state in config.initial_states],
                "horizon": config.horizon,
                "source": config.source,
            },
            "episodes": [_episode_json(episode) for episode in self.episodes],
        }

    @property
    def digest(self) -> str:
        """The SHA-256 (hex) of :func:`canonical_bytes` of :meth:`body`."""
        return hashlib.sha256(canonical_bytes(self.body())).hexdigest()

    def dumps(self) -> str:
        """The trace file's text: the body plus its digest, indented."""
        document = self.body()
        document["digest"] = hashlib.sha256(canonical_bytes(document)).hexdigest()
        return json.dumps(document, indent=1, allow_nan=False) + "\n"

    def write(self, path: str | os.PathLike[str]) -> None:
        """Write the trace atomically: a reader sees no partial file."""
        write_text_atomic(path, self.dumps())


def canonical_bytes(body: dict[str, Any]) -> bytes:
    """The bytes the digest covers: sorted keys, no whitespace, ASCII, UTF-8."""
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return text.encode("utf-8")


def record_trace(
    document: TreeDocument,
    env: str | Environment,
    initial_states: Sequence[Sequence[float]] | np.ndarray,
    horizon: int,
    *,
    source: dict[str, Any] | None = None,
) -> Trace:
    """Roll ``document`` out from each initial state and record everything.

    Parameters
    ----------
    document : TreeDocument
        The tree; its feature names must be the environment's.
    env : str or Environment
        A built-in environment ID (or one made with :func:`romanesco.envs.make`).
    initial_states : array_like, shape (n, state size)
        Full state rows, as :meth:`Environment.initial_states` gives them.
    horizon : int
        Maximum number of actions per episode.
    source : dict, optional
        Recorded as the config's ``source`` (see :class:`TraceConfig`).
    """
    from romanesco import __version__

    environment = make(env) if isinstance(env, str) else env
    spec = environment.spec
    if tuple(document.features) != tuple(spec.features):
        raise SpecError(
            f"tree features must be those of {spec.id} ({', '.join(spec.features)}), "
            f"got {', '.join(document.features)}"
        )
    if not isinstance(horizon, int) or isinstance(horizon, bool) or horizon < 0:
        raise SpecError(f"horizon must be an integer >= 0, got {horizon!r}")
    states = np.asarray(initial_states, dtype=np.float64)
    if states.ndim != 2 or states.shape[0] == 0 or states.shape[1] != environment.state_size:
        raise SpecError(
            f"initial_states must be rows of {environment.state_size} values for {spec.id}, "
            f"got shape {states.shape}"
        )
    check_trace(states.shape[0], horizon, self_check=False)
    root = document.root
    episodes = roll_out(environment, lambda obs: [root.act(row) for row in obs], states, horizon)
    config = TraceConfig(
        env=spec.id,
        tree=document,
        initial_states=tuple(tuple(float(v) for v in row) for row in states),
        horizon=horizon,
        source=source,
    )
    return Trace(config, episodes, __version__)


def trace_of_result(result: Result) -> Trace:
    """The trace of a search result's tree in the result's own configuration.

    The source records the result's config and returns, so a replay can
    check that the search scored the tree it reports.
    """
    config = result.config
    source = {
        "format": "romanesco.result/1",
        "config": config.to_json(),
        "returns": [float(value).hex() for value in result.returns],
    }
    return record_trace(
        result.tree, config.env, config.initial_state_array, config.horizon, source=source
    )


#: A policy over a batch: observations (one row per running episode) -> actions.
Decide = Callable[[np.ndarray], Sequence[float]]


def roll_out(
    env: Environment,
    decide: Decide,
    initial_states: np.ndarray,
    horizon: int,
    *,
    act: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[Episode, ...]:
    """Roll out all initial states together; ``decide(observations) -> actions``.

    ``decide`` gets the observations of the episodes still running (a float64
    array, one row each) and returns one action per row. ``act``, when given,
    turns each decided action into what ``env.step`` receives (the gymnasium
    replay maps CartPole's forces to its discrete actions); the episode
    records the decided action.
    """
    n = initial_states.shape[0]
    states = np.array(initial_states, dtype=np.float64)
    start_returns, start_done = env.start(states)
    returns = np.array(start_returns, dtype=np.float64)
    done = np.array(start_done, dtype=np.bool_)
    steps: list[list[Step]] = [[] for _ in range(n)]

    def record(
        step: int,
        rows: np.ndarray,
        observations: np.ndarray,
        actions: np.ndarray,
        stepped: StepResult,
    ) -> None:
        for k, row in enumerate(rows.tolist()):
            steps[row].append(
                Step(
                    observation=tuple(float(v) for v in observations[k]),
                    action=float(actions[k]),
                    state=tuple(float(v) for v in stepped.states[k]),
                    reward=float(stepped.rewards[k]),
                    return_=float(returns[row]),
                    terminated=bool(stepped.terminated[k]),
                )
            )

    def decide_rows(rows: np.ndarray, observations: np.ndarray) -> np.ndarray:
        return np.array([float(a) for a in decide(observations)], dtype=np.float64)

    roll_out_rows(env, decide_rows, states, returns, done, horizon, act=act, after_step=record)
    return tuple(
        Episode(
            initial_state=tuple(float(v) for v in initial_states[i]),
            initial_return=float(start_returns[i]),
            initial_terminated=bool(start_done[i]),
            steps=tuple(steps[i]),
            final_return=float(returns[i]),
            terminated=bool(done[i]),
        )
        for i in range(n)
    )


def read_trace(path: str | os.PathLike[str]) -> Trace:
    """Read a trace file, checking its digest first.

    Raises
    ------
    TraceDigestError
        When the recorded digest is not that of the contents.
    TraceFormatError
        When the file cannot be read or is not ``romanesco.trace/1``.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise TraceFormatError(f"trace {str(path)!r} cannot be read: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise TraceFormatError(f"trace {str(path)!r} is not UTF-8 text: {error}") from None
    check_member(path)  # a result folder's file must be the one its manifest lists
    return loads_trace(text, name=str(path))


def loads_trace(text: str, *, name: str = "<string>") -> Trace:
    """Parse a trace's text (see :func:`read_trace`); ``name`` appears in messages."""
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise TraceFormatError(f"trace {name!r} is not JSON: {error}") from None
    if not isinstance(document, dict):
        raise TraceFormatError(
            f"trace {name!r}: $ must be an object, got {type(document).__name__}"
        )
    if document.get("format") != TRACE_FORMAT:
        raise TraceFormatError(
            f"trace {name!r}: $.format must be {TRACE_FORMAT!r}, got {document.get('format')!r}"
        )
    recorded = document.get("digest")
    if not isinstance(recorded, str):
        raise TraceFormatError(f"trace {name!r}: $.digest must be a string, got {recorded!r}")
    body = {key: value for key, value in document.items() if key != "digest"}
    actual = hashlib.sha256(canonical_bytes(body)).hexdigest()
    if actual != recorded:
        raise TraceDigestError(
            f"trace {name!r} was altered: its digest says sha256 {recorded}, "
            f"its contents hash to sha256 {actual}"
        )
    try:
        return _trace_from_json(body)
    except _Malformed as error:
        raise TraceFormatError(f"trace {name!r}: {error}") from None


class _Malformed(Exception):
    """A value at a JSON path is not what the format says."""


def _trace_from_json(body: dict[str, Any]) -> Trace:
    if body.get("version") != TRACE_VERSION:
        raise _Malformed(f"$.version must be {TRACE_VERSION}, got {body.get('version')!r}")
    config = _field(body, "config", dict, "$")
    try:
        tree = TreeDocument.from_json(_field(config, "tree", dict, "$.config"))
    except RomanescoError as error:
        raise _Malformed(f"$.config.tree: {error}") from None
    horizon = _field(config, "horizon", int, "$.config")
    source = config.get("source")
    if source is not None and not isinstance(source, dict):
        raise _Malformed(f"$.config.source must be an object or null, got {source!r}")
    initial = _field(config, "initial_states", list, "$.config")
    trace_config = TraceConfig(
        env=_field(config, "env", str, "$.config"),
        tree=tree,
        initial_states=tuple(
            _floats(row, f"$.config.initial_states[{i}]") for i, row in enumerate(initial)
        ),
        horizon=horizon,
        source=source,
    )
    episodes = _field(body, "episodes", list, "$")
    return Trace(
        trace_config,
        tuple(_episode(item, f"$.episodes[{i}]") for i, item in enumerate(episodes)),
        str(body.get("romanesco_version")),
    )


def _episode(data: Any, path: str) -> Episode:
    if not isinstance(data, dict):
        raise _Malformed(f"{path} must be an object, got {data!r}")
    steps = _field(data, "steps", list, path)
    return Episode(
        initial_state=_floats(_field(data, "initial_state", list, path), path + ".initial_state"),
        initial_return=_float(data.get("initial_return"), path + ".initial_return"),
        initial_terminated=_field(data, "initial_terminated", bool, path),
        steps=tuple(_step(item, f"{path}.steps[{t}]") for t, item in enumerate(steps)),
        final_return=_float(data.get("final_return"), path + ".final_return"),
        terminated=_field(data, "terminated", bool, path),
    )


def _step(data: Any, path: str) -> Step:
    if not isinstance(data, dict):
        raise _Malformed(f"{path} must be an object, got {data!r}")
    return Step(
        observation=_floats(_field(data, "observation", list, path), path + ".observation"),
        action=_float(data.get("action"), path + ".action"),
        state=_floats(_field(data, "state", list, path), path + ".state"),
        reward=_float(data.get("reward"), path + ".reward"),
        return_=_float(data.get("return"), path + ".return"),
        terminated=_field(data, "terminated", bool, path),
    )


def _field(data: dict[str, Any], key: str, kind: type, path: str) -> Any:
    value = data.get(key)
    # bool is an int in Python; a count must not be true or false.
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise _Malformed(f"{path}.{key} must be a {kind.__name__}, got {value!r}")
    return value


def _float(value: Any, path: str) -> float:
    if not isinstance(value, str):
        raise _Malformed(f"{path} must be a float.hex() string, got {value!r}")
    try:
        number = float.fromhex(value)
    except (ValueError, OverflowError):
        raise _Malformed(f"{path} must be a float.hex() string, got {value!r}") from None
    # Only the canonical spelling is accepted, so one float has one text (and one digest).
    if number.hex() != value:
        raise _Malformed(f"{path} must be written as {number.hex()!r}, got {value!r}")
    return number


def _floats(values: Any, path: str) -> tuple[float, ...]:
    if not isinstance(values, list):
        raise _Malformed(f"{path} must be a list, got {values!r}")
    return tuple(_float(value, f"{path}[{i}]") for i, value in enumerate(values))


def _hex_row(values: Sequence[float]) -> list[str]:
    return [float(v).hex() for v in values]


def _episode_json(episode: Episode) -> dict[str, Any]:
    return {
        "initial_state": _hex_row(episode.initial_state),
        "initial_return": episode.initial_return.hex(),
        "initial_terminated": episode.initial_terminated,
        "steps": [
            {
                "observation": _hex_row(step.observation),
                "action": step.action.hex(),
                "state": _hex_row(step.state),
                "reward": step.reward.hex(),
                "return": step.return_.hex(),
                "terminated": step.terminated,
            }
            for step in episode.steps
        ],
        "final_return": episode.final_return.hex(),
        "terminated": episode.terminated,
    }
