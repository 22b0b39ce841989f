"""How the suite runs: spread over pytest-xdist's workers, and hypothesis without a clock.

Each test module runs on one worker (``--dist loadgroup`` in pyproject), so
that its module-scoped fixtures (a trained teacher, the reach reports) are
built once. The modules that run the lazy search most share one worker
(a grouping from when its kernel was compiled in each process; it is in the
disk cache now, and the grouping keeps the workers' loads as measured).

The longest modules are sent to the workers first (``_FIRST``, longest
first), so that no worker is left with one of them at the end while the
other is idle.

The signal tests send SIGINT to the commands they start. A suite started
in the background by a non-interactive shell inherits SIGINT ignored, and
so would every process it starts (an ignored signal stays ignored across
``exec``), so the suite restores Python's own handler first: its children
then start with the default disposition, as from a terminal.

Tests assert no timings, and hypothesis's deadline and too-slow health check
are timings: on a shared two-core machine they failed examples that pass
(``FlakyFailure``, ``FailedHealthCheck``). The profile turns both off; every
test still runs all its examples.
"""

from __future__ import annotations

import signal

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("romanesco", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("romanesco")

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

_LAZY_SEARCH_MODULES = {
    "tests/search/test_lazy_equals_naive.py",
    "tests/search/test_lazy_rules.py",
    "tests/verify/test_search_checks.py",
}


#: The modules (or groups) that take longest, longest first: each a few minutes of CI.
_FIRST = ("lazy-search", "tests/test_docs_tour.py", "tests/verify/test_reach.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    groups: dict[str, str] = {}
    for item in items:
        module = item.path.relative_to(config.rootpath).as_posix()
        group = "lazy-search" if module in _LAZY_SEARCH_MODULES else module
        groups[item.nodeid] = group
        item.add_marker(pytest.mark.xdist_group(group))
    rank = {group: place for place, group in enumerate(_FIRST)}
    # A stable sort: the collection order stays within each group and among the rest.
    items.sort(key=lambda item: rank.get(groups[item.nodeid], len(_FIRST)))
