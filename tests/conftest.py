"""How the suite runs: spread over pytest-xdist's workers, and hypothesis without a clock.

Each test module runs on one worker (``--dist loadgroup`` in pyproject), so
that its module-scoped fixtures (a trained teacher, the reach reports) are
built once. The modules that run the lazy search share one worker: its
kernels are compiled in each process that uses them (they are not in the
disk cache), so a second worker would compile them all again.

The longest modules are sent to the workers first (``_FIRST``, longest
first), so that no worker is left with one of them at the end while the
other is idle.

Tests assert no timings, and hypothesis's deadline and too-slow health check
are timings: on a shared two-core machine they failed examples that pass
(``FlakyFailure``, ``FailedHealthCheck``). The profile turns both off; every
test still runs all its examples.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("romanesco", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("romanesco")

_LAZY_SEARCH_MODULES = {
    "tests/search/test_lazy_equals_naive.py",
    "tests/search/test_lazy_rules.py",
    "tests/verify/test_search_checks.py",
}


#: The modules (or groups) that take longest, longest first: each a few minutes of CI.
_FIRST = ("lazy-search", "tests/test_readme_tour.py", "tests/verify/test_reach.py")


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
