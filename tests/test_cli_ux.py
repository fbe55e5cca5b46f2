"""CLI start-up, table widths and report.md rendering (issue 16 point 8)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
from click.testing import CliRunner

from pilotsim.cli import main


def test_version_and_help_start_without_the_numeric_stack():
    code = ("import sys; from pilotsim.cli import main\n"
            "heavy = [m for m in ('numpy', 'scipy', 'exudyn', 'h5py', 'matplotlib') if m in sys.modules]\n"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    # --help lists every command without importing any command module's numeric stack either
    code = ("import sys\nfrom click.testing import CliRunner\nfrom pilotsim.cli import main\n"
            "r = CliRunner().invoke(main, ['--help'])\nassert r.exit_code == 0, r.output\n"
            "print(','.join(m for m in ('numpy', 'scipy', 'exudyn', 'h5py', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
    # the start-up TIME is a benchmark (benchmarks/bench_cli_startup.py), not a timed test


def test_help_lists_every_command_with_its_help():
    r = CliRunner().invoke(main, ["--help"])
    assert r.exit_code == 0
    for name, words in (("import-osim", "OpenSim"), ("plot-population", "Population"), ("impedance", "impedance")):
        line = next(ln for ln in r.output.splitlines() if ln.strip().startswith(name + " "))
        assert words.lower() in line.lower(), line
    # a lazily loaded command runs as before
    assert CliRunner().invoke(main, ["refs"]).exit_code == 0


def test_tables_fit_a_100_column_terminal(tmp_path):
    for args in (["impedance", "lever_antagonist", "--out", str(tmp_path / "a.h5")],
                 ["inverse", "collective_left_p50", "--position", "50", "--out", str(tmp_path / "b.h5")]):
        r = CliRunner(env={"COLUMNS": "100"}).invoke(main, args)
        assert r.exit_code == 0, r.output
        # everything rich prints (tables, notes) fits; click's one-line notices are not tables
        rich_lines = [ln for ln in r.output.splitlines()
                      if not ln.startswith(("using ", "Warning:", "results:"))]
        assert any("─" * 20 in ln for ln in rich_lines)  # the table's header rule
        assert max(len(ln) for ln in rich_lines) <= 100, max(rich_lines, key=len)
        # no number is cut with an ellipsis
        assert "…" not in r.output


def _tables(md: str):
    """(header cells, body rows) of every table of ``md`` rendered by markdown-it (GFM tables)."""
    from markdown_it import MarkdownIt

    tokens = MarkdownIt("commonmark").enable("table").parse(md)
    out, cur, row, in_head = [], None, None, False
    for t in tokens:
        if t.type == "table_open":
            cur = ([], [])
        elif t.type == "thead_open":
            in_head = True
        elif t.type == "thead_close":
            in_head = False
        elif t.type == "tr_open":
            row = []
        elif t.type == "inline" and row is not None:
            row.append(t.content)
        elif t.type == "tr_close":
            (cur[0].extend(row) if in_head else cur[1].append(row))
            row = None
        elif t.type == "table_close":
            out.append(cur)
    return out


def test_report_md_tables_render(tmp_path):
    from pilotsim.case.load import load_case
    from pilotsim.orchestration.report import write_markdown
    from pilotsim.io.hdf5 import Dataset, write_stages

    f = np.array([1.5, 3.0, 6.0])
    write_stages(tmp_path / "r.h5", {"sweep": ({
        "frequency_hz": Dataset(f, "Hz"),
        "lever_rotation": Dataset(np.array([[1e-3 + 1e-3j, 2e-3, 5e-4j]]), "rad/(m/s^2)", ("", "frequency_hz")),
        "settled": Dataset(np.array([[True, True, False]]), "1", ("", "frequency_hz"))},
        {"axis": "z", "amplitude_m_s2": 1.0, "position_pct": 50.0, "kp": 0.8, "kd": 0.08})},
        case_text="name: x\n")
    md = write_markdown(tmp_path / "r.h5", tmp_path, case=load_case("collective_left_p50"), figures={},
                        wall_s=1.0).read_text()
    tables = _tables(md)
    assert tables
    for head, body in tables:
        assert all(len(r) == len(head) for r in body), (head, body)
    head, body = tables[-1]
    assert head[1] == "|theta/a| mrad/(m/s^2)" and [r[3] for r in body] == ["yes", "yes", "NO"]
