"""The version of romanesco (a module of its own: every part may import it).

The one place it is written: ``pyproject.toml`` reads it from here
(``[tool.setuptools.dynamic]``), so the installed metadata says the same
without a fresh process paying ``importlib.metadata``'s import (60 ms).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
