"""Shared CLI options and helpers."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import click

from pilotsim.errors import CaseError


#: most values a list or START:STOP:STEP range option may expand to
MAX_RANGE_VALUES = 10_000


def parse_range(text: str | None, option: str, *, lo: float = -math.inf, hi: float = math.inf,
                lo_open: bool = False, unit: str = "", max_values: int = MAX_RANGE_VALUES) -> list[float] | None:
    """THE parser of list/range options: ``'10,50,90'`` or ``'1:8:0.5'`` (START:STOP:STEP, STOP
    included when on the grid) -> floats, each finite and in [lo, hi] (``lo_open``: > lo).
    A range needs STEP > 0 and START <= STOP (a reversed range is an error, never silently
    empty); at most ``max_values`` values. Errors: one :class:`CaseError` line naming ``option``."""
    if text is None:
        return None
    shown = text if len(text) <= 60 else text[:57] + "..."
    u = f" {unit}" if unit else ""

    def fail(why):
        raise CaseError(f"{option} {shown!r}: {why}")
    try:
        if ":" in text:
            parts = [float(x) for x in text.split(":")]
            if len(parts) != 3:
                raise ValueError
        else:
            items = text.split(",")
            values = [float(x) for x in items if x.strip()]
    except ValueError:
        fail("expected a list like 10,50,90 or START:STOP:STEP of numbers")
    if ":" not in text and text.strip() and any(not x.strip() for x in items):
        fail("empty item; expected a list like 10,50,90 or START:STOP:STEP")
    if ":" in text:
        a, b, st = parts
        if not all(math.isfinite(x) for x in parts):
            fail("expected finite START:STOP:STEP")
        if st <= 0:
            fail(f"expected STEP > 0, got {st:g}")
        if b < a:
            fail(f"reversed START:STOP:STEP range (STOP {b:g} < START {a:g}); expected START <= STOP")
        n = math.floor((b - a) / st + 1e-9) + 1
        if n > max_values:
            fail(f"{n} values; expected at most {max_values} (use a larger STEP)")
        values = [a + i * st for i in range(n)]
    if not values:
        fail("empty; expected at least one value")
    if len(values) > max_values:
        fail(f"{len(values)} values; expected at most {max_values}")
    for v in values:
        if not math.isfinite(v):
            fail(f"value {v}: expected finite numbers")
        if v < lo or (lo_open and v == lo) or v > hi:
            rng = (f"> {lo:g}" if lo_open else f">= {lo:g}") if math.isfinite(lo) else ""
            if math.isfinite(hi):
                rng = f"in [{lo:g}, {hi:g}]" if not lo_open else f"in ({lo:g}, {hi:g}]"
            fail(f"value {v:g}: expected values {rng}{u}")
    return values


def parse_list(text: str | None, what: str, **limits) -> list[float] | None:
    """'10,50,90' or '1:8:0.5' (start:stop:step, inclusive) -> floats (:func:`parse_range`)."""
    return parse_range(text, what, **limits)


class FiniteFloat(click.ParamType):
    """A click float option that is finite and in [lo, hi] (``lo_open``: > lo)."""

    name = "number"

    def __init__(self, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False):
        self.lo, self.hi, self.lo_open = lo, hi, lo_open

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            v = value
        else:
            try:
                v = float(value)
            except (TypeError, ValueError):
                self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(v):
            self.fail(f"{value!r}: expected a finite number", param, ctx)
        if v < self.lo or (self.lo_open and v == self.lo) or v > self.hi:
            lo = (f"> {self.lo:g}" if self.lo_open else f">= {self.lo:g}") if math.isfinite(self.lo) else ""
            hi = f"<= {self.hi:g}" if math.isfinite(self.hi) else ""
            self.fail(f"{v:g}: expected a number {' and '.join(x for x in (lo, hi) if x)}", param, ctx)
        return v


def result_path(case, out: str | None) -> Path:
    if out:
        return Path(out)
    return Path(case.spec.output.dir) / case.name / "results.h5"


def check_output(path: Path, where: str = "--out") -> Path:
    """Refuse early (before any computation) an output file whose folder cannot be made or written:
    a path component that is a file, or a folder without write permission. Creates nothing."""
    import os

    path = Path(path)
    if path.is_dir():
        raise CaseError(f"{where} {path}: is a folder; expected a result file path")
    anc = path.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise CaseError(f"{where} {path}: '{anc}' is a file, expected a folder (output.dir or --out)")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise CaseError(f"{where} {path}: folder '{anc}' is not writable (permission denied)")
    return path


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


def gain_schedule_line(sched, motion: str, n_clipped: int = 0) -> str:
    """One printed line of a gain schedule along a motion (pilotsim.stages.gain_schedule)."""
    import numpy as np

    clip = f"; {n_clipped} activation entries clipped to [0, 1]" if n_clipped else ""
    return (f"  gain schedule K({sched.variable}) of the {motion} (source: {sched.source}): K "
            f"{np.min(sched.gain):.3g}-{np.max(sched.gain):.3g}, rest gain {sched.rest_gain:g} in "
            f"{int(sched.at_rest.sum())} of {len(sched.t)} frames{clip}")
