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
from typing import Any

import numpy as np

from romanesco._atomic import write_text_atomic
from romanesco._budget import check_trace
from romanesco._documents import (
    AnyOf,
    Array,
    Boolean,
    Document,
    HexFloat,
    Integer,
    Null,
    Object,
    Reader,
    Text,
    check_format,
    document_schema,
    parse,
    read_text,
)
from romanesco.envs import Environment, StepResult, make
from romanesco.envs import roll_out as roll_out_rows
from romanesco.errors import RomanescoError, SpecError, TraceDigestError, TraceFormatError
from romanesco.search import RESULT_FORMAT, Result
from romanesco.tree import TREE_FORMAT, TreeDocument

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

_TREE = document_schema(TREE_FORMAT)
_HEX = HexFloat()
_ROW = Array(_HEX)
_STEP = Object(
    {
        "observation": _ROW,
        "action": _HEX,
        "state": _ROW,
        "reward": _HEX,
        "return": _HEX,
        "terminated": Boolean(),
    }
)
_EPISODE = Object(
    {
        "initial_state": _ROW,
        "initial_return": _HEX,
        "initial_terminated": Boolean(),
        "steps": Array(_STEP),
        "final_return": _HEX,
        "terminated": Boolean(),
    }
)
#: What a trace of a search result records of it (see :func:`trace_of_result`).
_SOURCE = Object(
    {
        "format": Text((RESULT_FORMAT,)),
        # A result's config, read as a result reads it.
        "config": document_schema(RESULT_FORMAT).root.required["config"],
        "returns": Array(_HEX),
    }
)

#: The shape of ``romanesco.trace/1`` (see :mod:`romanesco._documents`).
TRACE_DOCUMENT = Document(
    TRACE_FORMAT,
    Object(
        {
            "format": Text((TRACE_FORMAT,)),
            "version": Integer(minimum=TRACE_VERSION, maximum=TRACE_VERSION),
            "romanesco_version": Text(non_empty=True),
            "config": Object(
                {
                    "env": Text(non_empty=True),
                    "tree": _TREE.root,
                    "initial_states": Array(_ROW, min_items=1),
                    "horizon": Integer(minimum=0),
                    "source": AnyOf((_SOURCE, Null()), "a result's config and returns, or null"),
                }
            ),
            "episodes": Array(_EPISODE, min_items=1),
            "digest": Text(),
        }
    ),
    "A rollout recorded exactly: the tree, the environment, the initial states and the "
    "horizon (and, for the trace of a search result, that result's config and returns), "
    "then per initial state every observation, action, state, reward, running return and "
    "termination flag. Every float is its float.hex() string, so -0.0 and infinities "
    "survive. digest is the SHA-256 of everything else as canonical JSON (sorted keys, no "
    "whitespace, ASCII).",
    _TREE.refs,
)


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
        "format": RESULT_FORMAT,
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
    reader = Reader(TraceFormatError, f"trace {str(path)!r}")
    return _trace_from_text(read_text(path, reader), reader)


def loads_trace(text: str, *, name: str = "<string>") -> Trace:
    """Parse a trace's text (see :func:`read_trace`); ``name`` appears in messages."""
    return _trace_from_text(text, Reader(TraceFormatError, f"trace {name!r}"))


def _trace_from_text(text: str, reader: Reader) -> Trace:
    document = check_format(reader, parse(text, reader), TRACE_FORMAT)
    # The shape first (a key given twice would make the digest cover another document).
    reader.check(TRACE_DOCUMENT.root, document)
    recorded = document["digest"]
    body = {key: value for key, value in document.items() if key != "digest"}
    actual = hashlib.sha256(canonical_bytes(body)).hexdigest()
    if actual != recorded:
        raise TraceDigestError(
            f"{reader.name} was altered: its digest says sha256 {recorded}, "
            f"its contents hash to sha256 {actual}"
        )
    config = body["config"]
    try:
        tree = TreeDocument.from_json(config["tree"])
    except RomanescoError as error:
        # The tree's own paths start at its "$"; here it is "$.config.tree".
        where, _, message = str(error).partition(": ")
        raise reader.fail("$.config.tree" + where.removeprefix("$"), message) from None
    return Trace(
        TraceConfig(
            env=config["env"],
            tree=tree,
            initial_states=tuple(_floats(row) for row in config["initial_states"]),
            horizon=config["horizon"],
            source=config["source"],
        ),
        tuple(_episode(item) for item in body["episodes"]),
        body["romanesco_version"],
    )


def _episode(data: dict[str, Any]) -> Episode:
    return Episode(
        initial_state=_floats(data["initial_state"]),
        initial_return=float.fromhex(data["initial_return"]),
        initial_terminated=data["initial_terminated"],
        steps=tuple(
            Step(
                observation=_floats(step["observation"]),
                action=float.fromhex(step["action"]),
                state=_floats(step["state"]),
                reward=float.fromhex(step["reward"]),
                return_=float.fromhex(step["return"]),
                terminated=step["terminated"],
            )
            for step in data["steps"]
        ),
        final_return=float.fromhex(data["final_return"]),
        terminated=data["terminated"],
    )


def _floats(values: list[str]) -> tuple[float, ...]:
    return tuple(float.fromhex(value) for value in values)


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
