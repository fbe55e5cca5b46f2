"""Import UX (issue 15): side detected or given, --grip, a reference subject derived from the
limb's mass (de Leva 1996 Table 4 male mass fractions) and its upper-arm length; bad --grip ->
one line, exit 2, nothing written. Needs ../shared/reference/opensim/arm26.osim (skips without)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.errors import ModelError
from pilotsim.model.osim_import import OsimModel, import_osim

ARM26 = Path(__file__).resolve().parents[2] / "shared" / "reference" / "opensim" / "arm26.osim"
if not ARM26.exists():
    pytest.skip("../shared/reference/opensim is absent", allow_module_level=True)


def test_side_grip_and_reference_subject():
    d, rep = import_osim(ARM26, grip="r_ulna_radius_hand:0,-0.24,0")
    txt = "\n".join(rep.lines())
    assert d["side"] == "right" and "side: right (detected from the body names" in txt
    assert import_osim(ARM26, side="left")[0]["side"] == "left"
    # reference subject: limb mass / (upper arm + forearm + hand mass fractions, de Leva 1996 male)
    om = OsimModel(ARM26)
    mass = om.bodies["r_humerus"]["mass"] + om.bodies["r_ulna_radius_hand"]["mass"]
    assert d["reference_subject"]["body_mass_kg"] == pytest.approx(mass / (0.0271 + 0.0162 + 0.0061), abs=0.01)
    # stature: 1.741 m * humerus length (shoulder -> elbow joint centre) / 0.2817 m
    poses = om.forward_kinematics(om.coordinates())
    sh = next(j for j in om.joints if j.child.body == "r_humerus")
    el = next(j for j in om.joints if j.parent.body == "r_humerus")
    lh = np.linalg.norm(om.frame_pose(poses, el.child).p - om.frame_pose(poses, sh.child).p)
    assert d["reference_subject"]["stature_m"] == pytest.approx(1.741 * lh / 0.2817, abs=1e-4)
    # grip: the point of the forearm body, in the model frame (origin at the shoulder joint centre)
    A = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    want = A @ (poses["r_ulna_radius_hand"].apply([0, -0.24, 0]) - om.frame_pose(poses, sh.child).p)
    np.testing.assert_allclose(d["grip"]["point_m"], want, atol=1e-6)
    assert d["grip"]["body"] == "r_ulna_radius_hand"


@pytest.mark.parametrize("grip, msg", [("hand:0,0,0", "BODY one of"), ("r_humerus:nomarker", "neither x,y,z nor a marker"),
                                       ("r_humerus", "expected BODY:x,y,z")])
def test_bad_grip_is_one_line(grip, msg, tmp_path):
    with pytest.raises(ModelError, match=msg):
        import_osim(ARM26, grip=grip)
    from pilotsim.cli import main
    out = tmp_path / "m.yaml"
    r = CliRunner().invoke(main, ["import-osim", str(ARM26), "--out", str(out), "--grip", grip])
    assert r.exit_code == 2 and not out.exists()
    assert len([line for line in r.output.splitlines() if line.strip()]) == 1 and "--grip" in r.output


def test_wrap_surface_the_backend_cannot_do_is_one_line(tmp_path):
    import yaml

    from pilotsim.model.assembly import build_model
    d, _ = import_osim(ARM26)
    d["muscles"][0]["wrap"][1]["kind"] = "torus"
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    with pytest.raises(ModelError) as e:
        build_model(str(f), side="right")
    msg = str(e.value)
    assert "\n" not in msg and str(f) in msg and "muscles[0].wrap[1].kind" in msg and "ellipsoid" in msg


def _edit_arm26(tmp_path, old, new, name):
    text = ARM26.read_text()
    assert old in text
    f = tmp_path / name
    f.write_text(text.replace(old, new, 1))   # the first occurrence: TRIlong's
    return f


@pytest.mark.parametrize("old, new, expected", [
    ("<socket_parent_frame>/bodyset/r_humerus</socket_parent_frame>",
     "<socket_parent_frame>/bodyset/femur</socket_parent_frame>", "muscle TRIlong: path point TRIlong-P2: socket_parent_frame '/bodyset/femur'"),
    ("<optimal_fiber_length>0.13400000000000001</optimal_fiber_length>",
     "<optimal_fiber_length>-0.134</optimal_fiber_length>", "muscle TRIlong: optimal_fiber_length"),
    ("<pennation_angle_at_optimal>0.20943951</pennation_angle_at_optimal>",
     "<pennation_angle_at_optimal>1.6</pennation_angle_at_optimal>", "muscle TRIlong: pennation_angle_at_optimal"),
    ("<FmaxTendonStrain>0.033000000000000002</FmaxTendonStrain>",
     "<FmaxTendonStrain>0</FmaxTendonStrain>", "muscle TRIlong: FmaxTendonStrain"),
    ("<max_isometric_force>798.51999999999998</max_isometric_force>",
     "<max_isometric_force>-1</max_isometric_force>", "muscle TRIlong: max_isometric_force"),
])
def test_bad_path_point_or_law_parameter_in_the_osim_is_one_line(tmp_path, old, new, expected):
    """A path point on an unknown body and muscle law parameters out of range (issue 15): one line
    naming the file, the muscle and the OpenSim element, exit 2, no model file written (before, a
    negative optimal_fiber_length or a zero FmaxTendonStrain was written into a model file that
    could not be loaded, and an unknown body was reported without the muscle)."""
    from pilotsim.cli import main
    f = _edit_arm26(tmp_path, old, new, "bad.osim")
    out = tmp_path / "m.yaml"
    r = CliRunner().invoke(main, ["import-osim", str(f), "--out", str(out)])
    assert r.exit_code == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "bad.osim" in lines[0] and expected in lines[0], r.output
    assert "Traceback" not in r.output and not out.exists()


def test_wrap_object_the_backend_cannot_do_in_the_osim_is_reported_and_ignored(tmp_path):
    """A WrapTorus in the .osim is not an error of the file: the import reports it as ignored for
    each muscle that uses it (its path is shorter than OpenSim's where it would wrap) and writes
    the rest; the model file itself refuses an unknown surface kind (test above)."""
    text = ARM26.read_text()
    i = text.index('<WrapCylinder name="TRIlongglen">')
    j = text.index("</WrapCylinder>", i) + len("</WrapCylinder>")
    block = text[i:j].replace("WrapCylinder", "WrapTorus")
    f = tmp_path / "torus.osim"
    f.write_text(text[:i] + block + text[j:])
    d, rep = import_osim(f)
    txt = "\n".join(rep.lines())
    assert "TRIlongglen (WrapTorus: not supported by the backend)" in txt and "muscle TRIlong" in txt
    tri = next(m for m in d["muscles"] if m["name"] == "TRIlong")
    assert [w["name"] for w in tri["wrap"]] == ["TRI", "TRIlonghh"]
