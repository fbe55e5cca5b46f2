"""Batch faults (issue 19.5): workers die with their parent (kill -9, SIGTERM), a killed worker
loses only its own case (the pool is rebuilt), one batch per output folder (lock files)."""
from __future__ import annotations

import os
import signal
import time

import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.orchestration.batch import BATCH_LOCK, batch_lock, expand_grid, result_is_valid

from helpers_batch import (SMALL, alive, assert_interrupted, check_no_corrupt, children, grid_file, log_lines,
                           read_csv, running_batch, sigint_state, start_batch, wait_gone, worker_pids)


def test_batch_on_a_folder_locked_by_another_holder_is_refused_in_process(tmp_path):
    from pilotsim.orchestration.batch import _flock

    g = grid_file(tmp_path, set=SMALL, grid={"reflex.kp": [0.0]})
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
    g = grid_file(tmp_path, set=SMALL, grid={"reflex.kp": [0.0]})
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
    g, out, tasks, proc = running_batch(tmp_path, n=6, seed=7)
    workers = worker_pids(out, proc.pid)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)   # the parent only: its workers must not go on
    proc.wait()
    assert wait_gone(workers), "workers outlived their parent"
    done_before = check_no_corrupt(out, tasks)
    proc = start_batch(g, out, "--resume")
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert f"{len(done_before)} skipped" in stdout
    assert all(result_is_valid(t) for t in tasks)


@pytest.mark.slow
def test_sigterm_of_the_parent_stops_workers_and_leaves_no_temp_files(tmp_path):
    _, out, tasks, proc = running_batch(tmp_path, n=6, seed=8)
    workers = worker_pids(out, proc.pid)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode != 0 and "Traceback" not in stderr, stderr
    assert wait_gone(workers)
    check_no_corrupt(out, tasks)
    assert not list(out.glob(".*.tmp")) and not list(out.glob(".*.partial.h5"))


@pytest.mark.slow
def test_a_killed_worker_loses_only_its_own_case(tmp_path):
    g = grid_file(tmp_path, set=SMALL, population={"spec": "example", "n": 8, "seed": 9})
    out = tmp_path / "out"
    tasks = expand_grid(g, out)
    proc = start_batch(g, out)
    t0 = time.time()
    victim = None
    while victim is None and time.time() - t0 < 120:
        running = {}
        for ln in log_lines(out):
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
    rows = read_csv(out / "summary.csv")
    n_failed = sum(r["status"] != "ok" for r in rows)
    assert n_failed <= 1, [r for r in rows if r["status"] != "ok"]
    assert sum(r["status"] == "ok" for r in rows) >= len(tasks) - 1


def test_dry_run_does_not_take_the_lock(tmp_path):
    g = grid_file(tmp_path, set=SMALL, grid={"reflex.kp": [0.0, 0.8]})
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
    _, out, tasks, proc = running_batch(tmp_path, n=8, seed=11)
    workers = worker_pids(out, proc.pid)
    assert workers and all(alive(p) for p in workers), workers   # the batch is running on its workers
    if target == "group":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, signal.SIGINT)
    assert_interrupted(proc, workers, out)
    done = check_no_corrupt(out, tasks)
    assert 1 <= len(done) < len(tasks), done   # interrupted after the first result, before the last
    assert not (out / "summary.h5").exists()


@pytest.mark.slow
def test_sigint_while_the_workers_start(tmp_path):
    """Ctrl-C (SIGINT to the process group) while the pool's worker processes are still starting:
    Python runs in them with its own SIGINT handler (/proc status: caught, not yet ignored by
    _worker_init). Before 2026-12-17 each such worker printed a KeyboardInterrupt traceback from
    multiprocessing's spawn_main; now they are started with SIGINT blocked. Exit 130, one line,
    no process of the pool left, nothing written."""
    g = grid_file(tmp_path, set=SMALL, population={"spec": "example", "n": 4, "seed": 12})
    out = tmp_path / "out"
    proc = start_batch(g, out)
    t0, starting = time.time(), []
    while len(starting) < 2 and time.time() - t0 < 60 and proc.poll() is None:
        states = {c: sigint_state(c) for c in children(proc.pid)}
        starting = [c for c, st in states.items() if st.startswith("caught")]
        time.sleep(0.005)
    assert len(starting) >= 2, "no two workers seen starting"
    # the mechanism: a starting worker holds SIGINT blocked until _worker_init ignores it
    assert all(states[c] == "caught+blocked" for c in starting), states
    kids = children(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)
    assert_interrupted(proc, kids, out, what="processes of the pool")
    assert not (out / "summary.csv").exists(), sorted(out.iterdir())
