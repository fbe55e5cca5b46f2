"""Batch faults (issue 19.5): workers die with their parent (kill -9, SIGTERM), a killed worker
loses only its own case (the pool is rebuilt), one batch per output folder (lock files)."""
from __future__ import annotations

import os
import signal
import time

import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.orchestration.batch import BATCH_LOCK, WORKER_LOCK, batch_lock, expand_grid, result_is_valid
import test_batch as tb   # its helpers (a module import: its tests are not collected twice)

SMALL, _check_no_corrupt, _grid, _log_lines = tb.SMALL, tb._check_no_corrupt, tb._grid, tb._log_lines
_read_csv, _start_batch, _wait_first_result = tb._read_csv, tb._start_batch, tb._wait_first_result


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:   # a zombie is dead for our purpose
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


def _worker_pids(out, parent_pid):
    return {int(ln[2]) for ln in _log_lines(out) if ln[3] == "start" and int(ln[2]) != parent_pid}


def _wait_gone(pids, timeout=20.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if not any(_alive(p) for p in pids):
            return True
        time.sleep(0.1)
    return False


def test_batch_on_a_folder_locked_by_another_holder_is_refused_in_process(tmp_path):
    from pilotsim.orchestration.batch import _flock

    g = _grid(tmp_path, set=SMALL, grid={"reflex.kp": [0.0]})
    out = tmp_path / "out"
    out.mkdir()
    held = _flock(out / BATCH_LOCK, "ex")   # another open file description: like another process
    try:
        r = CliRunner().invoke(main, ["batch", str(g), "--out", str(out), "--no-progress"])
    finally:
        held.close()
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1, r.output
    assert "another batch is running on this folder" in lines[0] and str(out) in lines[0]
    assert not list(out.glob("*.h5")) and not (out / "summary.csv").exists()


@pytest.mark.slow
def test_second_batch_on_a_locked_folder_is_refused(tmp_path):
    g = _grid(tmp_path, set=SMALL, grid={"reflex.kp": [0.0]})
    out = tmp_path / "out"
    with batch_lock(out):   # this process plays the live batch
        assert (out / BATCH_LOCK).read_text().split()[1] == str(os.getpid())
        # the lock is per process: a child process (like a second `pilotsim batch`) is refused
        import subprocess
        import sys

        r = subprocess.run([sys.executable, "-m", "pilotsim", "batch", str(g), "--out", str(out), "--no-progress"],
                           capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "another batch is running on this folder" in lines[0]
    assert not list(out.glob("*.h5")), "the refused batch must not write"


def test_lock_is_reentrant_and_released(tmp_path):
    out = tmp_path / "o"
    with batch_lock(out):
        with batch_lock(out):
            pass
    with batch_lock(out):   # released: can be taken again
        pass


@pytest.mark.slow
def test_kill9_of_the_parent_takes_the_workers_down_then_resume(tmp_path):
    g = _grid(tmp_path, set=SMALL, population={"spec": "example", "n": 6, "seed": 7})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = _start_batch(g, out)
    _wait_first_result(proc, out)
    workers = _worker_pids(out, proc.pid)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)   # the parent only: its workers must not go on
    proc.wait()
    assert _wait_gone(workers), "workers outlived their parent"
    done_before = _check_no_corrupt(out, tasks)
    proc = _start_batch(g, out, "--resume")
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert f"{len(done_before)} skipped" in stdout
    assert all(result_is_valid(t) for t in tasks)


@pytest.mark.slow
def test_sigterm_of_the_parent_stops_workers_and_leaves_no_temp_files(tmp_path):
    g = _grid(tmp_path, set=SMALL, population={"spec": "example", "n": 6, "seed": 8})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = _start_batch(g, out)
    _wait_first_result(proc, out)
    workers = _worker_pids(out, proc.pid)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "Traceback" not in stderr, stderr
    assert _wait_gone(workers)
    _check_no_corrupt(out, tasks)
    assert not list(out.glob(".*.tmp")) and not list(out.glob(".*.partial.h5"))


@pytest.mark.slow
def test_a_killed_worker_loses_only_its_own_case(tmp_path):
    g = _grid(tmp_path, set=SMALL, population={"spec": "example", "n": 8, "seed": 9})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = _start_batch(g, out)
    t0 = time.time()
    victim = None
    while victim is None and time.time() - t0 < 120:
        running = {}
        for ln in _log_lines(out):
            if ln[3] == "start":
                running[ln[4]] = int(ln[2])
            else:
                running.pop(ln[4], None)
        if running:
            victim = next(iter(running.values()))
        time.sleep(0.02)
    assert victim is not None, "no case started"
    os.kill(victim, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=900)
    assert "Traceback" not in stderr, stderr
    rows = _read_csv(out / "summary.csv")
    n_failed = sum(r["status"] != "ok" for r in rows)
    assert n_failed <= 1, [r for r in rows if r["status"] != "ok"]
    assert sum(r["status"] == "ok" for r in rows) >= len(tasks) - 1


def test_dry_run_does_not_take_the_lock(tmp_path):
    g = _grid(tmp_path, set=SMALL, grid={"reflex.kp": [0.0, 0.8]})
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["batch", str(g), "--out", str(out), "--dry-run"])
    assert r.exit_code == 0 and "2 cases" in r.output
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("target", ["group", "parent"])
def test_sigint_to_a_running_batch(tmp_path, target):
    """Ctrl-C of a running batch with two workers (``group``: the terminal's SIGINT to the whole
    process group; ``parent``: ``kill -INT`` of the batch process alone): exit 130 and exactly one
    line on stderr (no traceback, no "Exception ignored" of the pool's threads), no worker left
    alive, every result file that exists complete and valid, no temporary or partial file."""
    g = _grid(tmp_path, set=SMALL, population={"spec": "example", "n": 8, "seed": 11})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = _start_batch(g, out)
    _wait_first_result(proc, out)
    workers = _worker_pids(out, proc.pid)
    assert workers and all(_alive(p) for p in workers), workers   # the batch is running on its workers
    if target == "group":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert proc.returncode == 130, (proc.returncode, stdout, stderr)
    assert lines == ["Interrupted: no result file was written for the unfinished stage."], stderr
    assert _wait_gone(workers, timeout=10), "workers outlived the interrupted batch"
    done = _check_no_corrupt(out, tasks)
    assert 1 <= len(done) < len(tasks), done   # interrupted after the first result, before the last
    hidden = sorted(p.name for p in out.glob(".*") if p.name not in (BATCH_LOCK, WORKER_LOCK))
    assert not hidden, hidden   # no .partial.h5, no .tmp of a write, no lock file of a killed writer
    assert not (out / "summary.h5").exists()


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def _sigint_state(pid: int) -> str:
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


@pytest.mark.slow
def test_sigint_while_the_workers_start(tmp_path):
    """Ctrl-C (SIGINT to the process group) while the pool's worker processes are still starting:
    Python runs in them with its own SIGINT handler (/proc status: caught, not yet ignored by
    _worker_init). Before 2026-12-17 each such worker printed a KeyboardInterrupt traceback from
    multiprocessing's spawn_main; now they are started with SIGINT blocked. Exit 130, one line,
    no process of the pool left, nothing written."""
    g = _grid(tmp_path, set=SMALL, population={"spec": "example", "n": 4, "seed": 12})
    out = tmp_path / "out"
    proc = _start_batch(g, out)
    t0, starting = time.time(), []
    while len(starting) < 2 and time.time() - t0 < 60 and proc.poll() is None:
        states = {c: _sigint_state(c) for c in _children(proc.pid)}
        starting = [c for c, st in states.items() if st.startswith("caught")]
        time.sleep(0.005)
    assert len(starting) >= 2, "no two workers seen starting"
    # the mechanism: a starting worker holds SIGINT blocked until _worker_init ignores it
    assert all(states[c] == "caught+blocked" for c in starting), states
    kids = _children(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert proc.returncode == 130, (proc.returncode, stdout, stderr)
    assert lines == ["Interrupted: no result file was written for the unfinished stage."], stderr
    assert _wait_gone(kids, timeout=10), "processes of the pool outlived the interrupted batch"
    hidden = sorted(p.name for p in out.glob(".*") if p.name not in (BATCH_LOCK, WORKER_LOCK))
    assert not hidden and not (out / "summary.csv").exists(), (hidden, sorted(out.iterdir()))
