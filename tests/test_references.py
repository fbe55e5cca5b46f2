"""Published pilot models: registry, user references, lever-rotation conversion (docs/methods.md 7)."""
import cmath
import math

import control as ct
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.errors import DataError
from pilotsim.references import (
    list_references,
    load_reference,
    reference_from_dict,
    reference_metadata,
    to_lever_rotation,
)

# Mayo 1989 coefficients as given in docs/methods.md section 7 (b1, a1, a0 = b0)
MAYO = {"mayo-meso": (4.02, 13.31, 555.4), "mayo-ecto": (5.19, 13.7, 452.3)}
L = 0.35


def hand_theta(b1, a1, a0, f_hz, length, alpha1, alpha2):
    """Lever rotation per seat acceleration, written out by hand with complex numbers."""
    s = complex(0.0, 2.0 * math.pi * f_hz)
    h = (b1 * s + a0) / (s * s + a1 * s + a0)
    return (h - 1.0) / (length * (s - alpha1) * (s - alpha2))


def test_registry_lists_shipped_models():
    names = list_references()
    assert {"mayo-meso", "mayo-ecto", "parham-lateral"} <= set(names)
    assert reference_metadata("parham-lateral")["status"] == "supply coefficients"
    for n in names:
        assert reference_metadata(n)["citation"].strip()


@pytest.mark.parametrize("name", sorted(MAYO))
def test_mayo_coefficients_and_published_frequency_damping(name):
    b1, a1, a0 = MAYO[name]
    ref = load_reference(name)
    assert ref.kind == "hand_acceleration_ratio"
    assert "Mayo" in ref.citation and "1989" in ref.citation
    np.testing.assert_allclose(ref.tf.num[0][0], [b1, a0])
    np.testing.assert_allclose(ref.tf.den[0][0], [1.0, a1, a0])
    assert abs(complex(ref.tf(0.0)) - 1.0) < 1e-12  # H(0) = 1
    # docs/methods.md 7: meso f_n 3.75 Hz zeta 0.28, ecto 3.38 Hz zeta 0.32 (2 decimals)
    published = {"mayo-meso": (3.75, 0.28), "mayo-ecto": (3.38, 0.32)}[name]
    wn = abs(ct.poles(ref.tf)[0])
    assert wn / (2 * math.pi) == pytest.approx(published[0], abs=0.006)
    assert -ct.poles(ref.tf)[0].real / wn == pytest.approx(published[1], abs=0.006)


def test_ecto_label_is_marked_inferred():
    assert "inferred" in load_reference("mayo-ecto").verified.lower()


@pytest.mark.parametrize("name", sorted(MAYO))
@pytest.mark.parametrize("f_hz", [1.0, 3.0, 6.0])
def test_lever_rotation_matches_hand_derivation(name, f_hz):
    b1, a1, a0 = MAYO[name]
    g = to_lever_rotation(load_reference(name), L)
    expected = hand_theta(b1, a1, a0, f_hz, L, -0.05, -0.1)
    got = complex(g(2j * math.pi * f_hz))
    assert abs(got) == pytest.approx(abs(expected), rel=1e-9)
    assert cmath.phase(got) == pytest.approx(cmath.phase(expected), abs=1e-9)


def test_lever_rotation_small_alpha_approaches_double_integration():
    b1, a1, a0 = MAYO["mayo-meso"]
    s = 2j * math.pi * 3.0
    h = (b1 * s + a0) / (s * s + a1 * s + a0)
    exact = (h - 1.0) / (L * s * s)
    g = to_lever_rotation(load_reference("mayo-meso"), L, alpha=(-1e-3, -2e-3))
    got = complex(g(s))
    assert abs(got - exact) / abs(exact) < 0.01


def test_displacement_input_and_sign():
    ref = load_reference("mayo-ecto")
    acc = to_lever_rotation(ref, L)
    disp = to_lever_rotation(ref, L, input="displacement")
    flipped = to_lever_rotation(ref, L, sign=-1)
    for f in (1.0, 3.0, 6.0):
        w = 2 * math.pi * f
        ga, gd, gf = (complex(x(1j * w)) for x in (acc, disp, flipped))
        assert gd == pytest.approx(-(w**2) * ga, rel=1e-9)  # 180 deg and w^2 apart
        assert gf == pytest.approx(-ga, rel=1e-12)


def test_lever_rotation_kind_is_passed_through():
    d = {"name": "user-lever", "citation": "test user model", "kind": "lever_rotation",
         "num": [0.02], "den": [1.0, 10.0, 400.0]}
    ref = reference_from_dict(d, "inline")
    assert ref.units == "rad/(m/s^2)"
    g = to_lever_rotation(ref, L)
    gd = to_lever_rotation(ref, L, input="displacement", sign=-1)
    s = 2j * math.pi * 2.0
    assert complex(g(s)) == pytest.approx(0.02 / (s * s + 10 * s + 400), rel=1e-12)
    assert complex(gd(s)) == pytest.approx(-s * s * 0.02 / (s * s + 10 * s + 400), rel=1e-12)


def test_parham_without_coefficients_raises_clear_error():
    with pytest.raises(DataError) as exc:
        load_reference("parham-lateral")
    msg = str(exc.value)
    assert "\n" not in msg
    assert "not available" in msg and "num/den" in msg and "parham-lateral" in msg


def test_zpk_form_equals_polynomial_form():
    poly = reference_from_dict({"name": "a", "citation": "c", "num": [2.0, 8.0], "den": [1.0, 4.0, 13.0]}, "x")
    zpk = reference_from_dict({"name": "b", "citation": "c", "zeros": [-4.0], "poles": ["-2+3j", [-2, -3]],
                               "gain": 2.0}, "x")
    for f in (0.5, 2.0):
        s = 2j * math.pi * f
        assert complex(zpk.tf(s)) == pytest.approx(complex(poly.tf(s)), rel=1e-12)


def test_load_user_reference_file(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text(yaml.safe_dump({"name": "mine", "citation": "me 2024", "num": [1.0], "den": [1.0, 1.0]}))
    ref = load_reference(p)
    assert ref.name == "mine" and str(p) in ref.source
    assert load_reference(tmp_path / "mine").name == "mine"  # suffix optional


GOOD = {"name": "u", "citation": "someone 2020", "num": [1.0, 100.0], "den": [1.0, 10.0, 100.0]}


@pytest.mark.parametrize("change, key", [
    ({"citation": None}, "citation"),
    ({"citation": "  "}, "citation"),
    ({"name": 3}, "name"),
    ({"num": [1.0, 2.0, 3.0, 4.0]}, "num"),  # improper
    ({"den": [1.0, -1.0, 100.0]}, "den"),  # unstable
    ({"num": ["a", 1.0]}, "num"),
    ({"den": [1.0, True]}, "den"),
    ({"kind": "stick_force"}, "kind"),
    ({"kind": None}, "kind"),
    ({"citaton": "typo"}, "citaton"),
    ({"zeros": [-1.0]}, "num"),
    ({"num": None, "den": None}, "num"),
])
def test_malformed_user_reference_gives_one_line_error(change, key):
    d = {**GOOD, **change}
    d = {k: v for k, v in d.items() if not (k in ("num", "den") and v is None)}
    with pytest.raises(DataError) as exc:
        reference_from_dict(d, "case.yaml:compare.references[0]")
    msg = str(exc.value)
    assert "\n" not in msg
    assert "case.yaml:compare.references[0]" in msg and f"'{key}'" in msg


def test_default_kind_is_lever_rotation():
    assert reference_from_dict(GOOD, "src").kind == "lever_rotation"


def test_typo_suggests_key_and_unstable_allowed_on_request():
    with pytest.raises(DataError, match="did you mean 'citation'"):
        reference_from_dict({**GOOD, "citaton": "x"}, "src")
    ref = reference_from_dict({**GOOD, "den": [1.0, -1.0, 100.0], "require_stable": False}, "src")
    assert max(ct.poles(ref.tf).real) > 0


@pytest.mark.parametrize("kw", [{"alpha": (0.0, -0.1)}, {"alpha": (-0.1,)}, {"input": "velocity"}, {"sign": 2}])
def test_bad_conversion_arguments(kw):
    with pytest.raises(DataError):
        to_lever_rotation(load_reference("mayo-meso"), L, **kw)
    with pytest.raises(DataError, match="lever_length_m"):
        to_lever_rotation(load_reference("mayo-meso"), -0.35)


def test_unknown_reference_suggests_name():
    with pytest.raises(DataError, match="did you mean 'mayo-meso'"):
        load_reference("mayo-mes")


# ----------------------------------------------------------------------------- CLI
def test_cli_refs_lists_registry():
    res = CliRunner().invoke(main, ["refs"])
    assert res.exit_code == 0, res.output
    for n in ("mayo-meso", "mayo-ecto", "parham-lateral"):
        assert n in res.output
    assert "supply coefficients" in res.output and "Mayo" in res.output


def test_cli_refs_prints_lever_response_at_1_3_6_hz():
    res = CliRunner().invoke(main, ["refs", "mayo-meso", "--lever-length", "0.35"])
    assert res.exit_code == 0, res.output
    b1, a1, a0 = MAYO["mayo-meso"]
    for f in (1.0, 3.0, 6.0):
        h = hand_theta(b1, a1, a0, f, 0.35, -0.05, -0.1)
        assert f"{abs(h):.6g}" in res.output
        assert f"{math.degrees(cmath.phase(h)):.2f}" in res.output


def test_cli_refs_parham_exit_2_one_line():
    res = CliRunner().invoke(main, ["refs", "parham-lateral", "--lever-length", "0.35"])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:") and "not available" in lines[0]


def test_parham_copy_with_user_coefficients_loads(tmp_path):
    from pilotsim.references import REFERENCE_DIR

    d = yaml.safe_load((REFERENCE_DIR / "parham-lateral.yaml").read_text())
    d.pop("status")
    # placeholder numbers for the mechanism only (NOT Parham's coefficients)
    d.update(kind="lever_rotation", num=[1.0], den=[1.0, 2.0, 5.0], verified="test placeholder")
    p = tmp_path / "parham-user.yaml"
    p.write_text(yaml.safe_dump(d))
    ref = load_reference(p)
    assert ref.params["axis_sign"] == -1
    g = to_lever_rotation(ref, L, sign=ref.params["axis_sign"])
    assert complex(g(0.0)) == pytest.approx(-0.2)
