"""pilotsim batch GRID_OR_CASE_GLOB...: many cases, local process pool or a Dask cluster."""
import click

from pilotsim.commands._common import set_option


@click.command("batch")
@click.argument("inputs", nargs=-1, required=True)
@click.option("--workers", type=click.IntRange(min=0), default=0, show_default=True,
              help="local worker processes (0 = all cores); ignored with --scheduler")
@click.option("--scheduler", default=None, metavar="ADDR",
              help="run on a Dask distributed cluster, e.g. tcp://10.0.0.5:8786")
@click.option("--scheduler-file", default=None, metavar="FILE",
              help="Dask scheduler file (dask scheduler --scheduler-file FILE)")
@click.option("--resume", is_flag=True, help="skip cases whose result files are complete and valid")
@click.option("--out", default=None, help="output folder (default: the grid's output, else results/batch/<name>)")
@click.option("--dry-run", is_flag=True, help="list the cases and exit")
@click.option("--no-progress", is_flag=True, help="no progress bar")
@set_option
def command(inputs, workers, scheduler, scheduler_file, resume, out, dry_run, no_progress, overrides):
    """Run grid files (base case x parameter lists x pilot population) and case files as one
    batch: one result file per case in the output folder, plus summary.csv / summary.h5. Exit code
    3 when any case failed (the summary is written all the same)."""
    from pilotsim.orchestration.batch import expand_inputs, make_runner, run_batch, write_summary

    import sys
    from dataclasses import replace

    tasks, out_dir = expand_inputs(list(inputs), out, overrides)
    tasks = [replace(t, command_line=tuple(sys.argv)) for t in tasks]
    if dry_run:
        for t in tasks:
            click.echo(f"{t.name}  {' '.join(t.overrides)}")
        click.echo(f"{len(tasks)} cases -> {out_dir}")
        return
    from pilotsim.orchestration.batch import batch_lock

    with batch_lock(out_dir):   # one batch per output folder, summary included
        runner = make_runner(workers, scheduler, scheduler_file)
        try:
            rep = run_batch(tasks, out_dir, runner=runner, resume=resume, progress=not no_progress)
        finally:
            runner.close()
        csv_path, h5_path = write_summary(tasks, out_dir)
    n_ok = len(rep.outcomes) - len(rep.failed)
    click.echo(f"{len(tasks)} cases: {n_ok} done, {len(rep.failed)} failed, {len(rep.skipped)} skipped "
               f"(resume) in {rep.wall_s:.1f} s on {rep.workers or '-'} {rep.runner or ''} workers")
    for o in rep.failed:
        click.echo(f"  failed {o.name} [{o.stage}]: {o.error}")
    click.echo(f"summary: {csv_path}, {h5_path}")
    if rep.failed:
        from pilotsim.errors import SolveError

        raise SolveError(f"batch: {len(rep.failed)} of {len(tasks)} cases failed (the others are in "
                         f"{out_dir}; one <case>.error.json each; --resume reruns only those)")
