"""CLI list/range options (issue 19.2): one validated parser (pilotsim.commands._common.parse_range)
and finite, bounded number options; every error is one line naming the option, exit code 2."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.commands._common import parse_range
from pilotsim.errors import CaseError

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "collective_left_p50.yaml")


def test_parse_range_inclusive_and_lists():
    assert parse_range("10:90:40", "--position") == [10.0, 50.0, 90.0]
    assert parse_range("1,2.5", "--kp") == [1.0, 2.5]
    assert parse_range("5:5:1", "--x") == [5.0]
    v = parse_range("1:8:0.5", "--freqs")
    assert len(v) == 15 and math.isclose(v[-1], 8.0)


@pytest.mark.parametrize("text, why", [
    ("1:5:0", "STEP > 0"), ("1:5:-1", "STEP > 0"), ("90:10:10", "reversed START:STOP:STEP range"),
    ("0:inf:1", "finite"), ("nan", "finite"), ("1,inf", "finite"), ("1:2", "START:STOP:STEP"),
    ("", "empty"), ("1,,2", "empty item"), ("a,b", "numbers"), ("0:1e9:1e-3", "at most"),
])
def test_parse_range_rejects(text, why):
    with pytest.raises(CaseError) as ei:
        parse_range(text, "--opt")
    msg = str(ei.value)
    assert msg.startswith("--opt ") and why in msg and "\n" not in msg


def test_parse_range_bounds():
    with pytest.raises(CaseError, match=r"value 150: expected values in \[0, 100\] %"):
        parse_range("10,150", "--position", lo=0, hi=100, unit="%")
    with pytest.raises(CaseError, match=r"value -0.5: expected values >= 0"):
        parse_range("-0.5", "--kp", lo=0)
    with pytest.raises(CaseError, match=r"value 0: expected values > 0 Hz"):
        parse_range("0,1", "--freqs", lo=0, lo_open=True, unit="Hz")


@pytest.mark.parametrize("args, option", [
    (["sweep", CASE, "--freqs", "1:8:0"], "--freqs"),
    (["sweep", CASE, "--freqs", "8:1:0.5"], "--freqs"),
    (["sweep", CASE, "--freqs", "-1,2"], "--freqs"),
    (["sweep", CASE, "--workers", "-1"], "--workers"),
    (["sweep", CASE, "--position", "150"], "--position"),
    (["sweep", CASE, "--amplitude", "inf"], "--amplitude"),
    (["impedance", CASE, "--position", "90:10:10"], "--position"),
    (["impedance", CASE, "--position", "1:5:0"], "--position"),
    (["impedance", CASE, "--kp", "nan"], "--kp"),
    (["impedance", CASE, "--kp", "0:inf:1"], "--kp"),
    (["impedance", CASE, "--kp", "0:2:0.5,1"], "--kp"),
    (["impedance", CASE, "--kd", "-1"], "--kd"),
    (["impedance", CASE, "--delay", "nan"], "--delay"),
    (["inverse", CASE, "--path", "10:90:0"], "--path"),
    (["inverse", CASE, "--path", "10:190:4"], "--path"),
    (["inverse", CASE, "--path", "10:90:inf"], "--path"),
    (["inverse", CASE, "--path", "10:90:4", "--rate", "0"], "--rate"),
    (["inverse", CASE, "--path", "10:90:1e9"], "--path"),
    (["inverse", CASE, "--position", "10:90:0"], "--position"),
    (["multisine", CASE, "--rms", "-1"], "--rms"),
    (["multisine", CASE, "--duration", "inf"], "--duration"),
    (["report", CASE, "--workers", "-1"], "--workers"),
    (["refs", "mayo-meso", "--freq", "nan"], "--freq"),
])
def test_cli_option_errors_one_line(args, option, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, (r.exit_code, r.output)
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]  # info lines
    assert len(lines) == 1 and lines[0].startswith("Error: "), r.output
    assert option in lines[0] and "Traceback" not in r.output
    assert not any(tmp_path.iterdir()), "nothing may be written"
