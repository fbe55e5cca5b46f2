"""Input limits and strictness (issue 19.1): encoding, size, depth, aliases, duplicate keys,
NaN/inf, physical ranges, names, cross-field checks. Every error is one line naming the file and key."""
from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml

from pilotsim.case.load import load_case
from pilotsim.errors import CaseError, ModelError
from pilotsim.model.assembly import build_from_case, load_model_file
from pilotsim.schema import MAX_DEPTH, MAX_FILE_BYTES, read_raw

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "cases" / "collective_left_p50.yaml"


def _base() -> dict:
    return yaml.safe_load(DEFAULT.read_text())


def _case_error(path, overrides=(), exc=CaseError) -> str:
    with pytest.raises(exc) as ei:
        load_case(path, overrides)
    msg = str(ei.value)
    assert "\n" not in msg and len(msg) < 600, f"not one short line: {msg!r}"
    assert str(path) in msg or "--set" in msg, msg
    return msg


def _write_case(tmp_path, **changes):
    data = _base()
    for key, value in changes.items():
        node = data
        parts = key.split("__")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    p = tmp_path / "case.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


# --- file level -----------------------------------------------------------------------------
def test_non_utf8_file_is_one_line(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_bytes(DEFAULT.read_bytes() + b"\nname: \xff\xfe\n")
    assert "not UTF-8" in _case_error(p)


def test_binary_file_with_nul_bytes(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_bytes(b"name: x\x00\x00\x01")
    assert "NUL" in _case_error(p)


def test_file_larger_than_the_limit(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_bytes(DEFAULT.read_bytes() + b"\n#" + b"x" * MAX_FILE_BYTES)
    t0 = time.perf_counter()
    msg = _case_error(p)
    assert "bytes" in msg and str(MAX_FILE_BYTES) in msg
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("depth", [MAX_DEPTH + 5, 5000, 20000])
def test_deep_flow_nesting(tmp_path, depth):
    p = tmp_path / "case.yaml"
    p.write_text("name: x\ndescription: " + "[" * depth + "]" * depth + "\n")
    assert "nested deeper" in _case_error(p)


def test_deep_block_nesting(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text("".join(" " * i + "k:\n" for i in range(MAX_DEPTH + 10)))
    assert "nested deeper" in _case_error(p)


def test_alias_bomb_is_rejected_fast_without_expanding(tmp_path):
    lines = ["a0: &a0 [" + ",".join(["lol"] * 9) + "]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    lines.append("name: *a8")
    p = tmp_path / "case.yaml"
    p.write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    msg = _case_error(p)
    assert "alias" in msg
    assert time.perf_counter() - t0 < 2.0


def test_merge_key_is_rejected(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text(DEFAULT.read_text() + "\nxx: &p {backrest: false}\nseat:\n  <<: *p\n")
    assert "alias" in _case_error(p)


def test_duplicate_key_rejected_with_lines(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text(DEFAULT.read_text() + "\nname: second_name\n")
    msg = _case_error(p)
    assert "duplicate key 'name'" in msg and "first at line" in msg


def test_duplicate_nested_key(tmp_path):
    p = tmp_path / "case.yaml"
    p.write_text("name: a\nmodel: m\nshoulder_position_m: [0, 0, 0]\nreflex:\n  kp: 1\n  kp: 2\n")
    assert "duplicate key 'kp'" in _case_error(p)


def test_model_file_limits_use_model_error(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("name: m\nname: n\n")
    with pytest.raises(ModelError, match="duplicate key"):
        load_model_file(p)


def test_folder_and_unreadable_file(tmp_path):
    d = tmp_path / "case.yaml"
    d.mkdir()
    with pytest.raises(CaseError, match="folder"):
        read_raw(d)


def test_set_value_with_alias_or_depth_names_the_override():
    with pytest.raises(CaseError, match=r"--set description: .*alias"):
        load_case(DEFAULT, ["description=[&a x, *a]"])
    with pytest.raises(CaseError, match=r"--set description: nested deeper"):
        load_case(DEFAULT, ["description=" + "[" * 200 + "]" * 200])
    with pytest.raises(CaseError, match="non-empty key parts"):
        load_case(DEFAULT, ["reflex..kp=1"])


# --- values ---------------------------------------------------------------------------------
@pytest.mark.parametrize("override, key", [
    ("inceptor.position_pct=.nan", "inceptor.position_pct"),
    ("inceptor.damping_n_m_s_rad=.inf", "inceptor.damping_n_m_s_rad"),
    ("shoulder_position_m=[0, .nan, 0]", "shoulder_position_m[1]"),
    ("reflex.kp=-.inf", "reflex.kp"),
    ("sweep.duration_s=.inf", "sweep.duration_s"),
    ("sweep.freqs_hz=[1, .nan]", "sweep.freqs_hz[1]"),
    ("gravity_m_s2=[0, 0, .inf]", "gravity_m_s2[2]"),
    ("muscle_activation={biceps: .nan}", "muscle_activation.biceps"),
])
def test_nan_and_inf_rejected_everywhere(override, key):
    msg = _case_error(DEFAULT, [override])
    assert key in msg, msg


@pytest.mark.parametrize("override, key", [
    ("impedance.positions_pct=[10, 150]", "impedance.positions_pct[1]"),
    ("impedance.positions_pct=[-1]", "impedance.positions_pct[0]"),
    ("impedance.positions_pct=[]", "impedance.positions_pct"),
    ("impedance.kp_values=[0, -0.5]", "impedance.kp_values[1]"),
    ("impedance.kd_values=[-1]", "impedance.kd_values[0]"),
    ("impedance.band_hz=[10, 0.5]", "impedance.band_hz"),
    ("impedance.band_hz=[-1, 5]", "impedance.band_hz"),
    ("sweep.freqs_hz=[1, -2]", "sweep.freqs_hz[1]"),
    ("sweep.freqs_hz=[0]", "sweep.freqs_hz[0]"),
    ("sweep.freqs_hz=[]", "sweep.freqs_hz"),
    ("sweep.settle_s=12", "sweep"),
    ("sweep.gravity_ramp_s=20", "sweep"),
    ("multisine.settle_s=50", "multisine"),
    ("multisine.band_hz=[7, 1]", "multisine.band_hz"),
    ("multisine.rms_m_s2={z: -1}", "multisine.rms_m_s2.z"),
    ("multisine.rms_m_s2={w: 1}", "multisine.rms_m_s2"),
    ("compare.band_hz=[8, 1]", "compare.band_hz"),
    ("activation.weights={biceps: -1}", "activation.weights.biceps"),
    ("name=../../x", "name"),
    ("name=a/b", "name"),
    ("name=.hidden", "name"),
    ("compare.user_references=[{name: r, citation: c, num: [], den: [1]}]", "compare.user_references[0].num"),
])
def test_physical_ranges(override, key):
    msg = _case_error(DEFAULT, [override])
    assert f": {key}" in msg or f"'{key}'" in msg, msg


def test_cyclic_travel_must_increase():
    msg = _case_error(ROOT / "cases" / "cyclic_right_neutral.yaml", ["inceptor.travel_deg=[15, -15]"])
    assert "inceptor.travel_deg" in msg


def test_settle_time_message_says_what_is_expected():
    msg = _case_error(DEFAULT, ["sweep.settle_s=10", "sweep.duration_s=10"])
    assert "settle_s 10.0 must be < duration_s 10.0" in msg


def test_long_value_is_cut_in_the_message():
    msg = _case_error(DEFAULT, ["inceptor.position_pct=" + "x" * 5000])
    assert len(msg) < 400 and "..." in msg


def test_bushing_stiffness_negative_is_a_model_error(tmp_path):
    src = yaml.safe_load((ROOT / "tests" / "models" / "pendulum.yaml").read_text())
    src.setdefault("bodies", [])
    src.setdefault("joints", []).append({"name": "bx", "type": "bushing", "parent": "base",
                                        "child": src["bodies"][0]["name"], "position_m": [0, 0, 0],
                                        "stiffness": [1, 1, -1, 0, 0, 0], "damping": [0] * 6})
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(src))
    with pytest.raises(ModelError, match=r"joints\[\d+\].bushing.stiffness: expected 6 values >= 0"):
        load_model_file(p)


# --- cross-field ----------------------------------------------------------------------------
def test_unknown_muscle_in_activation_weights_named_with_file():
    c = load_case(DEFAULT, ["activation.weights={no_such_muscle: 2}"])
    with pytest.raises(CaseError, match=r"collective_left_p50.yaml: activation.weights: unknown muscle "
                                        r"or group 'no_such_muscle'"):
        build_from_case(c)


def test_unknown_muscle_in_fixed_activations():
    c = load_case(DEFAULT, ["muscle_activation={no_such_muscle: 0.2}"])
    with pytest.raises(CaseError, match="muscle_activation: unknown muscle 'no_such_muscle'"):
        build_from_case(c)


def test_posture_needs_a_torso_model():
    c = load_case(DEFAULT, ["posture={levels: all}"])
    with pytest.raises(CaseError, match="posture: the model .* has no torso"):
        build_from_case(c)


def test_posture_on_a_torso_model_is_accepted():
    m = build_from_case(load_case(ROOT / "cases" / "full_pilot_two_arms.yaml", ["posture={levels: all}"]))
    assert any(j.name.startswith("iv_") for j in m.joints)


def test_second_hand_without_inceptor_is_a_case_error():
    c = load_case(ROOT / "cases" / "full_pilot_two_arms.yaml", ["extra_inceptors=[]"])
    with pytest.raises(CaseError, match="full_pilot_two_arms.yaml: extra_inceptors: .* hand 'right' holds "
                                        "no inceptor"):
        build_from_case(c)
