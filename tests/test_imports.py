"""Start-up loads nothing heavy: each entry point imports what it uses, in a fresh interpreter."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# Heavy for start-up: none of these belongs to importing romanesco or listing its commands.
HEAVY = ("matplotlib", "z3", "hypothesis", "torch", "cvxpy", "ray", "romanesco.experiments")


def _loaded(code: str) -> set[str]:
    """The top-level modules (and romanesco's subpackages) imported by ``code``, run afresh."""
    script = (
        "import json, sys\n"
        f"{code}\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )  # fmt: skip
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=False, timeout=300
    )
    assert done.returncode == 0, done.stderr
    names = json.loads(done.stdout.splitlines()[-1])
    return {name.split(".")[0] for name in names} | {
        ".".join(name.split(".")[:2]) for name in names if name.startswith("romanesco.")
    }


def _cli(*argv: str) -> str:
    return (
        "from romanesco.cli import main\n"
        "import contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({list(argv)!r})\n"
        "    except SystemExit:\n"
        "        pass"
    )


def test_import_romanesco_loads_only_its_root() -> None:
    loaded = _loaded("import romanesco")
    assert not loaded & {*HEAVY, "numba", "numpy", "gymnasium", "romanesco.search"}


def test_help_loads_no_command() -> None:
    loaded = _loaded(_cli("--help"))
    assert not loaded & {*HEAVY, "numba", "numpy", "gymnasium", "romanesco.search"}
    assert not {name for name in loaded if name.startswith("romanesco.cli.")} - {
        "romanesco.cli._common"
    }


def test_envs_loads_the_environments_alone() -> None:
    loaded = _loaded(_cli("envs"))
    assert "romanesco.envs" in loaded
    assert not loaded & {*HEAVY, "romanesco.search", "romanesco.verify", "romanesco.discretise"}


def test_synth_without_its_self_check_loads_no_verifier() -> None:
    loaded = _loaded("import romanesco.cli._synth")
    assert not loaded & {*HEAVY, "romanesco.verify", "romanesco.exporters"}


@pytest.mark.parametrize(
    "first", ["romanesco.search", "romanesco.envs", "romanesco.cli", "romanesco.discretise"]
)
def test_any_subpackage_imports_first(first: str) -> None:
    # No cycle through the root package: it imports none of its subpackages.
    assert first in _loaded(f"import {first}")


def test_the_root_names_load_on_first_use() -> None:
    code = (
        "import romanesco\n"
        "assert 'romanesco.discretise' not in sys.modules\n"
        "romanesco.synthesise, romanesco.Result, romanesco.__version__\n"
    )
    assert "romanesco.discretise" in _loaded(code)


def test_the_environments_load_no_gymnasium_until_it_is_imported() -> None:
    loaded = _loaded("import romanesco.envs")
    assert "gymnasium" not in loaded
    # Importing gymnasium afterwards (or before, or through romanesco's gymnasium names)
    # registers romanesco's IDs.
    for code in (
        "import romanesco.envs, gymnasium",
        "import gymnasium, romanesco",
        "from romanesco.envs import KernelGymEnv\nimport gymnasium",
    ):
        check = f"{code}\nassert 'romanesco/broccoli-mcc-v0' in gymnasium.registry"
        assert "gymnasium" in _loaded(check)
