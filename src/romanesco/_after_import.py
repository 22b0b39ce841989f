"""Run a function right after a module is first imported, without importing it now.

``import romanesco`` registers its gymnasium IDs, but importing gymnasium
costs more than the rest of ``import romanesco``: registration waits for
whoever imports gymnasium (at once if it already is).

Examples
--------
>>> after_import("json", lambda: None)  # json is imported already: runs now
"""

from __future__ import annotations

import importlib.machinery
import sys
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.abc import Loader

# The finder and loader follow importlib's protocols without its abstract base classes,
# whose module imports importlib.resources, pathlib and tempfile (20 ms of every start).

__all__ = ["after_import"]


def after_import(name: str, then: Callable[[], None]) -> None:
    """Call ``then()`` once module ``name`` is imported: now if it is, else right after."""
    if name in sys.modules:
        then()
    else:
        sys.meta_path.insert(0, _Finder(name, then))


class _Finder:
    def __init__(self, name: str, then: Callable[[], None]) -> None:
        self.name = name
        self.then = then

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname != self.name:
            return None
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            # Not another one waiting for this module: each would ask the other again.
            waiting = isinstance(finder, _Finder) and finder.name == fullname
            spec = None if waiting or find is None else find(fullname, path, target)
            if spec is not None:
                if spec.loader is not None:
                    spec.loader = _Loader(spec.loader, self)
                return spec
        return None

    def done(self) -> None:
        """The module ran: stop looking for it, and call ``then`` and every other waiter's."""
        waiting = [f for f in sys.meta_path if isinstance(f, _Finder) and f.name == self.name]
        for finder in waiting:
            sys.meta_path.remove(finder)
        for finder in [self, *(f for f in waiting if f is not self)]:
            finder.then()


class _Loader:
    """The module's own loader, and then the finder's ``then()`` once the module has run."""

    def __init__(self, loader: Loader, finder: _Finder) -> None:
        self.loader = loader
        self.finder = finder

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self.loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self.loader.exec_module(module)
        # Later readers of the module's loader (resources, say) get the original.
        module.__loader__ = self.loader
        if module.__spec__ is not None:
            module.__spec__.loader = self.loader
        self.finder.done()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.loader, name)
