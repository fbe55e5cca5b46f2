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


def print_table(con, title: str, headers, rows, *, key_columns: int = 1) -> None:
    """Print a compact rich table (no vertical rules) that fits the console: every column is at
    least as wide as its longest cell, so numbers are never cut or folded; headers wrap at spaces
    (``_`` in a header is shown as a space for that). When the columns do not fit side by side,
    the table is printed in parts, each repeating the first ``key_columns`` columns."""
    import io

    from rich import box
    from rich.table import Table

    headers = [str(h).replace("_", " ") for h in headers]
    rows = [[str(x) for x in r] for r in rows]
    widths = [max([len(r[j]) for r in rows] + [max((len(w) for w in h.split()), default=1)])
              for j, h in enumerate(headers)]

    natural = [max(w, len(h)) for w, h in zip(widths, headers)]

    def build(cols, label, caps):
        t = Table(title=label, box=box.SIMPLE_HEAD, padding=(0, 1), collapse_padding=True)
        for j in cols:
            t.add_column(headers[j], justify="right", min_width=widths[j] + 2, max_width=caps[j] + 2)  # + padding
        for r in rows:
            t.add_row(*[r[j] for j in cols])
        return t

    def width(cols, caps):  # the width the part takes with these column caps (a wide render)
        from rich.console import Console

        wide = Console(width=10_000, file=io.StringIO(), color_system=None)
        wide.print(build(cols, None, caps))
        return max(map(len, wide.file.getvalue().splitlines()))

    keys = list(range(min(key_columns, len(headers))))
    parts, cur = [], list(keys)
    for j in range(len(keys), len(headers)):
        if len(cur) > len(keys) and width(cur + [j], widths) > con.width:
            parts.append(cur)
            cur = list(keys)
        cur.append(j)
    parts.append(cur)
    for n, cols in enumerate(parts):
        caps = natural if width(cols, natural) <= con.width else widths  # headers wrap only if needed
        con.print(build(cols, title if n == 0 else f"(continued, part {n + 1} of {len(parts)})", caps))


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


animate_option = click.option("--animate", "animate", default=None, metavar="HTML",
                              help="also write the run as a meshcat animation (one self-contained HTML file)")


def write_run_animation(op, history, path, title: str) -> None:
    """The direct run ``history`` (kept with ``keep_poses``) as an offline meshcat HTML file."""
    from pilotsim.stages.direct import run_animation
    from pilotsim.viz.animation import write_animation_html

    anim = run_animation(op, history, title=title)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_animation_html(path, anim)
    click.echo(f"animation: {path} ({len(anim.time_s)} frames, {len(anim.bodies)} bodies)")
