"""pilotsim show / export / plot / animate on a synthetic result file (CliRunner)."""
from __future__ import annotations

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from pilotsim.cli import main
from pilotsim.io.hdf5 import Dataset, read_stage, write_stages
from pilotsim.viz.animation import (animation_from_stage, animation_to_stage, demo_arm,
                                    frame_times, write_animation_html)

MUSCLES = ["deltoid_ant", "biceps", "triceps"]


def _second_order(f, fn, zeta, gain):
    s = 2j * np.pi * f
    wn = 2 * np.pi * fn
    return gain * wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)


@pytest.fixture
def result(tmp_path):
    f = np.logspace(-1, 1, 40)
    t = np.arange(0, 2, 0.005)
    pos = np.array([0.0, 50.0, 100.0])
    H = np.array([_second_order(f, fn, 0.3, 0.01) for fn in (2.0, 2.5)])
    stages = {
        "impedance": ({"position_pct": Dataset(pos, "%"),
                       "J_kg_m2": Dataset(np.array([0.11, 0.12, 0.13]), "kg*m^2"),
                       "K_n_m_rad": Dataset(np.array([20.0, 25.0, 30.0]), "N*m/rad"),
                       "R_n_m_s_rad": Dataset(np.array([1.0, 1.1, 1.2]), "N*m*s/rad"),
                       "f_hz": Dataset(np.array([2.1, 2.3, 2.4]), "Hz"),
                       "zeta": Dataset(np.array([0.3, 0.31, 0.32]), "1")}, {"grip": "right"}),
        "bdft_linear": ({"frequency_hz": Dataset(f, "Hz"),
                         "lever_rotation": Dataset(H, "rad/(m/s^2)", ("", "frequency_hz")),
                         "labels": ["relaxed", "stiff"]}, None),
        "comparison": ({"references": {
            "mayo1989": {"frequency_hz": Dataset(f, "Hz"),
                         "H": Dataset(_second_order(f, 3.0, 0.4, 0.012), "rad/(m/s^2)")}}}, None),
        "sweep": ({"time_s": Dataset(t, "s"), "muscle": MUSCLES,
                   "seat_acc_m_s2": Dataset(np.sin(2 * np.pi * 2 * t), "m/s^2", ("time_s",)),
                   "force_n": Dataset(np.random.default_rng(0).random((len(t), 3)), "N",
                                      ("time_s", "muscle")),
                   "n_runs": Dataset(1, "1")}, None),
        "activation": ({"position_pct": Dataset(np.linspace(0, 100, 11), "%"),
                        "muscle": MUSCLES,
                        "a": Dataset(np.random.default_rng(1).random((11, 3)), "1",
                                     ("position_pct", "muscle"))}, None),
        "animation": (animation_to_stage(demo_arm(n_steps=41, duration_s=1.0)), None),
    }
    p = tmp_path / "result.h5"
    write_stages(p, stages, case_text="name: synthetic\n", command_line=["pytest"])
    return p


def test_show(result):
    r = CliRunner().invoke(main, ["show", str(result)])
    assert r.exit_code == 0, r.output
    out = r.output
    for stage in ("/impedance", "/bdft_linear", "/comparison", "/sweep", "/activation", "/animation"):
        assert stage in out
    assert "lever_rotation" in out and "[rad/(m/s^2)]" in out and "complex" in out
    assert "n_runs" in out and "= 1" in out
    # impedance table with units in the header and one row per position
    lines = out.splitlines()
    head = next(i for i, ln in enumerate(lines) if "position_pct [%]" in ln and "zeta [1]" in ln)
    assert "K_n_m_rad [N*m/rad]" in lines[head]
    rows = [lines[head + k].split() for k in (1, 2, 3)]
    assert [r[0] for r in rows] == ["0", "50", "100"] and rows[1][2] == "25"
    assert "provenance:" in out and "pilotsim_version" in out and "pytest" in out


def test_show_errors(tmp_path):
    r = CliRunner().invoke(main, ["show", str(tmp_path / "nope.h5")])
    assert r.exit_code == 2 and "Error:" in r.output and "not found" in r.output
    assert "Traceback" not in r.output


def test_export_csv(result, tmp_path):
    out = tmp_path / "csv"
    r = CliRunner().invoke(main, ["export", str(result), "--csv", str(out)])
    assert r.exit_code == 0, r.output
    with (out / "bdft_linear" / "lever_rotation.csv").open() as fh:
        rows = list(csv.reader(fh))
    # (n_settings, n_freq) with a frequency scale on axis 1: one row per frequency, one column pair
    # per setting named by its label
    assert rows[0] == ["frequency_hz [Hz]", "lever_rotation[relaxed] real [rad/(m/s^2)]",
                       "lever_rotation[relaxed] imag [rad/(m/s^2)]", "lever_rotation[stiff] real [rad/(m/s^2)]",
                       "lever_rotation[stiff] imag [rad/(m/s^2)]"]
    assert len(rows) == 1 + 40
    H = read_stage(result, "bdft_linear")["lever_rotation"]
    assert float(rows[3][3]) == H[1, 2].real and float(rows[3][4]) == H[1, 2].imag
    with (out / "sweep" / "force_n.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time_s [s]", "force_n[deltoid_ant] [N]", "force_n[biceps] [N]",
                       "force_n[triceps] [N]"]
    assert len(rows) == 1 + 400
    with (out / "sweep" / "scalars.csv").open() as fh:
        assert list(csv.reader(fh)) == [["name", "value", "units"], ["n_runs", "1", "1"]]
    with (out / "comparison" / "references" / "mayo1989" / "H.csv").open() as fh:
        head = next(csv.reader(fh))
    assert head == ["H real [rad/(m/s^2)]", "H imag [rad/(m/s^2)]"]
    # 4-D (time, body, 3, 3): one row per time, one column per body and matrix element
    with (out / "animation" / "body_rot.csv").open() as fh:
        rows = list(csv.reader(fh))
    anim = read_stage(result, "animation")
    assert rows[0][0] == "time_s [s]" and len(rows[0]) == 1 + len(anim["body"]) * 9 and len(rows) == 1 + 41
    assert rows[0][1 + 9 + 5] == f"body_rot[{anim['body'][1]},1,2] [1]"
    assert float(rows[7][1 + 9 + 5]) == anim["body_rot"][6, 1, 1, 2]
    assert "skipped" not in r.output


def test_export_csv_impedance_matrices(tmp_path):
    """J, K, R (setting x axis x axis) of a two-axis inceptor reach the CSV, one row per setting
    with its position and gains, one column per matrix element named by the axes."""
    from pilotsim.stages.impedance import ImpedanceRow, rows_to_stage

    f = np.array([1.0, 2.0, 4.0])
    names = ["roll", "pitch"]
    rows = []
    for i, pos in enumerate((30.0, 70.0)):
        K = np.array([[40.0 + i, 3.0], [2.5, 55.0 + i]])
        rows.append(ImpedanceRow(pos, 0.8, 0.08, 0.0, np.eye(2) * 0.1, K, np.eye(2), np.eye(2) * 0.1, K,
                                 np.eye(2), np.array([3.0, 3.5]), np.array([0.2, 0.3]), np.ones(3, complex),
                                 names, 4, True))
    data, bdft = rows_to_stage(rows, f)
    p = tmp_path / "imp.h5"
    write_stages(p, {"impedance": (data, None), "bdft_linear": (bdft, None)})
    out = tmp_path / "csv"
    r = CliRunner().invoke(main, ["export", str(p), "--csv", str(out)])
    assert r.exit_code == 0, r.output
    with (out / "impedance" / "K_n_m_rad.csv").open() as fh:
        tab = list(csv.DictReader(fh))
    assert len(tab) == 2
    assert [float(t["position_pct [%]"]) for t in tab] == [30.0, 70.0]
    assert float(tab[1]["K_n_m_rad[roll,pitch] [N*m/rad]"]) == 3.0
    assert float(tab[1]["K_n_m_rad[pitch,roll] [N*m/rad]"]) == 2.5
    assert float(tab[1]["K_n_m_rad[pitch,pitch] [N*m/rad]"]) == 56.0
    for name in ("J_kg_m2", "R_n_m_s_rad", "J_pilot_kg_m2"):
        assert (out / "impedance" / f"{name}.csv").is_file()
    with (out / "bdft_linear" / "lever_rotation.csv").open() as fh:
        head = next(csv.reader(fh))
    assert head[0] == "frequency_hz [Hz]" and head[1] == "lever_rotation[30% Kp=0.8 Kd=0.08] real [rad/(m/s^2)]"


@pytest.mark.parametrize("what,suffix", [("bode", ".png"), ("time", ".svg"),
                                         ("activation", ".png"), ("impedance", ".svg")])
def test_plot(result, tmp_path, what, suffix):
    out = tmp_path / f"{what}{suffix}"
    r = CliRunner().invoke(main, ["plot", str(result), "--what", what, "--out", str(out)])
    assert r.exit_code == 0, r.output
    data = out.read_bytes()
    assert len(data) > 5000
    assert data[:8] == b"\x89PNG\r\n\x1a\n" if suffix == ".png" else b"<svg" in data[:2000]


def test_plot_bode_has_reference(result):
    from pilotsim.viz.plots import figure_for

    fig = figure_for(result, "bode")
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert labels == ["relaxed", "stiff", "ref: mayo1989"]
    mag = fig.axes[0].get_lines()[0].get_ydata()
    assert mag[0] == pytest.approx(20 * np.log10(0.01), abs=0.05)  # static gain 0.01


def test_plot_missing_group(tmp_path):
    p = tmp_path / "r.h5"
    write_stages(p, {"kinematics": ({"q": Dataset(np.zeros(3), "rad")}, None)})
    for what, group in (("bode", "bdft_linear"), ("activation", "activation"),
                        ("impedance", "impedance"), ("time", "sweep")):
        r = CliRunner().invoke(main, ["plot", str(p), "--what", what, "--out",
                                      str(tmp_path / "x.png")])
        assert r.exit_code == 2, r.output
        msg = r.output.strip().splitlines()
        assert len(msg) == 1 and msg[0].startswith("Error:")
        assert str(p) in msg[0] and f"'/{group}'" in msg[0]


def test_animation_stage_round_trip(tmp_path):
    from pilotsim.io.hdf5 import write_stage

    anim = demo_arm(n_steps=21)
    p = write_stage(tmp_path / "r.h5", "animation", animation_to_stage(anim))
    back = animation_from_stage(read_stage(p, "animation"))
    assert back.bodies == anim.bodies and back.muscle_names == anim.muscle_names
    assert back.title == anim.title
    for k in ("time_s", "body_pos", "body_rot", "muscle_p0", "muscle_p1", "activation"):
        np.testing.assert_array_equal(getattr(back, k), getattr(anim, k))


def test_animate_command(result, tmp_path):
    out = tmp_path / "anim.html"
    r = CliRunner().invoke(main, ["animate", str(result), "--out", str(out), "--fps", "20"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in text
    assert "http://" not in text.split("<script>")[0] and "<script src" not in text  # offline
    anim = animation_from_stage(read_stage(result, "animation"))
    assert f'"n_frames": {len(frame_times(anim, 20))}' in text
    assert "21 frames" in r.output


def test_animation_frames_and_validation(tmp_path):
    from pilotsim.viz.animation import AnimationData, BodyShape, quat_xyzw

    anim = demo_arm(n_steps=11, duration_s=1.0)
    assert len(frame_times(anim, 30)) == 31 and len(frame_times(anim, 30, speed=0.5)) == 61
    with pytest.raises(ValueError, match="kind"):
        BodyShape("x", "cone", (1.0,))
    with pytest.raises(ValueError, match="body_pos"):
        AnimationData(np.arange(3.0), [BodyShape("b", "sphere", (0.1,))], np.zeros((2, 1, 3)),
                      np.zeros((3, 1, 3, 3)))
    # quaternions: identity and 90 deg about z
    Rz = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(quat_xyzw(np.stack([np.eye(3), Rz])),
                               [[0, 0, 0, 1], [0, 0, np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-12)
    html = write_animation_html(tmp_path / "a.html", anim)
    assert html.stat().st_size > 800_000  # the viewer (three.js) is inlined


def test_view_serves_animation(result, tmp_path):
    import threading
    import urllib.request

    from pilotsim.commands.view import make_server, prepare_html

    html = prepare_html(result, tmp_path)
    server, url = make_server(html)
    th = threading.Thread(target=server.serve_forever, daemon=True)
    th.start()
    try:
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as resp:
            body = resp.read().decode()
        assert resp.status == 200 and "MeshCat.Viewer" in body and '"n_frames"' in body
    finally:
        server.shutdown()
        server.server_close()
    r = CliRunner().invoke(main, ["view", str(tmp_path / "missing.html")])
    assert r.exit_code == 2 and "not found" in r.output


def test_docs_listing_script(tmp_path):
    """docs/make_results_listing.py builds a readable listing (without touching the docs)."""
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "docs" / "make_results_listing.py"
    if not script.is_file():
        pytest.skip("docs/ not present (installed package)")
    spec = importlib.util.spec_from_file_location("make_results_listing", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = mod.listing(mod.synthetic_result(tmp_path / "s.h5"))
    for needle in ("@layout_version = 1", "lever_rotation_real  (2, 6) float64",
                   "@complex_pair = lever_rotation", "@units = rad/(m/s^2)", "case_text  () str",
                   "@dims = ['', 'frequency_hz']"):
        assert needle in text, needle
