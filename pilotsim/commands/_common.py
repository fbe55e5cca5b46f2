"""Shared CLI options and helpers."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from pilotsim.errors import CaseError


def parse_list(text: str | None, what: str) -> list[float] | None:
    """'10,50,90' or '1:8:0.5' (start:stop:step, inclusive) -> floats."""
    if text is None:
        return None
    try:
        if ":" in text:
            a, b, st = (float(x) for x in text.split(":"))
            n = int(round((b - a) / st)) + 1
            return [a + i * st for i in range(n)]
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise CaseError(f"{what}: expected a list like 10,50,90 or start:stop:step, got {text!r}") from None


def result_path(case, out: str | None) -> Path:
    if out:
        return Path(out)
    return Path(case.spec.output.dir) / case.name / "results.h5"


def console():
    """A rich Console as wide as the terminal (``$COLUMNS`` when set; 80 when not a terminal), so
    that tables fit: rich wraps the cells instead of the terminal wrapping the lines."""
    from rich.console import Console

    return Console()


def command_line() -> list[str]:
    return list(sys.argv)


set_option = click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                          help="override a case key, e.g. --set inceptor.position_pct=10")
def _allow_replace(ctx, param, value):
    if value:
        from pilotsim.io import hdf5

        hdf5.ALLOW_REPLACE = True
    return value


#: ``--overwrite``: replace stages of the result file that another run (other case or arguments)
#: wrote; without it such a write is refused with a one-line error (pilotsim.io.hdf5.write_stages)
overwrite_option = click.option("--overwrite", is_flag=True, expose_value=False, callback=_allow_replace,
                                help="replace result groups written by another run (other case, --set or "
                                     "arguments) instead of refusing")


def out_option(f):
    f = overwrite_option(f)
    return click.option("--out", default=None, help="result file (default results/<case>/results.h5)")(f)
