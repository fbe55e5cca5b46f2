"""``pilotsim report CASE``: run the whole chain of a case and write a report folder (the chain:
:mod:`pilotsim.orchestration.report`, for a composed pilot :mod:`pilotsim.orchestration.fullpilot_report`)."""
from __future__ import annotations

from pathlib import Path

import click

from pilotsim.commands._common import command_line, set_option


@click.command("report")
@click.argument("case")
@click.option("--out", "out_dir", default=None, help="report folder (default results/<case>/report)")
@click.option("--quick", is_flag=True, help="short path, 3 sweep frequencies of 6 s runs (a smoke run)")
@click.option("--workers", type=click.IntRange(min=0), default=None, help="sweep worker processes (default: case sweep.workers)")
@set_option
def command(case, out_dir, quick, workers, overrides):
    """Run the whole chain of CASE and write results.h5, figures, animation.html and report.md."""
    from rich.console import Console

    from pilotsim.case.load import load_case
    from pilotsim.orchestration.report import run_report

    con = Console()
    c = load_case(case, overrides)
    out = Path(out_dir) if out_dir else Path(c.spec.output.dir) / c.name / "report"
    md = run_report(c, out, quick=quick, workers=workers, con=con, command_line=command_line())
    con.print(f"report: {md}")
    con.print(f"results: {out / 'results.h5'}")
