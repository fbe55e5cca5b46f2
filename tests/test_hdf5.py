"""Round trips and robustness of the HDF5 results layer (pilotsim.io.hdf5)."""
from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from pilotsim.errors import DataError
from pilotsim.io.hdf5 import (LAYOUT_VERSION, Dataset, list_stages, read_provenance, read_stage,
                              write_stage, write_stages)


def _sample_stage(rng):
    t = np.linspace(0.0, 1.0, 51)
    f = np.logspace(-1, 1, 17)
    return {
        "time_s": Dataset(t, "s", ("time_s",)),
        "frequency_hz": Dataset(f, "Hz"),
        "muscle": ["biceps_long", "triceps_lat", "délto\u00efd"],  # UTF-8 survives
        "a": Dataset(rng.random((51, 3)), "1", ("time_s", "muscle"), "activation"),
        "H": Dataset(rng.normal(size=(2, 17)) + 1j * rng.normal(size=(2, 17)), "rad/(m/s^2)",
                     ("", "frequency_hz")),
        "n_runs": Dataset(15, "1"),
        "mass_kg": Dataset(3.25, "kg"),
        "ok": Dataset(np.array([True, False, True]), "1"),
        "counts": Dataset(np.arange(5, dtype=np.int64), "1"),
        "title": "a plain string",
        "nested": {
            "_attrs": {"citation": "Venrooij et al. 2011", "gains": [1.0, 2.5]},
            "z": Dataset(rng.random(4) + 0.5j, "N*m/rad"),
            "deeper": {"k": Dataset(np.eye(3), "N/m")},
        },
    }


def _assert_equal(written: dict, read: dict, where=""):
    for k, v in written.items():
        if k == "_attrs":
            for ak, av in v.items():
                assert read["_attrs"][ak] == av, f"{where}/@{ak}"
            continue
        assert k in read, f"{where}/{k} missing"
        r = read[k]
        if isinstance(v, dict):
            _assert_equal(v, r, f"{where}/{k}")
        elif isinstance(v, Dataset):
            np.testing.assert_array_equal(np.asarray(r), np.asarray(v.data), err_msg=f"{where}/{k}")
            assert np.asarray(r).dtype.kind == np.asarray(v.data).dtype.kind, f"{where}/{k}"
        else:
            assert r == v, f"{where}/{k}"


def test_round_trip_every_kind(tmp_path):
    rng = np.random.default_rng(1)
    data = _sample_stage(rng)
    attrs = {"solver": "generalized-alpha", "h_s": 1e-3, "n": 7, "flags": ["a", "b"],
             "coeffs": [0.5, 0.25], "converged": True}
    p = write_stage(tmp_path / "r.h5", "sweep", data, attrs, case_text="name: x\n",
                    command_line=["pilotsim", "run", "x.yaml"])
    back = read_stage(p, "sweep")
    _assert_equal(data, back)
    for k, v in attrs.items():
        assert back["_attrs"][k] == v
    assert set(k for k in back if k != "_attrs") == set(data)
    # units and dims come back with with_units=True
    wu = read_stage(p, "sweep", with_units=True)
    assert wu["H"].units == "rad/(m/s^2)" and wu["H"].dims == ("", "frequency_hz")
    assert wu["a"].dims == ("time_s", "muscle") and wu["a"].description == "activation"
    assert wu["nested"]["deeper"]["k"].units == "N/m"
    assert wu["mass_kg"].units == "kg" and np.ndim(wu["mass_kg"].data) == 0


def test_hdf5_level_layout(tmp_path):
    """Complex pairs, units attributes and real HDF5 dimension scales, as docs/results.md says."""
    data = _sample_stage(np.random.default_rng(2))
    p = write_stage(tmp_path / "r.h5", "sweep", data)
    with h5py.File(p, "r") as f:
        g = f["sweep"]
        assert "H" not in g and {"H_real", "H_imag"} <= set(g)
        for part in ("real", "imag"):
            ds = g[f"H_{part}"]
            assert ds.attrs["complex_pair"] == "H" and ds.attrs["units"] == "rad/(m/s^2)"
            assert ds.dims[1][0].name == "/sweep/frequency_hz"
        assert g["a"].dims[0][0].name == "/sweep/time_s"
        assert g["a"].dims[1][0].name == "/sweep/muscle"
        assert g["time_s"].is_scale and g["muscle"].is_scale
        assert h5py.check_string_dtype(g["muscle"].dtype).encoding == "utf-8"
        for name, ds in g.items():
            if isinstance(ds, h5py.Dataset) and h5py.check_string_dtype(ds.dtype) is None:
                assert ds.attrs["units"], name
        assert f.attrs["layout_version"] == LAYOUT_VERSION


def test_units_required(tmp_path):
    with pytest.raises(ValueError, match="needs units"):
        write_stage(tmp_path / "r.h5", "x", {"q": np.zeros(3)})
    with pytest.raises(ValueError, match="needs units"):
        write_stage(tmp_path / "r.h5", "x", {"q": Dataset(np.zeros(3), "")})
    with pytest.raises(ValueError, match="dims"):
        write_stage(tmp_path / "r.h5", "x", {"q": Dataset(np.zeros(3), "m", ("t_s",))})
    with pytest.raises(ValueError, match="length"):
        write_stage(tmp_path / "r.h5", "x", {"t_s": Dataset(np.zeros(4), "s"),
                                             "q": Dataset(np.zeros(3), "m", ("t_s",))})
    with pytest.raises(ValueError, match="attribute"):
        write_stage(tmp_path / "r.h5", "x", {}, {"bad": {"a": 1}})
    assert not (tmp_path / "r.h5").exists()
    assert not list(tmp_path.glob("*.tmp"))  # failed writes clean up their temporary file


def test_rewrite_replaces_only_that_group(tmp_path):
    p = tmp_path / "r.h5"
    write_stages(p, {"kinematics": ({"q": Dataset(np.arange(3.0), "rad")}, {"v": 1}),
                     "impedance": ({"K_n_m_rad": Dataset(np.array([1.0, 2.0]), "N*m/rad")}, None)})
    write_stage(p, "kinematics", {"q2": Dataset(np.ones(2), "rad")}, {"v": 2})
    assert list_stages(p) == ["impedance", "kinematics"]
    kin = read_stage(p, "kinematics")
    assert "q" not in kin and kin["_attrs"]["v"] == 2
    np.testing.assert_array_equal(read_stage(p, "impedance")["K_n_m_rad"], [1.0, 2.0])
    prov = read_provenance(p)
    assert set(prov["stages"]) == {"kinematics", "impedance"}


def test_provenance(tmp_path):
    text = "case: demo\npilot: {percentile: 50}\n"
    p = write_stage(tmp_path / "r.h5", "case", {"name": "demo"}, case_text=text,
                    command_line=["pilotsim", "run", "demo.yaml"])
    prov = read_provenance(p)
    assert prov["layout_version"] == LAYOUT_VERSION
    assert prov["case_text"] == text
    assert prov["case_sha256"] == hashlib.sha256(text.encode()).hexdigest()
    assert prov["command_line"] == ["pilotsim", "run", "demo.yaml"]
    for k in ("pilotsim_version", "exudyn_version", "numpy_version", "scipy_version",
              "control_version", "h5py_version", "created_utc", "modified_utc", "git_commit"):
        assert k in prov
    assert prov["numpy_version"] == np.__version__
    assert prov["pilotsim_version"]
    # a later write without case text keeps the stored one
    write_stage(p, "model", {"n": Dataset(3, "1")})
    assert read_provenance(p)["case_text"] == text


def test_hdf5_module_does_not_import_exudyn():
    code = "import sys, pilotsim.io.hdf5; print('exudyn' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_read_errors(tmp_path):
    p = write_stage(tmp_path / "r.h5", "kinematics", {"q": Dataset(np.zeros(2), "rad")})
    with pytest.raises(DataError, match=r"no group '/impedance'.*kinematics"):
        read_stage(p, "impedance")
    with pytest.raises(DataError, match="not found"):
        read_stage(tmp_path / "missing.h5", "kinematics")
    txt = tmp_path / "notes.h5"
    txt.write_text("hello")
    with pytest.raises(DataError, match="not an HDF5 file"):
        read_stage(txt, "kinematics")
    with pytest.raises(DataError, match="not an HDF5 file"):
        write_stage(txt, "kinematics", {})
    assert txt.read_text() == "hello"  # never clobbered
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = 1.0
    with pytest.raises(DataError, match="not a pilotsim result file"):
        list_stages(foreign)


def test_other_layout_version(tmp_path):
    p = write_stage(tmp_path / "r.h5", "kinematics", {"q": Dataset(np.zeros(2), "rad")})
    with h5py.File(p, "r+") as f:
        f.attrs["layout_version"] = LAYOUT_VERSION + 1
    with pytest.raises(DataError, match=rf"layout_version {LAYOUT_VERSION + 1}.*reads "
                                         rf"layout_version {LAYOUT_VERSION}"):
        read_stage(p, "kinematics")
    with pytest.raises(DataError, match="layout_version"):
        write_stage(p, "dynamics", {})


_WRITER = textwrap.dedent("""
    import sys, numpy as np
    from pilotsim.io.hdf5 import Dataset, write_stage
    rng = np.random.default_rng(0)
    data = {f"run{i:02d}": Dataset(rng.random((2000, 25)), "N") for i in range(40)}
    print("writing", flush=True)
    write_stage(sys.argv[1], "sweep", data, overwrite=True)  # another process: another run
""")


def test_interrupted_write_keeps_previous_file(tmp_path):
    p = tmp_path / "r.h5"
    write_stage(p, "sweep", {"old": Dataset(np.arange(10.0), "m")})
    write_stage(p, "impedance", {"K_n_m_rad": Dataset(np.array([3.0]), "N*m/rad")})
    before = p.read_bytes()
    env = dict(os.environ, PILOTSIM_TEST_WRITE_DELAY_S="0.2")
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(p)], env=env, stdout=subprocess.PIPE, text=True)
    try:
        # the writer edits the file in memory (40 datasets, 0.2 s after each: 8 s); kill it
        # well inside write_stage, after a few datasets
        assert proc.stdout.readline().strip() == "writing"
        time.sleep(2.0)
        assert proc.poll() is None, "writer finished before it could be interrupted"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert p.read_bytes() == before
    np.testing.assert_array_equal(read_stage(p, "sweep")["old"], np.arange(10.0))
    assert read_stage(p, "impedance")["K_n_m_rad"][0] == 3.0
    # a stale temporary file does not disturb the next write
    write_stage(p, "sweep", {"new": Dataset(np.ones(3), "m")})
    assert "new" in read_stage(p, "sweep") and "impedance" in list_stages(p)


def test_sweep_sized_write(tmp_path, capsys):
    """15 runs x 10 s at 200 Hz x 25 muscles (+ kinematics): measures time and size."""
    rng = np.random.default_rng(0)
    n_runs, n_t, n_m, n_q = 15, 2001, 25, 10
    t = np.arange(n_t) / 200.0
    data = {
        "time_s": Dataset(t, "s"),
        "muscle": [f"m{i:02d}" for i in range(n_m)],
        "frequency_hz": Dataset(np.linspace(1, 8, n_runs), "Hz"),
        "activation": Dataset(rng.random((n_runs, n_t, n_m)), "1", ("frequency_hz", "time_s", "muscle")),
        "muscle_force_n": Dataset(rng.random((n_runs, n_t, n_m)) * 500, "N",
                                  ("frequency_hz", "time_s", "muscle")),
        "q": Dataset(rng.random((n_runs, n_t, n_q)), "rad", ("frequency_hz", "time_s", "")),
        "seat_acc_m_s2": Dataset(rng.random((n_runs, n_t)), "m/s^2", ("frequency_hz", "time_s")),
    }
    p = tmp_path / "sweep.h5"
    t0 = time.perf_counter()
    write_stage(p, "sweep", data)
    dt = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = read_stage(p, "sweep")
    dt_read = time.perf_counter() - t0
    np.testing.assert_array_equal(back["activation"], data["activation"].data)
    size = p.stat().st_size
    with capsys.disabled():
        print(f"\n[sweep-sized result] write {dt:.2f} s, read {dt_read:.2f} s, "
              f"{size / 1e6:.1f} MB on disk (raw {sum(np.asarray(d.data).nbytes for d in data.values() if isinstance(d, Dataset)) / 1e6:.1f} MB)")
    assert dt < 30


_STAGE_WRITER = textwrap.dedent("""
    import sys, numpy as np
    from pilotsim.io.hdf5 import Dataset, write_stage
    data = {f"d{i}": Dataset(np.full(100, float(i)), "m") for i in range(10)}
    print("ready", flush=True)
    sys.stdin.readline()                       # both writers start together
    write_stage(sys.argv[1], sys.argv[2], data, case_text="name: " + sys.argv[2] + "\\n")
""")


def test_two_writers_of_one_file_keep_both_stages(tmp_path):
    """Two processes write different stages into one file at the same time (each edit takes
    ~1 s: 0.1 s after each of 10 datasets): the file's lock makes the second wait, so both stages
    are there (before the lock, the last writer won and the other stage was lost)."""
    p = tmp_path / "r.h5"
    write_stage(p, "case", {"x": Dataset(np.zeros(1), "1")})
    env = dict(os.environ, PILOTSIM_TEST_WRITE_DELAY_S="0.1")
    procs = [subprocess.Popen([sys.executable, "-c", _STAGE_WRITER, str(p), stage], env=env, text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE) for stage in ("sweep", "impedance")]
    try:
        for pr in procs:
            assert pr.stdout.readline().strip() == "ready"
        t0 = time.monotonic()
        for pr in procs:
            pr.stdin.write("go\n")
            pr.stdin.flush()
        for pr in procs:
            assert pr.wait(timeout=120) == 0
        wall = time.monotonic() - t0
    finally:
        for pr in procs:
            if pr.poll() is None:
                pr.kill()
    assert set(list_stages(p)) == {"case", "sweep", "impedance"}
    np.testing.assert_array_equal(read_stage(p, "sweep")["d9"], np.full(100, 9.0))
    np.testing.assert_array_equal(read_stage(p, "impedance")["d9"], np.full(100, 9.0))
    assert wall > 1.9          # the writes were serialised (2 x 10 x 0.1 s), not interleaved
    assert not list(tmp_path.glob(".r.h5.*"))   # no temporary or lock file left
