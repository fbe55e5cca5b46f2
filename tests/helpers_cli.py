"""Shared CLI helpers of the tests: run a pilotsim command in-process, and check the one-line
bad-input error (exit 2, one line naming the items, no traceback, nothing written)."""
from __future__ import annotations

from click.testing import CliRunner


def cli(*args):
    """``pilotsim ARGS`` through click's runner (the result object)."""
    from pilotsim.cli import main
    return CliRunner().invoke(main, list(args))


def one_line_error(r, out, *words):
    """``r`` failed with exit 2 and one line (the ``using ...`` notes aside) that contains every
    one of ``words``, without a traceback, and ``out`` was not written."""
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
    assert len(lines) == 1 and "Traceback" not in r.output, r.output
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not out.exists()
