"""No command writes into the working folder: Exudyn's solution file
(``solution/coordinatesSolution.txt``, written by every solve unless ``solution.file.write`` is
off) and OpenSim's ``opensim.log`` (opened at its first message in the folder current at that
time: the working folder, or a model file's folder while OpenSim reads it) were found committed at
the top of the repository. Each run here is a fresh Python process (the OpenSim logger is
process-global: in this process another test may already have opened or removed its file) in an
empty working folder, writing its result elsewhere; afterwards the working folder (and the
model's folder) hold exactly what they held before."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from helpers_osim import opensim_or_skip, spline_osim_text, spline_xml

ROOT = Path(__file__).resolve().parents[1]


def _run(args, cwd, timeout=300):
    extra = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]   # no '' (= the cwd)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *extra]))
    r = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_direct_run_writes_nothing_into_the_working_folder(tmp_path):
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    _run(["-m", "pilotsim", "sweep", str(ROOT / "cases" / "lever_antagonist.yaml"), "--freqs", "3",
          "--workers", "1", "--no-progress", "--set", "sweep.duration_s=2", "--set", "sweep.settle_s=1",
          "--out", str(out / "sweep.h5")], cwd)
    assert (out / "sweep.h5").is_file()            # the run happened and wrote where it was told
    assert _listing(cwd) == []


def test_an_opensim_helper_writes_no_log_file(tmp_path):
    opensim_or_skip()
    cwd, models = tmp_path / "cwd", tmp_path / "models"
    cwd.mkdir()
    models.mkdir()
    f = models / "two_body.osim"
    f.write_text(spline_osim_text(fx=spline_xml("SimmSpline", [0.0, 1.0, 2.0], [0.01, 0.02, 0.015]),
                                  fy=spline_xml("SimmSpline", [0.0, 2.0], [-0.28, -0.25]),
                                  fz=spline_xml("PiecewiseLinearFunction", [0.0, 2.0], [0.0, 0.01])))
    code = ("import sys; from pathlib import Path; from pilotsim.stages.osim_fidelity import opensim_table; "
            "L = opensim_table(Path(sys.argv[1]), ['mus'], ['flex'], [{'flex': 0.3}, {'flex': 1.2}])[0]; "
            "print('lengths', *L.ravel())")
    r = _run(["-c", code, str(f)], cwd)
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("lengths ")]
    L = [float(x) for x in line.split()[1:]]
    assert len(L) == 2 and all(0.05 < x < 1.0 for x in L) and L[0] != L[1]   # OpenSim ran: muscle lengths
    assert "Loaded model" in r.stdout + r.stderr                             # and logged (to the console)
    assert _listing(cwd) == []
    assert _listing(models) == ["two_body.osim"]
