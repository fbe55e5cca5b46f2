"""The public API (issue 16 point 10): the example of docs/api.md runs as written, and the API
objects agree with the CLI's result files."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _example() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(encoding="utf-8"), re.S)
    assert len(blocks) == 1
    return blocks[0]


def test_docs_api_example_runs(tmp_path):
    code = _example()
    r = subprocess.run([sys.executable, "-W", "error::FutureWarning", "-c", code], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "critical gearing" in r.stdout and "mayo-meso" in r.stdout
    assert (tmp_path / "results.h5").is_file()


def test_import_pilotsim_is_light_and_lists_the_api():
    code = ("import sys, pilotsim; print(sorted(m for m in ('numpy', 'exudyn', 'scipy') if m in sys.modules));"
            "print(all(callable(getattr(pilotsim, n)) for n in pilotsim.__all__ if n != '__version__'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]", "True"]


def test_read_bdft_matches_the_cli_result(tmp_path):
    from click.testing import CliRunner

    import pilotsim
    from pilotsim.cli import main
    from pilotsim.io.hdf5 import read_stage

    out = tmp_path / "r.h5"
    assert CliRunner().invoke(main, ["impedance", "lever_antagonist", "--out", str(out)]).exit_code == 0
    frd = pilotsim.read_bdft(out)
    b = read_stage(out, "bdft_linear")
    assert [f.name for f in frd] == list(b["labels"])
    np.testing.assert_array_equal(frd[0].frdata.reshape(-1), b["lever_rotation"][0])
    np.testing.assert_allclose(frd[0].omega, 2 * np.pi * b["frequency_hz"])
    tab = pilotsim.read_impedance(out)
    assert tab[0]["K_n_m_rad"] == float(np.ravel(read_stage(out, "impedance")["K_n_m_rad"])[0])
