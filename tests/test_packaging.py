"""The build maps exporters/ and verify/ into the romanesco package."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

import romanesco.exporters
import romanesco.verify
from romanesco.teacher import SHIPPED

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "build",
            "--wheel",
            "--no-isolation",
            "--outdir",
            str(out),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        cwd=out,
    )
    (path,) = out.glob("romanesco-*.whl")
    return path


def test_wheel_contains_the_mapped_subpackages(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for module in ("exporters", "verify"):
        assert f"romanesco/{module}/__init__.py" in names
    # Every subpackage of the source tree ships.
    for init in (ROOT / "src" / "romanesco").glob("*/__init__.py"):
        assert f"romanesco/{init.parent.name}/__init__.py" in names
    assert "romanesco/py.typed" in names
    # The shipped teachers, weights and records, each under 2 MB.
    for env_id in SHIPPED:
        for suffix in (".pt", ".json"):
            name = f"romanesco/teacher/models/{env_id}{suffix}"
            assert name in names
            assert zipfile.ZipFile(wheel).getinfo(name).file_size < 2_000_000
    # Nothing is shipped under the source folder names themselves.
    assert not any(name.startswith(("exporters/", "verify/", "src/")) for name in names)


def test_plain_install_of_the_wheel_imports_both(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "venv"
    venv.create(target, with_pip=False)
    python = target / "bin" / "python"
    site = Path(
        subprocess.run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    # The new environment sees the test environment's dependencies, after its own packages.
    (site / "test-env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--no-deps",
            "--no-index",
            "--quiet",
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    probe = (
        "import romanesco, romanesco.exporters, romanesco.verify\n"
        "print(romanesco.exporters.__file__)\n"
        "print(romanesco.verify.__file__)\n"
        "print(bool(romanesco.exporters.__doc__) and bool(romanesco.verify.__doc__))\n"
    )
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    result = subprocess.run(
        [str(python), "-c", probe],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
    )
    exporters_file, verify_file, documented = result.stdout.split()
    assert Path(exporters_file) == site / "romanesco" / "exporters" / "__init__.py"
    assert Path(verify_file) == site / "romanesco" / "verify" / "__init__.py"
    assert documented == "True"
    # The installed program (romanesco.cli.run) exits with the command's code.
    program = str(target / "bin" / "romanesco")
    shown = subprocess.run(
        [program, "--version"], capture_output=True, text=True, cwd=tmp_path, env=env
    )
    assert (shown.returncode, shown.stdout.split()[0]) == (0, "romanesco")
    refused = subprocess.run(
        [program, "synth", "--env", "nope", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert refused.returncode == 2, refused.stderr
    assert "nope" in refused.stderr and not (tmp_path / "out").exists()


def test_this_environment_imports_them_from_the_source_folders() -> None:
    # The README installs editable; the mapping must hold there too.
    assert Path(romanesco.exporters.__file__).resolve() == ROOT / "exporters" / "__init__.py"
    assert Path(romanesco.verify.__file__).resolve() == ROOT / "verify" / "__init__.py"
