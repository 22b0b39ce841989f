"""Environment steps: ours against the paper's Rust code, counted in an instrumented copy of it.

The Rust binary reports the trees it enumerated and its calls of the
environment's simulation, not its steps. This copies the Rust build folder
(``--anchor``: the ``build`` folder that ``shared/tools/build-rust-anchor.sh``
makes), adds one counter to every ``apply_action`` of its environments (a
relaxed atomic add; nothing else changes), builds the copy offline and runs
each configuration with it: the count it prints at exit is every step it
took, its final rollouts of the best tree (which write ``actions/``)
included. Ours is ``stats.env_steps`` of the same search in this process
(``romanesco.synthesise``, as ``romanesco synth`` runs it: the lazy
search), its answer's reference rollout not included. Prints both and
writes ``bench/results/rust_steps.json``.

The instrumented copy is for counting only: its times are not the anchor's.

With ``--starts`` it counts cart-pole's steps instead at the starts of
``bench/head_to_head.py`` (rest, the paper's, ``--random`` seeded ones from
the paper's box), under ``cartpole_starts`` in the results, with each state.

Run: ``python bench/rust_steps.py --anchor DIR [--only NAME ...]``
(default: cart-pole with 5 actions from rest and from the paper's start, mcc
with 4 and 5 actions) or ``python bench/rust_steps.py --anchor DIR --starts
[--random N] [--seed S]``. The script imports ``bench/thesis_suite.py`` and
``bench/head_to_head.py``, which Python finds beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import romanesco
from head_to_head import CPC_ACTIONS, cpc_rust_arguments, cpc_setting, starts
from romanesco._atomic import write_text_atomic
from romanesco.experiments import machine
from thesis_suite import CONFIGURATIONS, rust_arguments

RESULTS = Path(__file__).parent / "results" / "rust_steps.json"
DEFAULT = ("cpc-uniform-5-rest", "cpc-uniform-5", "mcc-uniform-4", "mcc-uniform-5")
COUNTER = "crate::broccoli::environments::environment::ROMANESCO_STEPS"
REPORT = "environment steps (instrumented):"


def instrument(anchor: Path, into: Path) -> Path:
    """A copy of the Rust build folder ``anchor`` in ``into`` that counts steps; its binary."""
    build = into / "build"
    shutil.copytree(anchor, build, ignore=shutil.ignore_patterns("target"))
    environments = build / "src" / "broccoli" / "environments"
    trait = environments / "environment.rs"
    trait.write_text(
        "pub static ROMANESCO_STEPS: std::sync::atomic::AtomicU64 = "
        "std::sync::atomic::AtomicU64::new(0);\n" + trait.read_text()
    )
    count = f"\n        {COUNTER}.fetch_add(1, std::sync::atomic::Ordering::Relaxed);"
    patched = 0
    for source in sorted(environments.glob("environment_*.rs")):
        text, n = re.subn(r"fn apply_action\(&mut self, action: usize\) \{", r"\g<0>" + count,
                          source.read_text())  # fmt: skip
        source.write_text(text)
        patched += n
    if patched < 6:
        raise SystemExit(f"expected an apply_action in each of 6 environments, found {patched}")
    main = build / "src" / "main.rs"
    text = main.read_text()
    end = text.rindex("}")  # main() is the file's last function
    load = f"{COUNTER}.load(std::sync::atomic::Ordering::Relaxed)"
    line = f'    eprintln!("{REPORT} {{}}", {load});\n'
    main.write_text(text[:end] + line + text[end:])
    subprocess.run(
        ["cargo", "build", "--release", "--offline", "-q"], cwd=build, check=True,
        capture_output=True,
    )  # fmt: skip
    return build / "target" / "release" / "broccoli"


def rust_steps(binary: Path, arguments: list[str]) -> int:
    with tempfile.TemporaryDirectory() as scratch:
        (Path(scratch) / "actions").mkdir()
        done = subprocess.run(
            [str(binary), *arguments], cwd=scratch, capture_output=True, text=True, check=True
        )
    found = re.search(re.escape(REPORT) + r" (\d+)", done.stderr)
    if found is None:
        raise SystemExit(f"the instrumented binary printed no count:\n{done.stderr[-2000:]}")
    return int(found.group(1))


def count(binary: Path, setting: Any, actions: str, arguments: list[str]) -> dict[str, Any]:
    """Ours (in this process) and the instrumented Rust's steps for one configuration."""
    ours = romanesco.synthesise(setting.env, actions=actions, **setting.search_arguments())
    theirs = rust_steps(binary, arguments)
    return {
        "romanesco_env_steps": ours.stats.env_steps,
        "romanesco_trees": ours.stats.trees_considered,
        "romanesco_score": ours.score,
        "rust_env_steps": theirs,
        "ratio": theirs / ours.stats.env_steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--anchor", type=Path, required=True, help="the Rust build folder")
    with_rust = [name for name, row in CONFIGURATIONS.items() if row[3] is not None]
    parser.add_argument("--only", nargs="*", choices=with_rust, default=list(DEFAULT))
    parser.add_argument("--starts", action="store_true", help="cart-pole at head_to_head's starts")
    parser.add_argument("--random", type=int, default=20, help="random cart-pole starts (20)")
    parser.add_argument("--seed", type=int, default=0, help="their seed (0)")
    args = parser.parse_args()
    if not (args.anchor / "Cargo.toml").is_file():
        parser.error(f"--anchor must be the Rust build folder (with Cargo.toml), got {args.anchor}")
    document = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    rows: dict[str, Any] = {} if args.starts else document.get("configurations", {})
    with tempfile.TemporaryDirectory() as scratch:
        binary = instrument(args.anchor, Path(scratch))
        if args.starts:
            jobs = []
            for name, state in starts(args.random, args.seed):
                setting = cpc_setting(state)
                jobs.append((name, setting, CPC_ACTIONS, cpc_rust_arguments(state), list(state)))
        else:
            jobs = []
            for name in args.only:
                setting, actions, _, rust = CONFIGURATIONS[name]
                assert rust is not None
                jobs.append((name, setting, actions, rust_arguments(rust, setting, actions), None))
        for name, setting, actions, arguments, state in jobs:
            row = count(binary, setting, actions, arguments)
            rows[name] = row if state is None else {"state": state, **row}
            print(
                f"{name:20s} romanesco {row['romanesco_env_steps']:>12,} steps  "
                f"Rust {row['rust_env_steps']:>12,} steps  ({row['ratio']:.2f} times ours)",
                flush=True,
            )
    document["machine"] = machine()
    document["romanesco"] = romanesco.__version__
    if args.starts:
        document["cartpole_starts"] = {"seed": args.seed, "starts": rows}
    else:
        document["configurations"] = rows
    write_text_atomic(RESULTS, json.dumps(document, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    os.environ.setdefault("CARGO_TERM_COLOR", "never")
    main()
