"""``romanesco envs``: list the built-in environments."""

from __future__ import annotations

import argparse
import json
from typing import Any

from romanesco.cli._common import COMMAND_HELP, EXIT_OK
from romanesco.envs import ENVIRONMENTS


def register(commands: Any) -> None:
    """Add the ``envs`` command to the top-level subparsers."""
    parser = commands.add_parser("envs", help=COMMAND_HELP["envs"])
    parser.add_argument("--json", action="store_true", help="print the specs as a JSON list")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    specs = [cls.spec for cls in ENVIRONMENTS.values()]
    if args.json:
        print(json.dumps([spec.to_json() for spec in specs], indent=2))
        return EXIT_OK
    width = max(len(spec.id) for spec in specs)
    for spec in specs:
        kind = "goal" if spec.goal else "no goal"
        features = ", ".join(spec.features)
        print(
            f"{spec.id:<{width}}  features ({features})  "
            f"actions [{spec.action_low:g}, {spec.action_high:g}]  "
            f"horizon {spec.horizon}  {kind}"
        )
    return EXIT_OK
