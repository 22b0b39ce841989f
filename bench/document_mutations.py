"""Tampered documents against ``verify result`` and ``verify replay``: how many are refused.

Each class of self-contradicting document (issue "'Proved' without holes,
round two", the document checks) is made from one honest search result and
its trace, written to a file and checked through the command line in a
fresh process, as a user would run it. A case counts as refused when the
command exits 1 with a ``refuted:`` or ``cannot check:`` line and no Python
traceback. Writes ``bench/results/document_mutations.json``.

    python bench/document_mutations.py
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from romanesco import synthesise
from romanesco.verify import trace_of_result
from romanesco.verify.trace import canonical_bytes

RESULTS = Path(__file__).parent / "results" / "document_mutations.json"
SETTINGS: dict[str, Any] = {
    "depth": 1, "actions": "uniform:3", "grid": "count:3", "initial_states": "list:-0.5,0;-0.4,0",
    "horizon": 300,
}  # fmt: skip

Edit = Callable[[dict[str, Any]], None]


def _leaf(document: dict[str, Any]) -> dict[str, Any]:
    node = document["tree"]["root"]
    while "action" not in node:
        node = node["le"]
    return node


def _zero_leaf(document: dict[str, Any]) -> None:
    document["config"]["actions"]["values"] = [-1.0, 0.0, 1.0]
    _leaf(document)["action"] = -0.0


RESULT_CASES: dict[str, Edit] = {
    "action not in the action set": lambda d: _leaf(d).update(action=0.5),
    "-0.0 leaf in a set of 0.0": _zero_leaf,
    "threshold off the grid": lambda d: d["tree"]["root"].update(
        threshold=d["tree"]["root"]["threshold"] + 1e-9
    ),
    "more splits than max_nodes": lambda d: d["config"].update(max_nodes=0),
    "deeper than depth": lambda d: d["config"].update(depth=0),
    "grid spec disagrees": lambda d: d["config"]["grid"].update(spec="count:4"),
    "actions spec disagrees": lambda d: d["config"]["actions"].update(spec="uniform:2"),
    "initial_states spec disagrees": lambda d: d["config"]["initial_states"].update(
        spec="list:-0.5,0;-0.3,0"
    ),
    "initial_states spec -0.0": lambda d: d["config"]["initial_states"].update(
        spec="list:-0.5,-0.0;-0.4,0"
    ),
    "rules emptied to a repeat": lambda d: d["config"].update(rules=["later-ties", "later-ties"]),
    "unknown rule": lambda d: d["config"].update(rules=["no-such-rule"]),
    "forged version": lambda d: d.update(version="forged"),
    "later version": lambda d: d.update(version="99.0.0"),
    "forged discretiser": lambda d: d.update(discretiser={"spec": "x", "chosen": [0.25]}),
    "unknown discretiser record": lambda d: d.update(discretiser={"spec": "x"}),
    "negative stats": lambda d: d["stats"].update(rollouts=-1),
    "unknown key": lambda d: d.update(comment="hi"),
    "returns and score edited together": lambda d: d.update(
        returns=[r + 1 for r in d["returns"]], score=d["score"] + 1
    ),
}


def _swap(trace: dict[str, Any]) -> None:
    trace["config"]["tree"]["features"].reverse()


def _forge_step(trace: dict[str, Any]) -> None:
    step = trace["episodes"][0]["steps"][2]
    step["state"][1] = (float.fromhex(step["state"][1]) * 2).hex()


TRACE_CASES: dict[str, tuple[str, Edit]] = {
    "trace of another search (config digest)": (
        "result",
        lambda t: t["config"]["source"]["config"]["grid"].update(spec=None),
    ),
    "forged steps": ("result", _forge_step),
    "-0.0 initial state in the trace": (
        "result",
        lambda t: t["config"]["initial_states"][0].__setitem__(1, "-0x0.0p+0"),
    ),
    "swapped feature names": ("replay", _swap),
    "unknown key": ("replay", lambda t: t["config"].update(colour="red")),
    "bogus source.format": ("replay", lambda t: t["config"]["source"].update(format="x/1")),
}


def _sign(trace: dict[str, Any]) -> dict[str, Any]:
    body = {key: value for key, value in trace.items() if key != "digest"}
    trace["digest"] = hashlib.sha256(canonical_bytes(body)).hexdigest()
    return trace


def _verdict(argv: list[str]) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, "-m", "romanesco", *argv], capture_output=True, text=True, check=False
    )
    lines = [
        line for line in done.stdout.splitlines() if line.startswith(("refuted:", "cannot check:"))
    ]
    traceback = "Traceback" in done.stdout + done.stderr
    return {
        "exit": done.returncode,
        "refused": done.returncode == 1 and bool(lines) and not traceback,
        "line": lines[0] if lines else (done.stdout + done.stderr).strip()[-200:],
    }


def main() -> None:
    started = time.perf_counter()
    result = synthesise("broccoli/mcc", **SETTINGS)
    honest = json.loads(result.dumps())
    trace = json.loads(trace_of_result(result).dumps())
    rows: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        result_path = base / "honest.json"
        result_path.write_text(json.dumps(honest))
        trace_path = base / "honest-trace.json"
        trace_path.write_text(json.dumps(trace))
        rows["honest result and trace"] = _verdict(
            ["verify", "result", str(result_path), "--trace", str(trace_path)]
        )
        for name, edit in RESULT_CASES.items():
            document = json.loads(json.dumps(honest))
            edit(document)
            path = base / "result.json"
            path.write_text(json.dumps(document))
            rows[f"result: {name}"] = _verdict(["verify", "result", str(path)])
        text = result.dumps().replace('"horizon": 300,', '"horizon": 300, "horizon": 301,', 1)
        (base / "twice.json").write_text(text)
        rows["result: a key given twice"] = _verdict(["verify", "result", str(base / "twice.json")])
        for name, (command, edit) in TRACE_CASES.items():
            document = json.loads(json.dumps(trace))
            edit(document)
            path = base / "trace.json"
            path.write_text(json.dumps(_sign(document)))
            argv = (
                ["verify", "result", str(result_path), "--trace", str(path)]
                if command == "result"
                else ["verify", "replay", str(path), "--only", "ir"]
            )
            rows[f"trace: {name}"] = _verdict(argv)
    cases = {name: row for name, row in rows.items() if name != "honest result and trace"}
    payload = {
        "honest_passes": rows["honest result and trace"]["exit"] == 0,
        "cases": len(cases),
        "refused": sum(row["refused"] for row in cases.values()),
        "results": rows,
        "seconds": time.perf_counter() - started,
        "load": os.getloadavg()[0],
    }
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(payload, indent=1) + "\n")
    print(
        f"honest passes: {payload['honest_passes']}; refused {payload['refused']} of {len(cases)}"
    )
    for name, row in rows.items():
        mark = "ok " if row["refused"] or name.startswith("honest") else "NOT"
        print(f"  {mark} {name}: {row['line']}")


if __name__ == "__main__":
    main()
