"""Minimal reproducer: Exudyn 1.13.6's symbolic vectors longer than 7 entries crash the process
(issue 15; docs/methods.md 5.2). Run on demand: ``python benchmarks/exudyn_symbolic_vector_crash.py``.

Each case runs in its own subprocess (a crash is an abort/segfault, not a Python exception) and
prints its exit status: with 7 entries every operation works; with 8 or more even creating a
vector and letting it go out of scope aborts ("free(): invalid pointer" / "munmap_chunk():
invalid pointer", or a segmentation fault). This is why the symbolic path force is limited to
paths on one body besides the base (one Euler-parameter node: 7 coordinates): an
ObjectGenericODE2 over two bodies has q, q_t and a return vector of 14 entries.
"""
from __future__ import annotations

import subprocess
import sys

CHILD = r"""
import sys
import exudyn as exu
esym = exu.symbolic
n, op = int(sys.argv[1]), sys.argv[2]
if op == "create":
    v = esym.Vector("q", [0.5] * n)
    del v
elif op == "index":
    v = esym.Vector("q", [0.5] * n)
    float(v[n - 1].Evaluate())
elif op == "add":
    v = esym.Vector("q", [0.5] * n)
    (v + v).Evaluate()
elif op == "from_list":  # an unnamed vector of constants
    w = esym.Vector([float(i) for i in range(n)])
    w.Evaluate()
    del w
elif op == "list_index":
    w = esym.Vector([float(i) for i in range(n)])
    float(w[n - 1].Evaluate())
elif op == "list_add":
    w = esym.Vector([float(i) for i in range(n)])
    (w + w).Evaluate()
elif op == "list_of_reals":  # entries that are expressions (what a force function returns)
    x = esym.Real("x", 0.5)
    w = esym.Vector([x * float(i) for i in range(n)])
    w.Evaluate()
    del w
print("ok", flush=True)
"""


def status(n: int, op: str) -> str:
    p = subprocess.run([sys.executable, "-c", CHILD, str(n), op], capture_output=True, text=True, timeout=120)
    if p.returncode == 0 and "ok" in p.stdout:
        return "ok"
    err = (p.stderr.strip().splitlines() or [""])[-1][:60]
    return f"CRASH (exit {p.returncode}{'; ' + err if err else ''})"


def main() -> int:
    import exudyn as exu

    print(f"exudyn {exu.__version__}")
    for n in (7, 8, 14):
        for op in ("create", "index", "add", "from_list", "list_index", "list_add", "list_of_reals"):
            print(f"symbolic Vector of {n:2d} entries, {op:13s}: {status(n, op)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
