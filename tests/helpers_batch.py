"""Set-up shared by the batch tests (not a test module): grid files, the run log and summary, a
``pilotsim batch`` in a child process (its own session, SIGINT restored), waiting for its first
result, the check that every result file written is complete, and the process helpers of the
fault tests (alive, gone, workers, children, SIGINT disposition from /proc)."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pilotsim.orchestration.batch import BATCH_LOCK, RUN_LOG, WORKER_LOCK, expand_grid, result_is_valid

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "cases" / "collective_left_p50.yaml"
#: small cases: one lever position, a coarse frequency grid
SMALL = ["impedance.positions_pct=[50.0]", "impedance.n_freq=40"]
#: the one line a batch prints on stderr when Ctrl-C stops it
INTERRUPTED = "Interrupted: no result file was written for the unfinished stage."


def grid_file(tmp_path, name="g.yaml", **body) -> Path:
    body.setdefault("base", str(BASE))
    p = tmp_path / name
    p.write_text(yaml.safe_dump(body, sort_keys=False))
    return p


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def log_lines(out: Path):
    p = out / RUN_LOG
    return [ln.split() for ln in p.read_text().splitlines()] if p.exists() else []


def _default_sigint():
    # a test run started in the background of a non-interactive shell inherits SIGINT = ignored,
    # and Python keeps an inherited SIG_IGN: restore the default so the child sees Ctrl-C
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_batch(grid, out, *extra):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "pilotsim", "batch", str(grid), "--out", str(out),
                             "--workers", "2", "--no-progress", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, env=env,
                            preexec_fn=_default_sigint)


def wait_first_result(proc, out, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if out.is_dir() and any(not p.name.startswith(".") for p in out.glob("*.h5")):
            return
        if proc.poll() is not None:
            pytest.fail(f"batch ended before the first result: {proc.communicate()}")
        time.sleep(0.02)
    pytest.fail("no result file appeared")


def check_no_corrupt(out, tasks):
    by_name = {t.name: t for t in tasks}
    done = set()
    for p in out.glob("*.h5"):
        if p.name.startswith("."):
            continue
        t = by_name[p.stem]
        assert result_is_valid(t), p
        done.add(t.name)
    return done


def running_batch(tmp_path, *, n: int, seed: int):
    """(grid file, output folder, tasks, process): a batch of ``n`` example-population pilots
    (small cases) started in a child process, returned once its first result file exists."""
    g = grid_file(tmp_path, set=SMALL, population={"spec": "example", "n": n, "seed": seed})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = start_batch(g, out)
    wait_first_result(proc, out)
    return g, out, tasks, proc


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:   # a zombie is dead for our purpose
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


def worker_pids(out, parent_pid):
    return {int(ln[2]) for ln in log_lines(out) if ln[3] == "start" and int(ln[2]) != parent_pid}


def wait_gone(pids, timeout=20.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if not any(alive(p) for p in pids):
            return True
        time.sleep(0.1)
    return False


def children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def sigint_state(pid: int) -> str:
    """'caught' (a Python handler: KeyboardInterrupt), 'ignored', 'default' or '?' from /proc."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            st = dict(ln.split(":", 1) for ln in fh if ":" in ln)
    except OSError:
        return "?"
    bit = 1 << (signal.SIGINT - 1)
    if int(st["SigIgn"], 16) & bit:
        return "ignored"
    state = "caught" if int(st["SigCgt"], 16) & bit else "default"
    return state + ("+blocked" if int(st["SigBlk"], 16) & bit else "")


def assert_interrupted(proc, pids, out, *, what: str = "workers"):
    """The batch ``proc`` after a Ctrl-C: exit 130 and exactly the one line :data:`INTERRUPTED` on
    stderr, the processes ``pids`` gone within 10 s, no hidden file in ``out`` besides the lock
    files (no .partial.h5, no .tmp of a write, no lock file of a killed writer)."""
    stdout, stderr = proc.communicate(timeout=120)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert proc.returncode == 130, (proc.returncode, stdout, stderr)
    assert lines == [INTERRUPTED], stderr
    assert wait_gone(pids, timeout=10), f"{what} outlived the interrupted batch"
    hidden = sorted(p.name for p in out.glob(".*") if p.name not in (BATCH_LOCK, WORKER_LOCK))
    assert not hidden, (hidden, sorted(out.iterdir()))
