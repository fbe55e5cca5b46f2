"""HDF5 portability (issue 16 point 9): every file pilotsim writes is readable group by group by
xarray (h5netcdf engine) and by netCDF4-C, every array carries named dims and units, files get
the usual 0666 - umask mode, and the provenance names the package version."""
from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import AUTO_DIM_ATTR, read_provenance, read_stage

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")
netCDF4 = pytest.importorskip("netCDF4")


def _run(*args):
    r = CliRunner().invoke(main, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("nc")
    imp, inv, ms, ident = d / "imp.h5", d / "inv.h5", d / "ms.h5", d / "id.h5"
    _run("impedance", "lever_antagonist", "--out", imp)
    _run("compare", imp, "--ref", "mayo-meso")
    _run("inverse", "collective_left_p50", "--position", "50", "--out", inv)  # kinematics ... animation
    _run("multisine", "lever_antagonist", "--set", "multisine.duration_s=20", "--out", ms)
    _run("identify", ms, "--out", ident)
    return [imp, d / "imp_compare.h5", inv, ms, ident]


def _groups(path):
    out = []
    with h5py.File(path, "r") as f:
        f.visit(lambda n: out.append(n) if isinstance(f[n], h5py.Group) else None)
    return [""] + out


def test_file_mode_is_not_private(files):
    umask = os.umask(0)
    os.umask(umask)
    for p in files:
        assert os.stat(p).st_mode & 0o777 == 0o666 & ~umask, p


def test_every_group_opens_in_xarray_with_dims_and_units(files):
    for p in files:
        for g in _groups(p):
            with xr.open_dataset(p, group=g or None, engine="h5netcdf") as ds:
                ds.load()
                for name, v in {**ds.data_vars, **ds.coords}.items():
                    assert not any(d.startswith("phony_dim") for d in v.dims), (p, g, name, v.dims)
                    if v.dtype.kind in "biuf" and v.ndim and not v.attrs.get(AUTO_DIM_ATTR):
                        assert v.attrs.get("units"), (p, g, name)


def test_every_file_reads_in_netcdf4(files):
    def walk(grp):
        for v in grp.variables.values():
            v.set_auto_mask(False)
            np.asarray(v[...])
        for sub in grp.groups.values():
            walk(sub)

    for p in files:
        with netCDF4.Dataset(p) as ds:
            walk(ds)


def test_named_axes_of_the_headline_arrays(files):
    imp, _, inv, _, _ = files
    with xr.open_dataset(imp, group="impedance", engine="h5netcdf") as ds:
        assert ds["K_n_m_rad"].dims == ("setting", "torque_axis", "motion_axis")
        assert ds["f_hz"].dims == ("setting", "inceptor_axis") and ds["zeta"].attrs["units"] == "1"
    with xr.open_dataset(inv, group="kinematics", engine="h5netcdf") as ds:
        assert ds["q"].dims == ("sample", "coordinate")
        assert list(ds["coordinate"].values[:4]) == ["humerus.x", "humerus.y", "humerus.z", "humerus.ep0"]
    cmp = Path(str(imp).replace(".h5", "_compare.h5"))
    with xr.open_dataset(cmp, group="comparison/metrics", engine="h5netcdf") as ds:
        assert ds["rms_db_error"].dims == ("setting", "reference") and ds["rms_db_error"].attrs["units"] == "dB"
    # the writer's index scales of unnamed axes are not part of what read_stage returns
    assert not any(k.endswith("_dim1") for k in read_stage(inv, "animation"))


def test_provenance_names_the_version(files):
    prov = read_provenance(files[0])
    assert prov["pilotsim_version"] and prov["pilotsim_source"] in ("source checkout", "source tree",
                                                                   "installed package")
    assert prov["git_commit"] or prov["pilotsim_source"] == "installed package"
