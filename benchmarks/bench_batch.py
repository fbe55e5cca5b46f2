"""Benchmark of batch runs (on demand): ``python benchmarks/bench_batch.py [--n 50]``.

* a population impedance study (``cases/grids/population_50.yaml``: N pilots of the shipped
  example population, impedance at 10/50/90 % travel with and without reflex) on the local
  process pool with 1 and 2 workers: wall time, speed-up, efficiency (speed-up / workers);
* the same batch on a Dask ``LocalCluster`` (2 worker processes, 1 thread each, loopback):
  wall time and per-case difference to the local pool;
* dispatch overhead per case of each path with a no-op case function (200 tasks).

Wall times include starting the pool / connecting the client, writing every result file and
the summary. Prints the load average too: the numbers are only meaningful on an idle machine.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
warnings.filterwarnings("ignore", category=DeprecationWarning)


def _noop(task):
    return task.name


def _tasks(n, out):
    from pilotsim.orchestration.batch import CaseTask, expand_grid

    tasks = expand_grid(ROOT / "cases" / "grids" / "population_50.yaml", out)
    if n > len(tasks):
        raise SystemExit(f"--n {n}: the grid has {len(tasks)} pilots")
    return [CaseTask(**{**t.__dict__, "out_dir": str(out)}) for t in tasks[:n]]


def _run(label, tasks, out, runner):
    from pilotsim.orchestration.batch import run_batch, write_summary

    t0 = time.perf_counter()
    rep = run_batch(tasks, out, runner=runner, progress=False)
    runner.close()
    write_summary(tasks, out)
    wall = time.perf_counter() - t0
    busy = sum(o.wall_s for o in rep.outcomes)
    print(f"{label:<28} {len(tasks)} cases, {len(rep.failed)} failed: wall {wall:7.1f} s, "
          f"{wall / len(tasks):.2f} s/case, sum of case times {busy:.1f} s "
          f"(mean {busy / len(tasks):.2f} s), load avg {os.getloadavg()[0]:.1f}", flush=True)
    return wall


def _dispatch(label, runner, n=200):
    from pilotsim.orchestration.batch import CaseTask

    tasks = [CaseTask(name=f"noop{i}", base="", overrides=(), params={}, out_dir="") for i in range(n)]
    list(runner.completed([runner.submit(_noop, t) for t in tasks[:4]]))  # warm-up (worker start)
    t0 = time.perf_counter()
    futs = [runner.submit(_noop, t) for t in tasks]
    for fu in runner.completed(futs):
        fu.result()
    dt = time.perf_counter() - t0
    runner.close()
    print(f"{label:<28} dispatch overhead {1e3 * dt / n:.2f} ms/case ({n} no-op tasks, 2 workers)", flush=True)
    return dt / n


def main():
    from distributed import LocalCluster

    from pilotsim.orchestration.batch import DaskRunner, LocalRunner

    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--keep", default=None, help="keep the result folders under this folder")
    args = ap.parse_args()
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_batch_"))
    print(f"cores {os.cpu_count()}, load avg {os.getloadavg()[0]:.1f}, results under {root}")
    walls = {}
    for w in (1, 2):
        out = root / f"local{w}"
        walls[w] = _run(f"local pool, {w} worker(s)", _tasks(args.n, out), out, LocalRunner(w))
    s = walls[1] / walls[2]
    print(f"speed-up 1 -> 2 workers: {s:.2f}, efficiency {s / 2:.2f}")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        out = root / "dask2"
        wd = _run("dask LocalCluster, 2 workers", _tasks(args.n, out), out, DaskRunner(cluster.scheduler_address))
        print(f"dask vs local pool (2 workers): {(wd - walls[2]) / args.n * 1e3:+.0f} ms/case")
        d_dask = _dispatch("dask LocalCluster", DaskRunner(cluster.scheduler_address))
    d_loc = _dispatch("local pool", LocalRunner(2))
    print(f"dispatch overhead dask - local: {1e3 * (d_dask - d_loc):+.2f} ms/case")
    if not args.keep:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
