"""``python -m romanesco`` runs the command line."""

from romanesco.cli import run

raise SystemExit(run())
