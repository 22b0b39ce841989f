"""Reachability of a tree policy's closed loop from a whole box of initial states.

:func:`check_reach` splits the initial box into sub-boxes and gives each one
a verdict:

``proved``
    every initial state of the sub-box reaches the goal within the horizon
    (``goal=True``), or every state its rollout visits satisfies the safe
    expression and, in an environment where terminating is failing, the
    rollout does not terminate (``safe=EXPR``). The proof pushes the whole
    sub-box through the environment as one set of affine forms with outward
    rounding (:mod:`romanesco.verify.reach_models`), forking it where it
    straddles a tree threshold (each fork takes one leaf's action, with the
    whole set: an over-approximation; cutting an affine set at the threshold
    would turn it into intervals and cost the correlations that keep it
    narrow), joining the closest forks when there are more than 32, and
    failing when a set grows wider than a quarter of a variable's scale.
``refuted``
    a concrete initial state of the sub-box (``counterexample``) whose exact
    rollout, with the environment's kernels and the tree IR, fails; it is
    recorded as a trace and replayed with the plain Python kernels (and
    gymnasium for the faithful environments) to confirm.
``unknown``
    neither, within the time budget or the finest bisection.

A sub-box the proof fails on is searched for a counterexample (its center,
its corners and random points) and bisected along its relatively widest
dimension: ``[lo, mid]`` and ``[next float after mid, hi]``, disjoint, so
that a counterexample belongs to one box only; the right half holds every
float of ``(mid, hi]`` and is measured so, so the shares add up to 1. Larger boxes go first, so the
map is refined evenly while the budget lasts.

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> root = Split(1, 0.0, Leaf(0.0), Split(0, -0.12, Leaf(1.0), Leaf(0.0)))
>>> tree = TreeDocument(root, ("position", "velocity"))
>>> report = check_reach(tree, "broccoli/mcc", (-0.52, 0.0), (-0.5, 0.0), goal=True, budget=60)
>>> round(report.proved_fraction, 12), [box.verdict for box in report.boxes]
(1.0, ['proved', 'proved'])
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs import Environment, make
from romanesco.errors import RomanescoError, SpecError
from romanesco.tree import Leaf, Node, TreeDocument

from ._interval_affine import Affine, join, renormalise
from .property import Formula
from .reach_models import MODELS, Bounds, ReachModel, State
from .reach_safe import parse_safe, safe_holds, safe_over

__all__ = ["REACH_FORMAT", "VERDICTS", "ReachBox", "ReachReport", "check_reach", "reach_names"]

#: The format tag of ``reach.json``.
REACH_FORMAT = "romanesco.reach/1"
VERDICTS = ("proved", "refuted", "unknown")
# Faithful environments whose counterexamples gymnasium itself replays.
_GYMNASIUM_REPLAY = ("MountainCarContinuous-v0", "Pendulum-v1", "CartPoleContinuous-v1")
_MAX_SETS = 32  # forks alive at once before the proof gives up on a box
_SYMBOLS = 24  # error symbols kept per set beyond the initial box's own
_TOO_WIDE = 0.25  # a set wider than this share of a variable's scale is hopeless
_REFUTE_DEPTH = 8  # bisections of a refuted box, to locate its failure on the map
_SAMPLES = 8  # random points tried per failed box, besides its center and corners


@dataclass(frozen=True, slots=True)
class ReachBox:
    """One sub-box of the initial box and its verdict.

    ``fraction`` is its share of the initial box's measure (over the
    non-degenerate dimensions); ``reason`` says why a proof failed or how the
    counterexample fails.
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    verdict: str
    counterexample: tuple[float, ...] | None
    reason: str
    fraction: float

    def to_json(self) -> dict[str, Any]:
        return {
            "lo": list(self.lo),
            "hi": list(self.hi),
            "verdict": self.verdict,
            "counterexample": None if self.counterexample is None else list(self.counterexample),
            "reason": self.reason,
            "fraction": self.fraction,
        }


@dataclass(frozen=True, slots=True)
class ReachReport:
    """What :func:`check_reach` found: the sub-boxes and their verdicts."""

    env: str
    tree: TreeDocument
    names: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    goal: bool
    safe: str | None
    horizon: int
    budget: float
    seconds: float
    boxes: tuple[ReachBox, ...]
    max_boxes: int | None = None

    def share(self, verdict: str) -> float:
        """The share of the initial box's measure with this verdict."""
        return math.fsum(box.fraction for box in self.boxes if box.verdict == verdict)

    @property
    def proved_fraction(self) -> float:
        return self.share("proved")

    @property
    def proved(self) -> bool:
        """Every sub-box proved."""
        return all(box.verdict == "proved" for box in self.boxes)

    @property
    def property_text(self) -> str:
        if self.goal:
            return f"reaches the goal within {self.horizon} actions"
        return f"stays in {self.safe} for {self.horizon} actions"

    def to_json(self) -> dict[str, Any]:
        """The ``reach.json`` document; floats are JSON numbers that read back exactly."""
        return {
            "format": REACH_FORMAT,
            "env": self.env,
            "tree": self.tree.to_json(),
            "state_variables": list(self.state_variables),
            "box": {"lo": list(self.lo), "hi": list(self.hi)},
            "property": {"goal": self.goal, "safe": self.safe, "horizon": self.horizon},
            "budget_seconds": self.budget,
            "max_boxes": self.max_boxes,
            "seconds": self.seconds,
            "proved_fraction": self.proved_fraction,
            "refuted_fraction": self.share("refuted"),
            "unknown_fraction": self.share("unknown"),
            "boxes": [box.to_json() for box in self.boxes],
        }

    @property
    def state_variables(self) -> tuple[str, ...]:
        return self.names[: len(self.lo)]

    def text(self) -> str:
        """The readable report: shares, counts and every counterexample."""
        dims = [i for i in range(len(self.lo)) if self.lo[i] < self.hi[i]]
        measure = "volume" if len(dims) > 1 else "length" if dims else "point"
        box = ", ".join(
            f"{name} in [{lo!r}, {hi!r}]"
            for name, lo, hi in zip(self.state_variables, self.lo, self.hi, strict=True)
        )
        counts = {verdict: sum(b.verdict == verdict for b in self.boxes) for verdict in VERDICTS}
        lines = [
            f"verify reach: {self.env}, the tree {self.property_text}",
            f"initial box: {box}",
            f"{len(self.boxes)} sub-boxes in {self.seconds:.1f} s (budget {self.budget:g} s)",
        ]
        for verdict in VERDICTS:
            lines.append(
                f"  {verdict:8} {100 * self.share(verdict):9.5f} % of the {measure}"
                f" ({counts[verdict]} boxes)"
            )
        refuted = [b for b in self.boxes if b.verdict == "refuted"]
        if refuted:
            lines.append("counterexamples (exact rollouts, replayed):")
            for b in refuted:
                assert b.counterexample is not None
                state = ", ".join(
                    f"{name} = {value!r}"
                    for name, value in zip(self.state_variables, b.counterexample, strict=True)
                )
                lines.append(f"  {state}: {b.reason}")
        unknown = [b for b in self.boxes if b.verdict == "unknown"]
        if unknown:
            reasons: dict[str, int] = {}
            for b in unknown:
                reasons[b.reason] = reasons.get(b.reason, 0) + 1
            lines.append("unknown boxes, why the proof stopped:")
            for reason, count in sorted(reasons.items(), key=lambda item: -item[1]):
                lines.append(f"  {count} x {reason}")
            hull = ", ".join(
                f"{self.state_variables[i]} in [{min(b.lo[i] for b in unknown)!r}, "
                f"{max(b.hi[i] for b in unknown)!r}]"
                for i in dims
            )
            lines.append(f"  all of them within {hull}")
        return "\n".join(lines) + "\n"


def reach_names(env: Environment) -> tuple[str, ...]:
    """Names a ``--safe`` expression may use: the state variables, then the other features."""
    spec = env.spec
    extra = tuple(name for name in spec.features if name not in spec.state_variables)
    return tuple(spec.state_variables) + extra


@dataclass(frozen=True, slots=True)
class _Problem:
    env: Environment
    model: ReachModel
    root: Node
    document: TreeDocument
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    formula: Formula | None
    goal: bool
    horizon: int
    fails_on_termination: bool


def check_reach(
    document: TreeDocument,
    env: str,
    lo: Sequence[float],
    hi: Sequence[float],
    *,
    goal: bool = False,
    safe: str | None = None,
    horizon: int | None = None,
    budget: float = 60.0,
    max_boxes: int | None = None,
    seed: int = 0,
) -> ReachReport:
    """Prove or refute, box by box, that the tree's rollouts from ``[lo, hi]`` satisfy the property.

    Parameters
    ----------
    document : TreeDocument
        The tree; its features must be the environment's.
    env : str
        An environment ID of :data:`~romanesco.verify.reach_models.MODELS`.
    lo, hi : sequence of float
        The initial box over the environment's state variables; ``lo == hi``
        fixes a variable.
    goal : bool
        Prove that every rollout reaches the goal within ``horizon`` actions.
    safe : str, optional
        Prove that every visited state satisfies this expression (see
        :mod:`romanesco.verify.reach_safe`); exactly one of ``goal`` and
        ``safe``.
    horizon : int, optional
        Actions per rollout (default: the environment's horizon).
    budget : float
        Seconds to spend; boxes left when it runs out are ``unknown``.
    max_boxes : int, optional
        At most this many proof attempts (one per sub-box tried), a budget
        that, unlike seconds, gives the same report on every machine; boxes
        left when it runs out are ``unknown``.
    seed : int
        Seed of the random points tried for counterexamples.
    """
    problem = _problem(document, env, lo, hi, goal, safe, horizon, budget)
    if max_boxes is not None and (
        isinstance(max_boxes, bool) or not isinstance(max_boxes, int) or max_boxes < 1
    ):
        raise SpecError(f"--max-boxes must be a whole number >= 1, got {max_boxes!r}")
    attempts = 0
    started = time.monotonic()
    deadline = started + budget
    rng = np.random.default_rng(seed)
    dims = [i for i in range(len(problem.lo)) if problem.lo[i] < problem.hi[i]]
    counter = itertools.count()
    queue: list[
        tuple[float, int, tuple[float, ...], tuple[float, ...], int, tuple[float, ...] | None]
    ]
    queue = [(-1.0, next(counter), problem.lo, problem.hi, 0, None)]
    boxes: list[ReachBox] = []
    confirmed: dict[tuple[float, ...], str] = {}
    while queue:
        negative_share, _, box_lo, box_hi, depth, known = heapq.heappop(queue)
        share = -negative_share
        if time.monotonic() > deadline and known is None:
            boxes.append(ReachBox(box_lo, box_hi, "unknown", None, "budget ran out", share))
            continue
        if max_boxes is not None and attempts >= max_boxes and known is None:
            boxes.append(ReachBox(box_lo, box_hi, "unknown", None, "box limit reached", share))
            continue
        reason: str | None = "a counterexample inside"
        if known is None:
            attempts += 1
            reason = _prove(problem, box_lo, box_hi, deadline)
            if reason is None:
                boxes.append(ReachBox(box_lo, box_hi, "proved", None, "", share))
                continue
            known = _search(problem, box_lo, box_hi, rng)
        splittable = _splittable(box_lo, box_hi, dims)
        if splittable and (known is None or depth < _REFUTE_DEPTH) and reason != "budget ran out":
            for child_lo, child_hi, part in _halves(problem, box_lo, box_hi, dims):
                inside = known is not None and all(
                    a <= v <= b for a, v, b in zip(child_lo, known, child_hi, strict=True)
                )
                child_share = share * part
                entry = (-child_share, next(counter), child_lo, child_hi, depth + 1)
                heapq.heappush(queue, (*entry, known if inside else None))
            continue
        if known is not None:
            if known not in confirmed:
                confirmed[known] = _confirm(problem, known)
            boxes.append(ReachBox(box_lo, box_hi, "refuted", known, confirmed[known], share))
        else:
            boxes.append(ReachBox(box_lo, box_hi, "unknown", None, reason or "", share))
    boxes.sort(key=lambda box: (box.lo, box.hi))
    return ReachReport(
        env=problem.env.spec.id,
        tree=document,
        names=reach_names(problem.env),
        lo=problem.lo,
        hi=problem.hi,
        goal=goal,
        safe=safe,
        horizon=problem.horizon,
        budget=float(budget),
        seconds=time.monotonic() - started,
        boxes=tuple(boxes),
        max_boxes=max_boxes,
    )


def _problem(
    document: TreeDocument,
    env_id: str,
    lo: Sequence[float],
    hi: Sequence[float],
    goal: bool,
    safe: str | None,
    horizon: int | None,
    budget: float,
) -> _Problem:
    if env_id not in MODELS:
        raise SpecError(f"--env: verify reach supports {', '.join(MODELS)}, got {env_id!r}")
    env = make(env_id)
    spec = env.spec
    names = spec.state_variables
    lows, highs = tuple(float(v) for v in lo), tuple(float(v) for v in hi)
    if len(lows) != len(names) or len(highs) != len(names):
        raise SpecError(
            f"--box: {spec.id} has {len(names)} state variables ({', '.join(names)}), "
            f"got {len(lows)} ranges"
        )
    for name, a, b in zip(names, lows, highs, strict=True):
        if not (math.isfinite(a) and math.isfinite(b)) or a > b:
            raise SpecError(f"--box: {name} needs finite LO <= HI, got {a!r}:{b!r}")
    if goal == (safe is not None):
        raise SpecError("give exactly one of --goal and --safe EXPR")
    if goal and not spec.goal:
        raise SpecError(
            f"--goal: {spec.id} has no goal (its episodes end by failing); use --safe EXPR"
        )
    if tuple(document.features) != tuple(spec.features):
        raise SpecError(
            f"TREE: its features must be those of {spec.id} ({', '.join(spec.features)}), "
            f"got {', '.join(document.features)}"
        )
    formula = None if safe is None else parse_safe(safe, reach_names(env))
    steps = spec.horizon if horizon is None else horizon
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 0:
        raise SpecError(f"--horizon must be a whole number >= 0, got {horizon!r}")
    if not (isinstance(budget, int | float) and math.isfinite(budget) and budget > 0):
        raise SpecError(f"--budget must be a number of seconds > 0, got {budget!r}")
    return _Problem(
        env=env,
        model=MODELS[env_id],
        root=document.root,
        document=document,
        lo=lows,
        hi=highs,
        formula=formula,
        goal=goal,
        horizon=steps,
        fails_on_termination=not spec.goal,
    )


def _splittable(lo: tuple[float, ...], hi: tuple[float, ...], dims: list[int]) -> bool:
    return any(math.nextafter(lo[i], math.inf) < hi[i] for i in dims)


def _halves(
    problem: _Problem, lo: tuple[float, ...], hi: tuple[float, ...], dims: list[int]
) -> list[tuple[tuple[float, ...], tuple[float, ...], float]]:
    def width(i: int) -> float:
        if math.nextafter(lo[i], math.inf) >= hi[i]:
            return -1.0
        return (hi[i] - lo[i]) / (problem.hi[i] - problem.lo[i])

    axis = max(dims, key=width)
    mid = lo[axis] + (hi[axis] - lo[axis]) / 2.0
    left_hi = list(hi)
    left_hi[axis] = mid
    right_lo = list(lo)
    right_lo[axis] = math.nextafter(mid, math.inf)
    # The right half holds every float of (mid, hi]: it is measured from mid, so
    # that the halves' shares add up to the parent's.
    left = (mid - lo[axis]) / (hi[axis] - lo[axis])
    return [(lo, tuple(left_hi), left), (tuple(right_lo), hi, 1.0 - left)]


def _actions(node: Node, observation: list[Bounds]) -> list[float]:
    """The actions of every leaf some observation of the set reaches (``<=`` goes to ``le``)."""
    if isinstance(node, Leaf):
        return [node.action]
    low, high = observation[node.feature]
    if high <= node.threshold:
        return _actions(node.le, observation)
    if low > node.threshold:
        return _actions(node.gt, observation)
    found = _actions(node.le, observation)
    return found + [a for a in _actions(node.gt, observation) if a not in found]


def _initial_set(problem: _Problem, lo: tuple[float, ...], hi: tuple[float, ...]) -> State:
    dims = [i for i in range(len(lo)) if lo[i] < hi[i]]
    row = problem.env.make_state(lo)
    state = [Affine.constant(float(v)) for v in row]
    for symbol, i in enumerate(dims):
        state[i] = Affine.box(lo[i], hi[i], symbol=symbol, symbols=len(dims))
    return state


def _set_values(problem: _Problem, state: State) -> list[Bounds]:
    count = len(problem.lo)
    values = [x.bounds() for x in state[:count]]
    observed = problem.model.observe(state)
    spec = problem.env.spec
    for name, bounds in zip(spec.features, observed, strict=True):
        if name not in spec.state_variables:
            values.append(bounds)
    return values


def _prove(
    problem: _Problem, lo: tuple[float, ...], hi: tuple[float, ...], deadline: float
) -> str | None:
    """None when the property is proved for the box, else why the proof stopped."""
    keep = sum(1 for i in range(len(lo)) if lo[i] < hi[i])
    model = problem.model
    try:
        state = _initial_set(problem, lo, hi)
        reason = _admit(problem, state, model.start(state), 0)
        if reason is not None:
            return reason
        frontier = [] if problem.goal and model.start(state) is True else [state]
        for step in range(problem.horizon):
            if not frontier:
                return None
            if time.monotonic() > deadline:
                return "budget ran out"
            successors: list[State] = []
            for current in frontier:
                for action in _actions(problem.root, model.observe(current)):
                    after, terminated = model.step(current, action)
                    after = renormalise(after, keep=keep, most=keep + _SYMBOLS)
                    reason = _admit(problem, after, terminated, step + 1)
                    if reason is not None:
                        return reason
                    if not (terminated is True and not problem.fails_on_termination):
                        successors.append(after)
            if len(successors) > _MAX_SETS:
                successors = _merged(successors, model.scales, _MAX_SETS // 2)
            for current in successors:
                for x, scale in zip(current, model.scales, strict=False):
                    if x.radius() > _TOO_WIDE * scale:
                        return f"the set grew too wide at step {step + 1}"
            frontier = successors
    except (OverflowError, ZeroDivisionError) as error:
        return f"the enclosure broke down: {error}"
    if problem.goal and frontier:
        return f"may not reach the goal within {problem.horizon} actions"
    return None


def _merged(sets: list[State], scales: tuple[float, ...], most: int) -> list[State]:
    """Join the closest sets (centers, relative to the scales) until at most ``most`` remain."""
    sets = list(sets)
    while len(sets) > most:
        best = (math.inf, 0, 1)
        for i, j in itertools.combinations(range(len(sets)), 2):
            distance = sum(
                abs(x.center - y.center) / scale
                for x, y, scale in zip(sets[i], sets[j], scales, strict=False)
            )
            best = min(best, (distance, i, j))
        _, i, j = best
        merged = join(sets[i], sets[j])
        sets = [s for k, s in enumerate(sets) if k not in (i, j)] + [merged]
    return sets


def _admit(problem: _Problem, state: State, terminated: bool | None, step: int) -> str | None:
    """Why a reached set is not known to be fine, or None."""
    if problem.formula is not None:
        if safe_over(problem.formula, _set_values(problem, state)) is not True:
            return f"may leave the safe set at step {step}"
        if problem.fails_on_termination and terminated is not False:
            return f"may terminate (fail) at step {step}"
    return None


def _values(problem: _Problem, states: np.ndarray) -> np.ndarray:
    """State variables then the other features, one row per state."""
    spec = problem.env.spec
    count = len(problem.lo)
    observed = problem.env.observe(states)
    extra = [k for k, name in enumerate(spec.features) if name not in spec.state_variables]
    return np.hstack([states[:, :count], observed[:, extra]])


def _failures(problem: _Problem, initial: np.ndarray) -> list[str | None]:
    """Run every initial state exactly; why each fails (None when it satisfies the property)."""
    env = problem.env
    states = np.array(initial, dtype=np.float64)
    n = states.shape[0]
    why: list[str | None] = [None] * n
    _, done = env.start(states)
    done = np.array(done, dtype=np.bool_)

    def check(rows: np.ndarray, terminated: np.ndarray, step: int) -> None:
        if problem.formula is None:
            return
        values = _values(problem, states[rows])
        for k, row in enumerate(rows.tolist()):
            if why[row] is not None:
                continue
            if not safe_holds(problem.formula, tuple(float(v) for v in values[k])):
                why[row] = f"leaves the safe set at step {step}"
            elif problem.fails_on_termination and terminated[k]:
                why[row] = f"terminates (fails) at step {step}"

    check(np.arange(n), done, 0)
    if problem.fails_on_termination:
        done = np.array([w is not None for w in why], dtype=np.bool_)
    for step in range(1, problem.horizon + 1):
        active = np.flatnonzero(~done)
        if active.size == 0:
            break
        actions = problem.root.act_batch(env.observe(states[active]))
        stepped = env.step(states[active], actions)
        states[active] = stepped.states
        check(active, stepped.terminated, step)
        done[active] = stepped.terminated
        if problem.formula is not None:
            done |= np.array([w is not None for w in why], dtype=np.bool_)
    if problem.goal:
        for row in range(n):
            if why[row] is None and not done[row]:
                why[row] = f"does not reach the goal within {problem.horizon} actions"
    return why


def _search(
    problem: _Problem, lo: tuple[float, ...], hi: tuple[float, ...], rng: np.random.Generator
) -> tuple[float, ...] | None:
    """A concrete initial state of the box whose exact rollout fails, or None."""
    dims = [i for i in range(len(lo)) if lo[i] < hi[i]]
    points: list[tuple[float, ...]] = [tuple(lo[i] + (hi[i] - lo[i]) / 2.0 for i in range(len(lo)))]
    if len(dims) <= 4:
        for corner in itertools.product((0, 1), repeat=len(dims)):
            values = list(lo)
            for bit, i in zip(corner, dims, strict=True):
                values[i] = hi[i] if bit else lo[i]
            points.append(tuple(values))
    for _ in range(_SAMPLES):
        points.append(tuple(float(v) for v in rng.uniform(lo, hi)))
    points = [tuple(min(max(v, a), b) for v, a, b in zip(p, lo, hi, strict=True)) for p in points]
    rows = np.array([problem.env.make_state(p) for p in points])
    for candidate, reason in zip(points, _failures(problem, rows), strict=True):
        if reason is not None:
            return candidate
    return None


def _confirm(problem: _Problem, point: tuple[float, ...]) -> str:
    """Record the counterexample's rollout as a trace, re-check it, replay it; its failure."""
    from .replay import replay_trace
    from .trace import record_trace

    row = problem.env.make_state(point)
    trace = record_trace(problem.document, problem.env.spec.id, row[None, :], problem.horizon)
    episode = trace.episodes[0]
    states = np.array([episode.initial_state] + [step.state for step in episode.steps])
    flags = [episode.initial_terminated] + [step.terminated for step in episode.steps]
    reason = _episode_failure(problem, states, flags, episode.terminated)
    if reason is None:
        raise RomanescoError(
            f"internal error: the counterexample {point!r} satisfies the property when replayed"
        )
    implementations = ["ir"]
    if problem.env.spec.id in _GYMNASIUM_REPLAY:
        implementations.append("gymnasium")
    for result in replay_trace(trace, implementations):
        if result.status not in ("ok", "not applicable"):
            raise RomanescoError(
                f"internal error: the counterexample {point!r} does not replay with "
                f"{result.implementation}: {result.status}: {result.detail}"
            )
    replayed = "; replayed by " + " and ".join(implementations)
    return reason + replayed


def _episode_failure(
    problem: _Problem, states: np.ndarray, flags: list[bool], terminated: bool
) -> str | None:
    """How a recorded episode fails the property, or None."""
    if problem.formula is not None:
        values = _values(problem, states)
        for step in range(states.shape[0]):
            if not safe_holds(problem.formula, tuple(float(v) for v in values[step])):
                return f"leaves the safe set at step {step}"
            if problem.fails_on_termination and flags[step]:
                return f"terminates (fails) at step {step}"
        return None
    if not terminated:
        return f"does not reach the goal within {problem.horizon} actions"
    return None
