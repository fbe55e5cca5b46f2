"""OpenSim importer (pilotsim.model.osim_import) on arm26 and the Seth 2019 thoracoscapular model.

Needs ../shared/reference/opensim (skips cleanly without it). Expected numbers are read from the
.osim files themselves or from the extracted tables next to them, never typed in here.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from pilotsim.errors import ModelError
from pilotsim.model.osim_import import A, OsimModel, import_osim

REF = Path(__file__).resolve().parents[2] / "shared" / "reference"
if not (REF / "opensim" / "arm26.osim").exists():
    pytest.skip("../shared/reference/opensim is absent", allow_module_level=True)
ARM26 = REF / "opensim" / "arm26.osim"
SETH = REF / "opensim" / "ThoracoscapularShoulderModel.osim"


def _table(name):
    with open(REF / "tables" / name) as f:
        return list(csv.DictReader(f))


def test_axis_map_is_a_proper_rotation():
    assert np.allclose(A @ A.T, np.eye(3)) and np.isclose(np.linalg.det(A), 1.0)
    # OpenSim up (y) -> pilotsim up (z); OpenSim right (z) -> pilotsim -left (-y)
    assert np.allclose(A @ [0, 1, 0], [0, 0, 1]) and np.allclose(A @ [0, 0, 1], [0, -1, 0])


def test_arm26_bodies_muscles_and_parameters():
    model, rep = import_osim(ARM26, straight_lines=True)
    bodies = {b["name"]: b for b in model["bodies"]}
    tab = {r["body"]: r for r in _table("arm26_bodies.csv")}
    assert set(bodies) == {"r_humerus", "r_ulna_radius_hand"}  # 'base' (welded to ground) is pilotsim's base
    for name, b in bodies.items():
        assert b["mass_kg"] == pytest.approx(float(tab[name]["mass_kg"]), rel=1e-9)
        # principal moments are invariant under the rotation to model axes
        assert sorted(b["inertia_kg_m2"][:3]) == pytest.approx(
            sorted(float(tab[name][k]) for k in ("Ixx", "Iyy", "Izz")), rel=1e-6)
    mus = {m["name"]: m for m in model["muscles"]}
    mt = {r["muscle"]: r for r in _table("arm26_muscles.csv")}
    assert len(mus) == 6 and set(mus) == set(mt)
    for n, m in mus.items():
        assert m["F0_N"] == pytest.approx(float(mt[n]["max_isometric_force_N"]))
        L0 = float(mt[n]["optimal_fiber_length_m"]) * np.cos(float(mt[n]["pennation_at_optimal_rad"])) \
            + float(mt[n]["tendon_slack_length_m"])
        # straight lines: L0 scaled by line/path length at the pose (issue 15), x = l/L0 kept
        om = OsimModel(ARM26)
        mu = om.muscle(n)
        q = om.coordinates()
        ratio = om.path_length(mu, q, straight=True) / om.path_length(mu, q)
        # Thelen2003Muscle -> thelen2003 (issue 15): its fibre and tendon lengths, both scaled
        h = m["hill"]
        assert m["law"] == "thelen2003" and h["tendon"] == "compliant"
        assert h["pennation_deg"] == pytest.approx(np.degrees(float(mt[n]["pennation_at_optimal_rad"])), abs=1e-6)
        assert h["Lopt_m"] * np.cos(np.radians(h["pennation_deg"])) + h["Lts_m"] == pytest.approx(L0 * ratio, abs=2e-6)
        assert h["Lopt_m"] == pytest.approx(float(mt[n]["optimal_fiber_length_m"]) * ratio, abs=1e-6)
        assert "via" not in m
    # the old mapping on request: Pennestri on the whole musculotendon length
    old, rep_old = import_osim(ARM26, straight_lines=True, law="pennestri2007")
    for m in old["muscles"]:
        n = m["name"]
        L0 = float(mt[n]["optimal_fiber_length_m"]) * np.cos(float(mt[n]["pennation_at_optimal_rad"])) \
            + float(mt[n]["tendon_slack_length_m"])
        ratio = OsimModel(ARM26).path_length(OsimModel(ARM26).muscle(n), q, straight=True) / \
            OsimModel(ARM26).path_length(OsimModel(ARM26).muscle(n), q)
        assert "law" not in m and m["L0_m"] == pytest.approx(L0 * ratio, abs=1e-6)
    assert any("Pennestri 2007 law on the whole musculotendon" in x for x in rep_old.approximated)
    assert [j["type"] for j in model["joints"]] == ["revolute", "revolute"]
    assert any("BIClong: 7 via point(s) dropped" in x for x in rep.approximated)
    # with via points kept, the path points are all there (schema-valid, backend refuses them)
    model2, _ = import_osim(ARM26, straight_lines=False)
    npts = {r["muscle"]: int(r["n_path_points"]) for r in mt.values()}
    for m in model2["muscles"]:
        assert 2 + len(m.get("via", [])) == npts[m["name"]]


def test_arm26_geometry_elbow_axis_and_points():
    """Path point coordinates go through frames + axis map: check one against the table by hand."""
    osim = OsimModel(ARM26)
    q = osim.coordinates()
    poses = osim.forward_kinematics(q)
    model, _ = import_osim(ARM26, straight_lines=True)
    origin = poses["base"].apply([-0.017545, -0.007, 0.17])  # r_shoulder location in base (file)
    row = next(r for r in _table("arm26_pathpoints.csv") if r["point"] == "BRA-P1")
    p_h = np.array([float(row[k]) for k in ("x_m", "y_m", "z_m")])
    expect = A @ (poses["r_humerus"].apply(p_h) - origin)
    bra = next(m for m in model["muscles"] if m["name"] == "BRA")
    assert np.allclose(bra["origin"]["point_m"], expect, atol=1e-6)
    elbow = next(j for j in model["joints"] if j["name"] == "r_elbow")
    assert abs(np.dot(elbow["axis"], A @ np.array([0.0494, 0.0366, 0.9981]))) > 0.9999


def test_thoracoscapular_model_import():
    osim = OsimModel(SETH)
    tab = {r["body"]: r for r in _table("seth2019_thoracoscapular_bodies.csv")}
    model, rep = import_osim(SETH, straight_lines=True, base="thorax")
    bodies = {b["name"]: b for b in model["bodies"]}
    assert set(bodies) == set(tab) - {"thorax"}
    for n, b in bodies.items():
        assert b["mass_kg"] == pytest.approx(float(tab[n]["mass_kg"]), rel=1e-7)
    mt = _table("seth2019_thoracoscapular_muscles.csv")
    assert len(model["muscles"]) == len(mt) == len(osim.muscles)
    assert {m["name"]: m["F0_N"] for m in model["muscles"]} == pytest.approx(
        {r["muscle"]: float(r["max_isometric_force_N"]) for r in mt})
    types = {j["name"]: j["type"] for j in model["joints"]}
    assert types == {"sternoclavicular": "universal", "scapulothoracic": "bushing", "GlenoHumeral": "spherical",
                     "elbow": "weld", "radioulnar": "weld", "rc": "weld", "AC": "spherical"}
    # elbow_flexion and pro_sup are locked in this model: held at their default values (issue 15)
    for c in ("elbow_flexion", "pro_sup"):
        assert osim.coord_locked[c]
        assert any(f"coordinate {c} is locked in the source" in x for x in rep.mapped)
    # own forward kinematics incl. the scapulothoracic ellipsoid: the model's acromioclavicular
    # point constraint closes at the default pose
    assert any("PointConstraint clavicle-scapula" in x and "gap at the pose 0.00 mm" in x for x in rep.mapped)
    assert any("moving path point" in x for x in rep.approximated)
    assert any("radius: inertia of the source is not positive definite" in x for x in rep.approximated)


def test_scapulothoracic_closure_over_a_range_of_coordinates_is_not_assumed():
    """Moving the scapula coordinates away from the defaults opens the AC loop (the source needs its
    constraint solver); the importer's FK must reflect that rather than hide it."""
    osim = OsimModel(SETH)
    c = osim.constraints[0]
    for dq in (0.0, 0.1):
        q = osim.coordinates({"scapula_elevation": osim.coord_default["scapula_elevation"] + dq})
        P = osim.forward_kinematics(q)
        gap = np.linalg.norm(P[c["body1"]].apply(c["p1"]) - P[c["body2"]].apply(c["p2"]))
        assert (gap < 1e-9) if dq == 0.0 else (gap > 1e-3)


def test_cli_import_and_errors(tmp_path):
    from pilotsim.cli import main
    r = CliRunner().invoke(main, ["import-osim", str(ARM26), "--out", str(tmp_path / "a.yaml"), "--straight-lines"])
    assert r.exit_code == 0, r.output
    data = yaml.safe_load((tmp_path / "a.yaml").read_text())
    assert len(data["muscles"]) == 6
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_model
    s = ExudynSystem(build_model(str(tmp_path / "a.yaml"), side="right"), inceptor=False)
    assert s.dof()["degreeOfFreedom"] == 2  # shoulder elevation + elbow flexion

    bad = tmp_path / "bad.osim"
    bad.write_text("<not xml")
    for args in ([str(bad)], [str(tmp_path / "missing.osim")]):
        r = CliRunner().invoke(main, ["import-osim", *args, "--out", str(tmp_path / "x.yaml")])
        assert r.exit_code == 2
        lines = [x for x in r.output.splitlines() if x.strip()]
        assert len(lines) == 1 and lines[0].startswith("Error: ")
    with pytest.raises(ModelError, match="unknown coordinate"):
        import_osim(ARM26, coords={"nope": 1.0})
