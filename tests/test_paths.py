"""Resolution of bare case/model names follows the README's order: $PILOTSIM_PATH, the checkout's
cases/ and models/ (also after a non-editable install), then the copies shipped in the package;
the CLI says which file it used."""
from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from pilotsim import paths
from pilotsim.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def installed_elsewhere(tmp_path, monkeypatch):
    """The package as if installed into site-packages (its shipped copy of a case) and a separate
    checkout, holding the current directory, whose copy of that case was edited."""
    pkg = tmp_path / "site-packages" / "pilotsim"
    (pkg / "shipped" / "cases").mkdir(parents=True)
    shipped = pkg / "shipped" / "cases" / "collective_left_p50.yaml"
    shipped.write_text((ROOT / "cases" / "collective_left_p50.yaml").read_text())
    co = tmp_path / "checkout"
    (co / "cases").mkdir(parents=True)
    (co / "docs").mkdir()
    (co / "pyproject.toml").write_text('[project]\nname = "pilotsim"\nversion = "0"\n')
    edited = co / "cases" / "collective_left_p50.yaml"
    edited.write_text((ROOT / "cases" / "collective_left_p50.yaml").read_text()
                      .replace("position_pct: 50.0", "position_pct: 40.0"))
    monkeypatch.setattr(paths, "PACKAGE_DIR", pkg)
    monkeypatch.delenv("PILOTSIM_PATH", raising=False)
    monkeypatch.chdir(co / "docs")
    return shipped, edited, co


def test_checkout_copy_wins_over_the_installed_copy(installed_elsewhere):
    shipped, edited, co = installed_elsewhere
    assert paths.resolve("collective_left_p50", "cases") == edited.resolve()
    assert paths.origin(edited) == f"checkout {co.resolve()}"
    assert paths.origin(shipped) == "shipped with the installed package"


def test_outside_a_checkout_the_shipped_copy_is_used(installed_elsewhere, tmp_path, monkeypatch):
    shipped, _, _ = installed_elsewhere
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert paths.resolve("collective_left_p50", "cases") == shipped.resolve()


def test_pilotsim_path_comes_first(installed_elsewhere, tmp_path, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "collective_left_p50.yaml").write_text("name: x\n")
    monkeypatch.setenv("PILOTSIM_PATH", str(mine))
    assert paths.resolve("collective_left_p50", "cases") == (mine / "collective_left_p50.yaml").resolve()
    assert paths.origin(mine / "collective_left_p50.yaml") == "PILOTSIM_PATH"


def test_cli_prints_which_file_a_bare_name_used():
    r = CliRunner().invoke(main, ["check", "collective_left_p50"])
    assert r.exit_code == 0, r.output
    used = [ln for ln in r.output.splitlines() if ln.startswith("using ")]
    case_file = paths.resolve("collective_left_p50", "cases")
    assert f"using case 'collective_left_p50': {case_file} (" in used[0]
    assert any(ln.startswith("using model 'upper_limb_pennestri2007': ") for ln in used)
    # a path is not announced (the user named the file)
    r = CliRunner().invoke(main, ["check", str(ROOT / "cases" / "collective_left_p50.yaml")])
    assert not any(ln.startswith("using case") for ln in r.output.splitlines())
