"""OS errors and Ctrl-C become one line and a non-zero exit code (issue 19.3)."""
from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from pilotsim.cli import OS_ERROR_EXIT_CODE, main

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "collective_left_p50.yaml")


@pytest.fixture
def raising_command():
    """A throw-away sub-command raising a given exception (the conversion is the group's)."""
    box = {}

    @click.command("raise-for-test")
    def cmd():
        raise box["exc"]
    main.add_command(cmd)
    yield box
    main.commands.pop("raise-for-test", None)


@pytest.mark.parametrize("exc, text", [
    (OSError(errno.ENOSPC, "No space left on device", "/full/results.h5"), "/full/results.h5: No space left on device (ENOSPC)"),
    (PermissionError(errno.EACCES, "Permission denied", "/ro/x.h5"), "/ro/x.h5: Permission denied (EACCES)"),
    (NotADirectoryError(errno.ENOTDIR, "Not a directory", "afile/x.h5"), "afile/x.h5: Not a directory"),
    (OSError("h5py: unable to write"), "unable to write"),
])
def test_os_errors_are_one_line_exit_4(raising_command, exc, text):
    raising_command["exc"] = exc
    r = CliRunner().invoke(main, ["raise-for-test"])
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == OS_ERROR_EXIT_CODE == 4
    assert len(lines) == 1 and lines[0].startswith("Error: ") and text in lines[0], lines
    assert "Traceback" not in r.output


def test_memory_error_and_ctrl_c(raising_command):
    raising_command["exc"] = MemoryError()
    r = CliRunner().invoke(main, ["raise-for-test"])
    assert r.exit_code == 4 and r.output.count("\n") == 1 and "out of memory" in r.output
    raising_command["exc"] = KeyboardInterrupt()
    r = CliRunner().invoke(main, ["raise-for-test"])
    assert r.exit_code == 130 and r.output.startswith("Interrupted") and r.output.count("\n") == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores folder permissions")
def test_read_only_output_folder_refused_before_computing(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        r = CliRunner().invoke(main, ["impedance", CASE, "--out", str(ro / "r.h5")])
    finally:
        ro.chmod(0o700)
    assert r.exit_code == 2 and "not writable" in r.output and r.output.count("\n") == 1
    assert not list(ro.iterdir())


@pytest.mark.slow
def test_ctrl_c_while_importing_is_one_line(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "pilotsim", "--version"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                                             signal.SIG_DFL))
    import time

    time.sleep(0.8)   # inside the imports of the sub-commands (they take seconds)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    if p.returncode == 0:
        pytest.skip("the imports finished before the signal (machine too fast)")
    assert p.returncode == 130, err
    assert "Traceback" not in err and len([ln for ln in err.splitlines() if ln.strip()]) == 1, err
