"""cppcheck's MISRA C:2012 addon on every C variant: the rules each export violates.

Each variant of a small tree is checked with ``cppcheck --addon=misra
--std=c99`` through a translation unit that includes it. cppcheck does not
see the compiler's ``<float.h>``, so the IEEE parameters the guard tests are
given as ``-D`` (else it analyses only the ``#error`` branch); ``<stdint.h>``
is stood in for by its ``UINTw_C`` macros and typedefs. Prints the findings
per variant and writes ``bench/results/misra.json``.

Run: ``python bench/misra.py``
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from pathlib import Path

from romanesco._atomic import write_bytes_atomic
from romanesco.exporters import export
from romanesco.tree import Leaf, Split, TreeDocument

RESULTS = Path(__file__).parent / "results" / "misra.json"
DOCUMENT = TreeDocument(
    Split(0, 0.1, Leaf(-1.0), Split(1, -0.0, Leaf(-0.0), Leaf(0.25))), ("x", "y")
)
VARIANTS = [("double", "fp"), ("double", "bits"), ("float", "fp"), ("float", "bits"),
            ("fixed:Q16.16", "fp")]  # fmt: skip
IEEE = [
    "-DFLT_RADIX=2", "-DDBL_MANT_DIG=53", "-DDBL_MAX_EXP=1024", "-DDBL_MIN_EXP=-1021",
    "-DFLT_MANT_DIG=24", "-DFLT_MAX_EXP=128", "-DFLT_MIN_EXP=-125",
]  # fmt: skip
STDINT = (
    "#define UINT64_C(c) c ## UL\n#define UINT32_C(c) c ## U\n"
    "typedef unsigned long uint64_t;\ntypedef unsigned int uint32_t;\ntypedef int int32_t;\n"
)
#: The deviations kept, each advisory, and why.
DEVIATIONS = {
    "2.3": "the double variant's typedef POLICY_NEEDS_DOUBLE_CONSTANTS is never used: it "
    "exists to stop the build under gcc -fsingle-precision-constant (its size is then -1)",
    "2.5": "POLICY_N_FEATURES is unused inside the header: it is the interface callers size "
    "obs with",
    "15.5": "one return per leaf: the function is the tree, leaf for leaf, which the proof "
    "reads one-to-one",
    "19.2": "the bits variant reads a float's bit pattern through a union (defined since "
    "C99 TC3, 6.5.2.3 note 82), needing neither memcpy nor libc",
}


def findings(c_type: str, compare: str) -> list[str]:
    with tempfile.TemporaryDirectory(prefix="romanesco-misra-") as folder:
        directory = Path(folder)
        (directory / "policy.h").write_text(
            str(export(DOCUMENT, "c", c_type=c_type, c_compare=compare))
        )
        (directory / "unit.c").write_text(STDINT + '#include "policy.h"\n')
        result = subprocess.run(
            ["cppcheck", "--addon=misra", "--std=c99", "-q", *IEEE, "unit.c"],
            cwd=directory,
            capture_output=True,
            text=True,
            timeout=600,
        )
        lines = [line for line in result.stderr.splitlines() if line.startswith("policy.h")]
        return sorted(
            f"{match.group(2)} (line {match.group(1)})"
            for line in lines
            if (match := re.match(r"policy\.h:(\d+):\d+: .*misra-c2012-([0-9.]+)", line))
        )


def main() -> None:
    version = subprocess.run(["cppcheck", "--version"], capture_output=True, text=True).stdout
    rows = {f"{c_type}, {compare}": findings(c_type, compare) for c_type, compare in VARIANTS}
    payload = {"cppcheck": version.strip(), "findings": rows, "deviations": DEVIATIONS}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(RESULTS, (json.dumps(payload, indent=2) + "\n").encode())
    for variant, found in rows.items():
        rules = sorted({item.split()[0] for item in found})
        unexplained = [rule for rule in rules if rule not in DEVIATIONS]
        print(f"{variant:20} rules {', '.join(rules) or 'none'}"
              + (f"  UNEXPLAINED: {unexplained}" if unexplained else ""))  # fmt: skip
    print(f"written to {RESULTS} ({version.strip()})")


if __name__ == "__main__":
    main()
