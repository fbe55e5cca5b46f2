"""Start-up time of the CLI (issue 16 point 8: `pilotsim --version` / `--help` without the
numeric stack). Run on demand: ``python benchmarks/bench_cli_startup.py [--repeat N]``; prints the
best and median wall time of each call. Target: < 0.5 s on an idle 2-core machine (the timed
unit test that checked it until 2026-12-17 passed in CI). Measured 2026-12-17: `--version` 0.078 s,
`--help` 0.120 s, `report --help` 0.101 s (best of 5, load average 0.5, one pytest run on the other
core); with load average 6 from other work `--help` took 0.8-1.0 s. The laziness itself (no numpy,
scipy, exudyn, h5py, matplotlib imported) is a unit test, tests/test_cli_ux.py."""
import argparse
import statistics
import subprocess
import sys
import time


def wall(cmd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, capture_output=True, check=True)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    n = ap.parse_args().repeat
    for args in (["--version"], ["--help"], ["report", "--help"]):
        t = [wall([sys.executable, "-m", "pilotsim", *args]) for _ in range(n)]
        print(f"pilotsim {' '.join(args):15s} best {min(t):.3f} s, median {statistics.median(t):.3f} s ({n} runs)")


if __name__ == "__main__":
    main()
