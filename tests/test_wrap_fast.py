"""Issue 15 (speed): the fast wrapped-path evaluation (scalar poses shared per evaluation, numba
kernels where installed) gives the values of the original numpy implementation, kept as
``_PathKinematics._wrap_eval_reference`` and ``wrapping.ellipsoid_wrap_reference``."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from helpers_osim import ARM26


def _arm26_system(tmp_path, tendon="rigid"):
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_model
    from pilotsim.model.osim_import import import_osim

    d, _ = import_osim(ARM26, tendon=tendon)
    f = tmp_path / "arm26.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    model = build_model(str(f), side="right", gravity=(0.0, 0.0, -9.80665))
    return model, ExudynSystem(model, inceptor=False, gravity=True)


def _random_states(s, model, rng, k):
    from pilotsim.stages.osim_fidelity import revolute_chain_q
    out = []
    for _ in range(k):
        q = revolute_chain_q(s, model, {"r_shoulder_elev": rng.uniform(-0.6, 1.6), "r_elbow_flex": rng.uniform(0.0, 2.3)})
        q = q + rng.normal(scale=1e-3, size=q.shape)   # off the constraint manifold too (unnormalised EPs)
        out.append((q, rng.normal(size=q.shape)))
    return out


@pytest.mark.skipif(not ARM26.exists(), reason="../shared/reference/opensim is absent")
def test_fast_wrap_eval_equals_reference_on_random_poses(tmp_path):
    model, s = _arm26_system(tmp_path)
    pk, _ = s._geo_arrays()
    assert len(pk.wrapped) == 5
    rng = np.random.default_rng(15)
    n_wrapped = 0
    for q, qd in _random_states(s, model, rng, 25):
        poses = {}
        for i in pk.wrapped:
            l0, ld0, b0 = pk._wrap_eval_reference(i, q, qd)
            for l1, ld1, b1 in (pk._wrap_eval(i, q, qd, poses), pk._wrap_eval_python(i, q, qd, {})):
                assert abs(l1 - l0) < 1e-12 and abs(ld1 - ld0) < 1e-12 * max(1.0, abs(ld0))
                np.testing.assert_allclose(b1, b0, rtol=0, atol=1e-12)
            n_wrapped += l0 > 0
    assert n_wrapped > 0


@pytest.mark.skipif(not ARM26.exists(), reason="../shared/reference/opensim is absent")
def test_path_object_force_equals_reference_force(tmp_path):
    """The path object's user function (what the drop evaluates at every Newton iteration) equals
    the generalised force -sum F_m b_m built from the reference wrapped-path implementation."""
    model, s = _arm26_system(tmp_path, tendon="compliant")
    s.set_activations(np.full(len(model.muscles), 0.3))
    s.set_reflex(0.0, 0.0)
    force_uf, _, pk = s._path_uf
    rng = np.random.default_rng(7)
    from pilotsim.model import wrapping
    for q, qd in _random_states(s, model, rng, 8):
        cols = np.concatenate([s.ltg[b] for b in s._path_bodies])
        ql, qdl = q[cols], 0.05 * qd[cols]
        f_fast = np.array(force_uf(s.mbs, 0.0, 0, ql, qdl))
        l1, ld1, _ = pk.fast_state(ql, qdl)
        # the implementation before issue 15's speed pass: vectorised numpy straight paths and the
        # reference wrapped-path evaluation
        have = wrapping.HAVE_NUMBA
        wrapping.HAVE_NUMBA = False
        pk._wrap_eval = lambda i, q_, qd_=None, poses=None: pk._wrap_eval_reference(i, q_, qd_)
        try:
            f_ref = np.array(force_uf(s.mbs, 0.0, 0, ql, qdl))
            l0, ld0, _ = pk.fast_state(ql, qdl)
        finally:
            del pk._wrap_eval
            wrapping.HAVE_NUMBA = have
        np.testing.assert_allclose(l1, l0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ld1, ld0, rtol=0, atol=1e-12)
        assert np.abs(f_ref).max() > 1.0
        np.testing.assert_allclose(f_fast, f_ref, rtol=0, atol=1e-10 * np.abs(f_ref).max())


@pytest.mark.parametrize("quadrant", ["all", "+z", "-y"])
def test_ellipsoid_kernel_equals_reference(quadrant):
    from pilotsim.model import wrapping as w
    rng = np.random.default_rng(3)
    radii = np.array([0.035, 0.02, 0.025])
    n_wrapped = 0
    for _ in range(60):
        P = rng.uniform(-0.08, 0.08, 3)
        S = -P + rng.uniform(-0.03, 0.03, 3)
        w._LAST.clear()
        w._LAST_REF.clear()
        with np.errstate(all="ignore"):   # a diverging restart of the reference overflows (harmless)
            a = w.ellipsoid_wrap_reference(P, S, radii, quadrant)
        w._LAST.clear()
        w._LAST_REF.clear()
        b = w.ellipsoid_wrap(P, S, radii, quadrant)
        assert (a is None) == (b is None)
        if a is None:
            continue
        n_wrapped += 1
        assert abs(a.length - b.length) < 1e-12 and abs(a.arc - b.arc) < 1e-12
        np.testing.assert_allclose(b.T1, a.T1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.T2, a.T2, rtol=0, atol=1e-12)
        # warm start (the drop's case: P and S moved a little since the last call of this surface)
        with np.errstate(all="ignore"):
            a2 = w.ellipsoid_wrap_reference(P + 1e-5, S, radii, quadrant)
        w._LAST.clear()
        w._LAST_REF.clear()
        w.ellipsoid_wrap(P, S, radii, quadrant)
        b2 = w.ellipsoid_wrap(P + 1e-5, S, radii, quadrant)
        assert (a2 is None) == (b2 is None)
        if a2 is not None:
            assert abs(a2.length - b2.length) < 1e-12
    assert n_wrapped >= 10


def test_ellipsoid_kernel_without_numba_equals_compiled():
    """The plain-Python form of the kernel (used when numba is not installed) gives the compiled
    kernel's values."""
    from pilotsim.model import wrapping as w
    if not w.HAVE_NUMBA:
        pytest.skip("numba not installed: only the plain-Python kernel exists")
    rng = np.random.default_rng(11)
    r = (0.035, 0.02, 0.025)
    n_ok = 0
    for _ in range(40):
        P = tuple(rng.uniform(-0.08, 0.08, 3).tolist())
        S = tuple((-np.array(P) + rng.uniform(-0.03, 0.03, 3)).tolist())
        for code in (0, 3, 5):
            a = w._ellipsoid_core(P, S, r, code, False, 0.0, 0.0, 1e-13, 40)
            b = w._ellipsoid_core.py_func(P, S, r, code, False, 0.0, 0.0, 1e-13, 40)
            assert a[0] == b[0]
            if a[0] == 1:
                n_ok += 1
                np.testing.assert_allclose(np.r_[a[1:4], a[4], a[5], a[6]], np.r_[b[1:4], b[4], b[5], b[6]],
                                           rtol=0, atol=1e-12)
    assert n_ok >= 10


def test_scalar_rigid_thelen_force_equals_numpy_law():
    from pilotsim.model.muscle_law import LawSet, Thelen2003, _thelen_rigid
    rng = np.random.default_rng(5)
    laws = [Thelen2003(0.134, 0.143, 0.209, 10.0), Thelen2003(0.1157, 0.2723, 0.0, 10.0)]
    ls = LawSet(laws)
    for _ in range(200):
        l = np.array([lw.L0 for lw in laws]) * rng.uniform(0.7, 1.3, 2)
        ld, a = rng.normal(scale=0.5, size=2), rng.uniform(0, 1, 2)
        f = ls.evaluate(l, ld, a, derivatives=False)
        for i, lw in enumerate(laws):
            assert abs(f[i] - float(_thelen_rigid(lw, l[i], ld[i], a[i])[0])) < 1e-14


@pytest.mark.parametrize("quadrant", ["all", "+x", "-x", "+y", "-y"])
def test_cylinder_kernel_equals_reference(quadrant):
    from pilotsim.model import wrapping as w
    rng = np.random.default_rng(23)
    R = 0.02
    n_wrapped = 0
    for _ in range(300):
        P = rng.uniform(-0.07, 0.07, 3)
        S = rng.uniform(-0.07, 0.07, 3)
        for length in (None, 0.03):
            a = w.cylinder_wrap_reference(P, S, R, quadrant, length)
            b = w.cylinder_wrap(P, S, R, quadrant, length)
            assert (a is None) == (b is None)
            if a is not None:
                n_wrapped += 1
                assert abs(a.length - b.length) < 1e-13 and abs(a.arc - b.arc) < 1e-13
                np.testing.assert_allclose(b.T1, a.T1, rtol=0, atol=1e-13)
                np.testing.assert_allclose(b.T2, a.T2, rtol=0, atol=1e-13)
    assert n_wrapped > 50


def test_compliant_force_kernel_equals_scalar_law():
    from pilotsim.model.muscle_law import (LawSet, Thelen2003, _compliant_force_kernel, _compliant_params,
                                           _compliant_scalar)
    rng = np.random.default_rng(9)
    laws = [Thelen2003(0.134, 0.143, 0.209, 10.0, "compliant"), Thelen2003(0.0858, 0.0535, 0.0, 10.0, "compliant")]
    ls = LawSet(laws)
    n_taut = 0
    for _ in range(300):
        l = np.array([lw.L0 for lw in laws]) * rng.uniform(0.8, 1.25, 2)
        ld = rng.normal(scale=0.3, size=2) * (rng.uniform(size=2) > 0.2)   # some exactly 0
        a = rng.uniform(0, 1, 2)
        f = ls.evaluate(l, ld, a, derivatives=False)
        for i, lw in enumerate(laws):
            ref = _compliant_scalar(lw, float(l[i]), float(ld[i]), float(a[i]), derivatives=False)[0]
            assert abs(f[i] - ref) < 1e-12
            k = _compliant_force_kernel
            py = getattr(k, "py_func", k)(_compliant_params(lw), float(l[i]), float(ld[i]), float(a[i]))
            assert abs(py - ref) < 1e-12
            n_taut += ref > 0
    assert n_taut > 100


@pytest.mark.skipif(not ARM26.exists(), reason="../shared/reference/opensim is absent")
def test_multi_surface_path_equals_reference(tmp_path):
    """TRIlong over its three surfaces at shoulder 1.5 rad (where it wraps TRIlongglen and then
    TRIlonghh: the re-wrap passes, docs/osim_import.md) and at other poses of the fidelity grid."""
    from pilotsim.stages.osim_fidelity import revolute_chain_q
    model, s = _arm26_system(tmp_path)
    pk, _ = s._geo_arrays()
    i = [m.name for m in model.muscles].index("TRIlong")
    assert len(pk.wraps[i]) == 3
    for sh in (0.0, 1.0, 1.5):
        for el in (0.05, 1.0, 2.0):
            q = revolute_chain_q(s, model, {"r_shoulder_elev": sh, "r_elbow_flex": el})
            qd = np.linspace(-1.0, 1.0, q.size)
            l0, ld0, b0 = pk._wrap_eval_reference(i, q, qd)
            for l1, ld1, b1 in (pk._wrap_eval(i, q, qd), pk._wrap_eval_python(i, q, qd, {})):
                assert abs(l1 - l0) < 1e-12 and abs(ld1 - ld0) < 1e-12
                np.testing.assert_allclose(b1, b0, rtol=0, atol=1e-12)
