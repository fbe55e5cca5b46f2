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
