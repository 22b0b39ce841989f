"""``romanesco teacher train``: train a TD3 teacher for the td3 and critic discretisers.

The teacher is stable-baselines3 TD3 with romanesco's recorded
hyperparameters for the environment (RL Zoo's for Pendulum-v1), trained on
its gymnasium version. ``-o``/``--output`` names the weights file (``.pt``, actor and
critic only); the record beside it (``.json``) holds the hyperparameters,
seed, timesteps, training seconds and the teacher's returns from
``gym-seeds:0-9``. Use it with ``--actions td3:teacher=PATH`` or
``critic:k=5,teacher=PATH``. Needs the ``teacher`` extra.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from romanesco.cli._common import COMMAND_HELP, EXIT_OK, EXIT_USAGE, hide_aliases, whole_number
from romanesco.cli._out import check_output_file, lock_output_file
from romanesco.envs import make


def register(commands: Any) -> None:
    """Add the ``teacher`` command and its ``train`` subcommand."""
    parser = commands.add_parser(
        "teacher",
        help=COMMAND_HELP["teacher"],
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    actions = parser.add_subparsers(dest="teacher_command", metavar="ACTION", required=True)
    train = actions.add_parser("train", help="train a TD3 teacher and save it")
    train.add_argument("--env", required=True, help="environment ID, e.g. Pendulum-v1")
    train.add_argument(
        "--timesteps", type=whole_number("--timesteps", minimum=1), default=None,
        help="environment steps to train for (default: the recorded hyperparameters')",
    )  # fmt: skip
    train.add_argument("--seed", type=whole_number("--seed"), default=0, help="seed (0)")
    # -o/--output names the one file written, as in export and replay (--out: a folder).
    hide_aliases(
        train.add_argument(
            "-o", "--output", "--out", required=True, metavar="FILE",
            help="the weights file to write, ending in .pt (its record goes beside it): a new path "
            "or a regular file, not a symbolic link (docs/cli-files.md)",
        ),
        "--out",
    )  # fmt: skip
    train.set_defaults(run=run_train)


def run_train(args: argparse.Namespace) -> int:
    """Train, save, print where and how well."""
    make(args.env)  # an error names env: main names the flag
    out = Path(args.output)
    if out.suffix != ".pt":
        print(
            f"romanesco teacher: error: -o must be a .pt file, got {args.output!r}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    for path in (out, out.with_suffix(".json")):
        check_output_file(path, "-o")
    # Two trainings into one -o would each overwrite the other's weights or record.
    with lock_output_file(out, "-o"):
        from romanesco.teacher import train_teacher

        teacher = train_teacher(args.env, timesteps=args.timesteps, seed=args.seed)
        weights, record = teacher.save(out)
    metadata = teacher.metadata
    evaluation = metadata["evaluation"]
    print(
        f"trained TD3 on {args.env} for {metadata['timesteps']:,} steps "
        f"in {metadata['training_seconds']:.1f} s (seed {args.seed})"
    )
    goals = sum(evaluation["reached_goal"])
    print(
        f"return from {evaluation['initial_states']}: mean {evaluation['mean_return']:.6g}, "
        f"worst {evaluation['min_return']:.6g}; goal reached {goals}/{len(evaluation['returns'])}"
    )
    print(f"wrote {weights} ({weights.stat().st_size:,} bytes) and {record}")
    return EXIT_OK
