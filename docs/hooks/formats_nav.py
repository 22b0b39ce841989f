"""MkDocs hook: the Formats section of the navigation, one entry per ``docs/formats/*.md``.

Each JSON format romanesco reads or writes has a page of its own under
``docs/formats/``; this hook lists every such page under "Formats", in the
order of their names, so a page added there needs no edit of
``mkdocs.yml`` and none is left out.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def on_config(config: Any) -> Any:
    """Append the Formats section to the configured navigation."""
    pages = sorted((Path(config["docs_dir"]) / "formats").glob("*.md"))
    if pages:
        config["nav"].append({"Formats": [f"formats/{page.name}" for page in pages]})
    return config
