"""CLI: --version, models, check (good and bad cases: one-line errors, exit code 2, no traceback)."""
import pytest
from click.testing import CliRunner

from pilotsim import __version__
from pilotsim.cli import main


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_version():
    r = run("--version")
    assert r.exit_code == 0 and __version__ in r.output


def test_models_lists_shipped_files():
    r = run("models")
    assert r.exit_code == 0
    for name in ("upper_limb_pennestri2007", "lever_antagonist", "collective_left_p50"):
        assert name in r.output


@pytest.mark.parametrize("case, dof", [("collective_left_p50", 2), ("lever_antagonist", 1),
                                       ("cyclic_right_neutral", 3), ("collective_left_p50_6body", 8),
                                       ("cyclic_right_neutral_6body", 9)])
def test_check_prints_model_summary(case, dof):
    r = run("check", case)
    assert r.exit_code == 0, r.output
    assert f"DOF      : {dof} " in r.output
    assert "muscles" in r.output and "inceptor" in r.output


@pytest.mark.parametrize("override, expected", [
    ("inceptr.kind=collective", "unknown key 'inceptr'; did you mean 'inceptor'?"),
    ("inceptor.length_cm=35", "unknown key 'inceptor.length_cm'; did you mean 'length_m'?"),
    ("inceptor.position_pct=150", "inceptor.position_pct: Input should be less than or equal to 100"),
    ("side=middle", "side:"),
])
def test_check_bad_input_one_line_exit_2(override, expected):
    r = run("check", "cases/collective_left_p50.yaml", "--set", override)
    assert r.exit_code == 2
    lines = [ln for ln in r.output.strip().splitlines() if ln]
    assert len(lines) == 1, r.output
    assert lines[0].startswith("Error: ") and "collective_left_p50.yaml" in lines[0]
    assert expected in lines[0]
    assert "Traceback" not in r.output


def test_check_tests_grip_reachability():
    ok = run("check", "collective_left_p50")
    assert ok.exit_code == 0 and "reach    : grip reachable at 10%, 50%, 90%" in ok.output
    # the heavy lever (0.800 m) on the light lever's pivot puts the grip out of reach
    r = run("check", "collective_left_p50", "--set", "inceptor.preset=heavy")
    assert r.exit_code == 2, r.output
    # the notices of which files the bare names resolved to, then one error line
    lines = [ln for ln in r.output.strip().splitlines() if ln and not ln.startswith("using ")]
    assert len(lines) == 1 and "Traceback" not in r.output
    assert lines[0].startswith("Error: ") and "collective_left_p50.yaml: inceptor: the grip is not reachable" in lines[0]
    assert "lever 0.800 m" in lines[0]
    assert run("check", "collective_left_p50_heavy").exit_code == 0


def test_check_missing_file():
    r = run("check", "no_such_case.yaml")
    assert r.exit_code == 2
    assert r.output.strip().startswith("Error: no_such_case.yaml: case file not found")


def test_generic_inverse_refuses_the_torso_model_with_a_pointer():
    r = run("inverse", "collective_left_p50_torso", "--position", "50")
    assert r.exit_code == 2
    assert "bodies outside the motor-joint chain" in r.output and "pilotsim fullpilot" in r.output


def test_fullpilot_cli(tmp_path):
    out = tmp_path / "fp.h5"
    r = run("fullpilot", "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "carried by the torso" in r.output and "134" in r.output
    from pilotsim.io.hdf5 import read_stage

    d = read_stage(out, "fullpilot")
    f = d["f_hz"]
    # the carried shoulder lowers the lever-mode frequency against the clamped arm at the same pose
    assert f[2] < f[1]


def test_fullpilot_six_body_needs_two_arms():
    r = run("fullpilot", "--six-body")
    assert r.exit_code == 2 and "--six-body needs --two-arms" in r.output
