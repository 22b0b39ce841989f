"""The kernels are compiled once per machine: loaded from the disk cache by every process.

Each process here is a fresh interpreter with its own ``ROMANESCO_CACHE_DIR``,
so that what it compiles and what it loads is known; numba's dispatcher
statistics and the extensions built (:func:`romanesco._compiled.compile_counts`)
say which. Each test runs with the ahead-of-time extensions (``aot``) and
with numba's cache alone (``jit``, ``ROMANESCO_AOT=0``).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import romanesco
import romanesco.exporters
import romanesco.verify
from romanesco.search import SearchSpace, ShardPool, _rules, resolve_config, search_pruned

# A small search of the paper's mountain car by each strategy: their kernels
# compile as any other.
_SEARCH = """
import json, sys
import romanesco
from romanesco import _compiled
found = [romanesco.synthesise("broccoli/mcc", depth=1, actions="uniform:3",
                              grid="increment:0.1,0.014", initial_states="list:-0.5,0",
                              horizon=999, workers=1, strategy=strategy)
         for strategy in ("blocks", "lazy")]
print(json.dumps({"score": [r.score.hex() for r in found],
                  "tree": [r.tree.to_json() for r in found],
                  "trees": [r.stats.trees_considered for r in found],
                  "compiled": _compiled.compile_counts(),
                  "extension": _compiled.loaded_from_extension(),
                  "numba": "numba" in sys.modules}))
"""
MODES = ["aot", "jit"]


def _start(cache: Path, mode: str = "aot", **extra: str) -> subprocess.Popen[str]:
    environment = {**os.environ, "ROMANESCO_CACHE_DIR": str(cache), **extra}
    environment["ROMANESCO_AOT"] = "1" if mode == "aot" else "0"
    return subprocess.Popen(
        [sys.executable, "-c", _SEARCH], env=environment, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _finish(process: subprocess.Popen[str]) -> dict[str, Any]:
    out, err = process.communicate(timeout=1800)
    assert process.returncode == 0, err
    return dict(json.loads(out))


def _search_counts(run: dict[str, Any], kernel: str = "search") -> list[int]:
    """Signatures compiled of the block kernel (``search``) or the lazy one (``lazy``)."""
    return [n for name, n in run["compiled"].items() if name.startswith(f"{kernel}-")]


def _package_files() -> set[Path]:
    """Every file in the folders of the installed package (and its subpackages)."""
    folders = {Path(romanesco.__file__).parent}
    folders |= {Path(m.__file__).parent for m in (romanesco.exporters, romanesco.verify)}
    return {path for folder in folders for path in folder.rglob("*") if path.is_file()}


@pytest.fixture(scope="module", params=MODES)
def warm_cache(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, dict[str, Any], str]:
    """A cache filled by one process, what that process found and compiled, and the mode."""
    mode = request.param
    cache = tmp_path_factory.mktemp(f"kernels-{mode}")
    before = _package_files()
    first = _finish(_start(cache, mode))
    # Compiling wrote nothing into the package (numba's files go to the cache folder).
    assert {p for p in _package_files() - before if p.suffix != ".pyc"} == set()
    return cache, first, mode


def test_the_first_process_compiles_and_a_second_only_loads(
    warm_cache: tuple[Path, dict[str, Any], str],
) -> None:
    cache, first, mode = warm_cache
    assert first["compiled"] and all(n > 0 for n in first["compiled"].values())
    # The environment's kernels, the block kernel and the lazy kernel: one module each.
    assert sorted(name.split("-")[0] for name in first["compiled"]) == ["env", "lazy", "search"]
    # Both strategies find the same tree.
    assert first["score"][0] == first["score"][1] and first["tree"][0] == first["tree"][1]
    second = _finish(_start(cache, mode))
    assert set(second["compiled"]) == set(first["compiled"])
    assert all(n == 0 for n in second["compiled"].values()), second["compiled"]
    assert (second["score"], second["tree"], second["trees"]) == (
        first["score"], first["tree"], first["trees"],
    )  # fmt: skip
    # Ahead of time, every kernel comes from its extension and numba is never imported.
    assert set(second["extension"].values()) == {mode == "aot"}
    assert second["numba"] is (mode == "jit")


def _corrupt(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("kernel", ["search", "lazy"])
def test_a_corrupt_cache_file_is_rebuilt_with_the_same_result(
    warm_cache: tuple[Path, dict[str, Any], str], kernel: str
) -> None:
    cache, first, mode = warm_cache
    (folder,) = cache.glob(f"{kernel}-*")
    pattern = "aot/*.so" if mode == "aot" else "__pycache__/*.nbc"
    compiled = sorted(folder.glob(pattern))
    assert compiled
    _corrupt(compiled[0])
    again = _finish(_start(cache, mode))
    assert _search_counts(again, kernel) == [1]
    assert (again["score"], again["tree"], again["trees"]) == (
        first["score"], first["tree"], first["trees"],
    )  # fmt: skip
    # Rebuilt and recorded: the next process loads it again.
    assert _search_counts(_finish(_start(cache, mode)), kernel) == [0]


def test_a_kernel_folder_replaced_by_a_file_is_rebuilt(
    warm_cache: tuple[Path, dict[str, Any], str],
) -> None:
    cache, first, mode = warm_cache
    (folder,) = cache.glob("search-*")
    shutil.rmtree(folder)
    folder.write_text("not a folder\n")
    again = _finish(_start(cache, mode))  # not "the kernel cache folder must be writable"
    assert folder.is_dir() and _search_counts(again) == [1]
    assert (again["score"], again["tree"], again["trees"]) == (
        first["score"], first["tree"], first["trees"],
    )  # fmt: skip


def test_a_truncated_index_is_rebuilt(warm_cache: tuple[Path, dict[str, Any], str]) -> None:
    cache, first, mode = warm_cache
    (folder,) = cache.glob("env-*")
    if mode == "aot":
        (recorded,) = folder.glob("aot/manifest.json")
    else:
        recorded = sorted((folder / "__pycache__").glob("*.nbi"))[0]
    recorded.write_bytes(recorded.read_bytes()[:10])
    again = _finish(_start(cache, mode))
    assert again["score"] == first["score"]
    assert all(n > 0 for name, n in again["compiled"].items() if name.startswith("env-"))


def test_an_extension_that_cannot_be_built_leaves_the_jit_and_says_why(tmp_path: Path) -> None:
    cache = tmp_path / "no-compiler"
    # No C compiler: numba's runtime objects cannot be compiled, so no extension.
    first = _finish(_start(cache, "aot", CC="/nonexistent/cc"))
    assert set(first["extension"].values()) == {False} and first["numba"]
    reasons = sorted(cache.glob("*/aot/failed.txt"))
    assert len(reasons) == 3 and all("cc" in path.read_text() for path in reasons)
    # Recorded: the next process does not try again, and loads numba's cache.
    second = _finish(_start(cache, "aot"))
    assert set(second["compiled"].values()) == {0}
    assert (second["score"], second["tree"]) == (first["score"], first["tree"])


def _synth_until(
    tmp_path: Path, aot: str, building: str, **popen: Any
) -> tuple[subprocess.Popen[str], list[str], dict[str, str]]:
    """A first ``synth`` (empty cache) started, once a file matching ``building`` is there.

    Returns the process, its command and its environment.
    """
    cache, out = tmp_path / "cache", tmp_path / "out"
    environment = {**os.environ, "ROMANESCO_CACHE_DIR": str(cache), "ROMANESCO_AOT": aot}
    command = [
        sys.executable, "-m", "romanesco", "synth", "--quiet", "--no-verify",
        "--env", "broccoli/mcc", "--actions", "uniform:3", "--out", str(out),
    ]  # fmt: skip
    process = subprocess.Popen(
        command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        **popen,
    )  # fmt: skip
    deadline = time.monotonic() + 600
    while not list(cache.glob(building)):
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.01)
    return process, command, environment


def test_ctrl_c_during_the_first_build_is_not_taken_for_a_failure(tmp_path: Path) -> None:
    cache, out = tmp_path / "cache", tmp_path / "out"
    # Its own process group: Ctrl-C reaches the C compiler too, as in a terminal. Sent
    # in the C compiler's part of the build (numba's runtime objects); a Ctrl-C while
    # numba itself compiles is the next test's.
    process, command, environment = _synth_until(
        tmp_path, "1", "aot-runtime/*/.build-*", start_new_session=True
    )
    time.sleep(0.5)  # the C compiler is running
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=600)
    assert process.returncode == 130, err
    assert not list(cache.glob("**/failed.txt"))
    assert not out.exists() or not any(out.iterdir())
    # The next run builds both extensions and uses them.
    again = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr
    assert len(list(cache.glob("*/aot/*.so"))) == 2 and not list(cache.glob("**/failed.txt"))


def test_ctrl_c_while_numba_compiles_exits_130_with_nothing_written(tmp_path: Path) -> None:
    # Sent while numba compiles the environment's kernels (the first is done, the next
    # compiling). It may land in one of llvmlite's ctypes callbacks, which drop it: a
    # window too short to hit at will, so tests/cli/test_signals.py drops one on purpose.
    out = tmp_path / "out"
    process, _, _ = _synth_until(tmp_path, "0", "env-*/__pycache__/*.nbc")
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=600)
    assert process.returncode == 130, err
    assert err == "romanesco synth: interrupted\n"
    assert not out.exists() or not any(out.iterdir())


def test_a_call_of_other_types_goes_to_the_jit_with_the_same_result(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from romanesco import _aot, _compiled
    from romanesco.envs import make

    # The extension, loaded afresh whatever this process loaded before.
    monkeypatch.setenv("ROMANESCO_AOT", "1")
    monkeypatch.setattr(_compiled, "_LOADED", {})
    env = make("broccoli/mcc")
    kernels = env._compile()
    (module,) = _compiled._LOADED.values()
    assert isinstance(module, _aot.AheadOfTime)
    states = np.array([[-0.5, 0.0], [0.0, 0.0], [-0.3, 0.01], [0.1, -0.02]])
    expected = np.empty((4, 2))
    kernels.observe_batch(states, env.params, expected)
    assert module.jit_module is None  # the extension's types: no JIT
    # Every other row: not contiguous, which the extension was not compiled for.
    strided = np.empty((8, 2))
    strided[::2] = states
    out = np.empty((4, 2))
    kernels.observe_batch(strided[::2], env.params, out)
    assert module.jit_module is not None
    assert out.tobytes() == expected.tobytes()
    # float32 observations: numba types them float32, the extension would read garbage.
    low = np.empty((4, 2), dtype=np.float32)
    kernels.observe_batch(states, env.params, low)
    assert low.tolist() == expected.astype(np.float32).tolist()


@pytest.mark.parametrize("mode", MODES)
def test_two_processes_filling_an_empty_cache_both_succeed(tmp_path: Path, mode: str) -> None:
    cache = tmp_path / "empty"
    runs = [_finish(p) for p in [_start(cache, mode), _start(cache, mode)]]
    assert runs[0]["score"] == runs[1]["score"] and runs[0]["tree"] == runs[1]["tree"]
    # The lock: one compiled, the other waited and loaded what it wrote.
    for kernel in ("search", "lazy"):
        assert sorted(n for run in runs for n in _search_counts(run, kernel)) == [0, 1]


def test_an_unwritable_cache_folder_is_named_in_the_error(tmp_path: Path) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    environment = {**os.environ, "ROMANESCO_CACHE_DIR": str(blocked / "cache")}
    done = subprocess.run(
        [sys.executable, "-m", "romanesco", "synth", "--env", "broccoli/mcc", "--depth", "0",
         "--out", str(tmp_path / "out")],
        env=environment, capture_output=True, text=True, check=False, timeout=600,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "ROMANESCO_CACHE_DIR" in done.stderr and str(blocked) in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_rule_switched_off_in_the_config_is_off_in_the_workers() -> None:
    # Trace jumps and redundant leaves neither read the bound nor carry state from
    # one code to the next, so sharding leaves the stats as they are in one process.
    env, config = resolve_config(
        "broccoli/mcc", depth=2, actions="uniform:3", grid="count:4,4",
        initial_states="list:-0.5,0", horizon=200,
    )  # fmt: skip
    few = replace(config, rules=_rules.TRACE_JUMPS | _rules.REDUNDANT_LEAVES)
    none = replace(config, rules=0)
    with ShardPool(2, search_here=False) as pool:
        sharded_few = search_pruned(env, few, pool=pool, unit_trees=50)
        sharded_none = search_pruned(env, none, pool=pool, unit_trees=50)
    alone_few = search_pruned(env, few)
    alone_all = search_pruned(env, config)
    space = SearchSpace(config.grid, config.actions, config.depth, config.max_nodes)
    assert sharded_none.stats.trees_considered == space.count()
    assert sharded_few.stats.trees_considered == alone_few.stats.trees_considered
    assert alone_all.stats.trees_considered < alone_few.stats.trees_considered < space.count()
    assert sharded_few.tree == sharded_none.tree == alone_all.tree
