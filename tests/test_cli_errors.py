"""OS errors and Ctrl-C become one line and a non-zero exit code (issue 19.3)."""
from __future__ import annotations

import errno
import os
import shutil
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


def _read_only(folder: Path):
    """Make ``folder`` read-only for this process and return the undo function: ``chmod 0500``
    for a normal user; as root, who ignores permission bits, the immutable attribute
    (``chattr +i``, which root obeys too). Skips, with the reason, where neither works."""
    if os.geteuid() != 0:
        folder.chmod(0o500)
        return lambda: folder.chmod(0o700)
    chattr = shutil.which("chattr")
    if chattr is None:
        pytest.skip("running as root (permission bits ignored) and no chattr for an immutable folder")
    r = subprocess.run([chattr, "+i", str(folder)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"running as root and 'chattr +i' is refused here ({' '.join(r.stderr.split())[:80]}): "
                    f"no way to make a folder read-only for root")
    return lambda: subprocess.run([chattr, "-i", str(folder)], check=True)


def test_read_only_output_folder_refused_before_computing(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    undo = _read_only(ro)
    try:
        with pytest.raises(OSError):   # the folder really is read-only for this process
            (ro / "probe").touch()
        r = CliRunner().invoke(main, ["impedance", CASE, "--out", str(ro / "r.h5")])
    finally:
        undo()
    assert r.exit_code == 2 and "not writable" in r.output and r.output.count("\n") == 1
    assert not list(ro.iterdir())


def test_read_only_folder_write_itself_is_an_os_error_leaving_nothing(tmp_path):
    """The write, when the early check is bypassed (the folder turned read-only after it):
    an OSError (exit 4 in the CLI), no file and no temporary file left."""
    import numpy as np

    from pilotsim.io.hdf5 import Dataset, write_stage

    ro = tmp_path / "ro"
    ro.mkdir()
    undo = _read_only(ro)
    try:
        with pytest.raises(OSError) as info:
            write_stage(ro / "r.h5", "impedance", {"K": Dataset(np.ones(3), "N*m/rad")})
    finally:
        undo()
    assert info.value.errno in (errno.EACCES, errno.EPERM, errno.EROFS)
    assert not list(ro.iterdir())


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 64 kB tmpfs (root with CAP_SYS_ADMIN only; skipped with the reason otherwise), unmounted after."""
    d = tmp_path / "tiny"
    d.mkdir()
    mount = shutil.which("mount")
    if mount is None or os.geteuid() != 0:
        pytest.skip("a tmpfs needs root and mount(8)")
    r = subprocess.run([mount, "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"mounting a tmpfs is refused here ({' '.join(r.stderr.split())[:80]})")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=True)


def test_full_disk_is_one_line_exit_4_and_nothing_written(tiny_tmpfs):
    """A real full file system (not an injected ENOSPC): the 64 kB tmpfs is nearly filled,
    then a result that does not fit is written there."""
    with open(tiny_tmpfs / "filler", "wb") as fh:
        try:
            fh.write(b"\0" * (60 * 1024))
        except OSError:
            pass
    lever = str(ROOT / "cases" / "lever_antagonist.yaml")
    r = CliRunner().invoke(main, ["impedance", lever, "--out", str(tiny_tmpfs / "r.h5")])
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
    assert r.exit_code == OS_ERROR_EXIT_CODE, r.output
    assert len(lines) >= 1 and lines[-1].startswith("Error: ") and "No space left on device" in lines[-1], r.output
    assert "Traceback" not in r.output
    assert sorted(p.name for p in tiny_tmpfs.iterdir()) == ["filler"]   # no result, no temporary file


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
