"""The paper's four experiments and the discretiser comparison, as tables and plots.

Each experiment is a function of the environments to run (None: the
paper's set for it), ``quick`` (tiny settings for CI) and :class:`Hooks`
(progress), returning a :class:`Report`: CSV rows, a Markdown table beside
the paper's figures (:mod:`romanesco.experiments._paper`), PNG plots and the
checks that failed. :data:`EXPERIMENTS` maps names to them; the command line
(``romanesco experiment NAME``) writes a report with :meth:`Report.write`.

Examples
--------
>>> report = run_experiment("exp2", envs=("broccoli/penc",), quick=True)
>>> [row["discretisation"] for row in report.rows]
['uniform', 'geo-progression', 'geo-recession']
>>> sorted(report.files)
['exp2-seconds.png', 'exp2-trees.png', 'exp2.csv', 'exp2.md']
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from romanesco.errors import SpecError
from romanesco.experiments import _compare, _exp1, _exp2, _exp3, _exp4
from romanesco.experiments._machine import machine, machine_text
from romanesco.experiments._report import Hooks, Report
from romanesco.experiments._settings import (
    CHEAP_TREES_GRIDS,
    FAITHFUL,
    FAITHFUL_QUICK,
    PAPER,
    PAPER_QUICK,
    Setting,
)

__all__ = [
    "CHEAP_TREES_GRIDS",
    "EXPERIMENTS",
    "FAITHFUL",
    "FAITHFUL_QUICK",
    "PAPER",
    "PAPER_QUICK",
    "Experiment",
    "Hooks",
    "Report",
    "Setting",
    "machine",
    "machine_text",
    "run_experiment",
]


@dataclass(frozen=True, slots=True)
class Experiment:
    """An experiment: what it reproduces, the environments it accepts and its default set."""

    run: Callable[..., Report]
    title: str
    envs: tuple[str, ...]
    default_envs: tuple[str, ...]


_VARIANTS = tuple(PAPER)
_ALL = (*PAPER, *FAITHFUL)

EXPERIMENTS: dict[str, Experiment] = {
    "exp1": Experiment(
        _exp1.run, "uniform sets, pruned against naive (Figure 4)", _VARIANTS, _exp1.DEFAULT_ENVS
    ),
    "exp2": Experiment(
        _exp2.run, "uniform against geometric sets (Table 1)", _VARIANTS, _exp2.DEFAULT_ENVS
    ),
    "exp3": Experiment(
        _exp3.run, "cheap trees and Theorem 1 (Tables 2, 3)", _VARIANTS, _exp3.DEFAULT_ENVS
    ),
    "exp4": Experiment(_exp4.run, "TD3-informed sets (Figure 5)", _ALL, _exp4.DEFAULT_ENVS),
    "compare": Experiment(
        _compare.run, "all discretisers at equal action counts", _ALL, _compare.DEFAULT_ENVS
    ),
}


def run_experiment(
    name: str,
    *,
    envs: tuple[str, ...] | None = None,
    quick: bool = False,
    hooks: Hooks | None = None,
    naive_cap: float | None = None,
) -> Report:
    """Run the experiment ``name`` on ``envs`` (default its own set); its :class:`Report`.

    ``naive_cap`` (exp1 only) skips naive searches predicted to take longer
    (seconds; default 600 for the full sizes, no limit for ``quick``).
    """
    experiment = EXPERIMENTS.get(name)
    if experiment is None:
        raise SpecError(f"experiment must be one of {', '.join(EXPERIMENTS)}, got {name!r}")
    for env in envs or ():
        if env not in experiment.envs:
            raise SpecError(
                f"env must be one of {', '.join(experiment.envs)} for {name}, got {env!r}"
            )
    if naive_cap is not None and name != "exp1":
        raise SpecError(f"naive_cap applies to exp1 only, got it for {name!r}")
    if naive_cap is not None and not naive_cap > 0:
        raise SpecError(f"naive_cap must be > 0 seconds, got {naive_cap!r}")
    chosen = tuple(dict.fromkeys(envs)) if envs else None
    hooks = hooks or Hooks()
    if name == "exp1":
        report = _exp1.run(chosen, quick, hooks, naive_cap=naive_cap)
    else:
        report = experiment.run(chosen, quick, hooks)
    settings = "quick (CI) settings" if quick else "the paper's settings"
    footer = f"\n---\n\nRun with {settings}. {machine_text()}\n"
    return dataclasses.replace(report, markdown=report.markdown + footer)
