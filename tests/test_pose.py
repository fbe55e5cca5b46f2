"""``pilotsim pose`` / ``pilotsim.api.pose`` (issue 15): the limb at given joint angles, the
other angles at their reference values; moment arms at the pose = -dl/dtheta of the posed
lengths; bad --set-coord -> one line, exit 2, nothing written."""
from __future__ import annotations

import math

import numpy as np
from click.testing import CliRunner

from pilotsim import api
from pilotsim.cli import main


def test_pose_sets_angles_and_its_moment_arms_are_minus_dl_dtheta():
    r = api.pose("collective_left_p50", {"elbow_flexion": 60.0, "shoulder_flexion": 30.0})
    i_el, i_sh = r.angle_names.index("elbow_flexion"), r.angle_names.index("shoulder_flexion")
    assert abs(r.theta[i_el] - math.radians(60.0)) < 1e-9 and abs(r.theta[i_sh] - math.radians(30.0)) < 1e-9
    others = [k for k in range(len(r.angle_names)) if k not in (i_el, i_sh)]
    np.testing.assert_allclose(r.theta[others], r.theta_reference[others], atol=1e-9)
    assert np.abs(r.lengths - r.lengths_reference).max() > 5e-3          # the muscles moved
    h = 0.05
    lp = api.pose("collective_left_p50", {"elbow_flexion": 60.0 + h, "shoulder_flexion": 30.0}).lengths
    lm = api.pose("collective_left_p50", {"elbow_flexion": 60.0 - h, "shoulder_flexion": 30.0}).lengths
    np.testing.assert_allclose(r.moment_arms[:, i_el], -(lp - lm) / (2 * math.radians(h)), atol=2e-6)
    assert np.abs(r.moment_arms[:, i_el]).max() > 0.02


def test_pose_bad_coordinate_is_one_line(tmp_path):
    out = tmp_path / "p.h5"
    for arg, msg in (("elbow=60", "unknown angle"), ("elbow_flexion=abc", "expected NAME=DEG"),
                     ("elbow_flexion=400", "outside the angle's range")):
        res = CliRunner().invoke(main, ["pose", "collective_left_p50", "--set-coord", arg, "--out", str(out)])
        lines = [x for x in res.output.splitlines() if x.strip() and not x.startswith("using ")]
        assert res.exit_code == 2 and len(lines) == 1 and msg in lines[0] and "--set-coord" in lines[0], res.output
        assert not out.exists()


def test_pose_result_is_rerun_bit_for_bit(tmp_path):
    """`pilotsim pose --out` then `pilotsim rerun`: the pose stage is reproduced from the file."""
    out = tmp_path / "pose.h5"
    res = CliRunner().invoke(main, ["pose", "collective_left_p50", "--set-coord", "elbow_flexion=90",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    r = CliRunner().invoke(main, ["rerun", str(out)])
    assert r.exit_code == 0, r.output
