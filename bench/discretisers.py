"""All discretisers at equal action counts on the three faithful environments.

Runs ``romanesco experiment compare`` (see
:mod:`romanesco.experiments._compare`): uniform, both geometric sets,
cheap trees, td3 and critic, each at 5 actions, on
``MountainCarContinuous-v0``, ``Pendulum-v1`` and ``CartPoleContinuous-v1``;
for each the score of the optimal tree, its search time and the time to
build the action set. Writes ``bench/results/discretisers.md`` (with the
machine) and its CSV and plots under ``bench/results/discretisers/``. A
discretiser missing from the registry (td3 and critic before the teacher
work lands) is listed as not available.

Run: ``python bench/discretisers.py [--env ID ...] [--quick] [--out DIR]``;
``--quick`` (tiny settings, to try it out) writes to ``./discretisers-quick/``
unless ``--out`` says otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from romanesco._atomic import write_text_atomic
from romanesco.cli._synth import ProgressBar
from romanesco.experiments import Hooks, run_experiment

RESULTS = Path(__file__).parent / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", action="append", default=None)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    out = args.out or (Path("discretisers-quick") if args.quick else RESULTS)
    bar = ProgressBar(sys.stderr)

    def stage(text: str) -> None:
        print(text, file=sys.stderr, flush=True)
        bar.set_stage(text)

    report = run_experiment(
        "compare",
        envs=tuple(args.env) if args.env else None,
        quick=args.quick,
        hooks=Hooks(progress=bar, stage=stage),
    )
    paths = report.write(out / "discretisers")
    summary = out / "discretisers.md"
    write_text_atomic(summary, report.markdown)
    print(report.markdown)
    print(f"wrote {summary} and {', '.join(str(p) for p in paths)}")


if __name__ == "__main__":
    main()
