"""The installed version of romanesco (a module of its own: every part may import it)."""

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("romanesco")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
