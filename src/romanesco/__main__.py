"""``python -m romanesco`` runs the command line."""

from romanesco.cli import main

raise SystemExit(main())
