"""Which command is running and with which parameters, for the provenance of result files.

The CLI (:class:`pilotsim.cli.PilotsimGroup`) installs :data:`provider` for the time a
sub-command runs; :func:`pilotsim.io.hdf5.write_stages` asks :func:`command_chain` what to
record. Outside the CLI (the Python API, tests calling stages) the chain is empty and the
result file records the command line only. Kept in layer 0 and free of click so that the I/O
layer can ask without importing the command layer.
"""
from __future__ import annotations

from typing import Callable

#: set by the CLI: a function returning the running command chain (see :func:`command_chain`)
provider: Callable[[], list[dict]] | None = None


def command_chain() -> list[dict]:
    """``[{'command': name, 'params': {...}}, ...]`` from the outermost sub-command (e.g.
    ``report``) to the innermost one (e.g. ``impedance`` run by the report); ``params`` are
    the values the command function received (after parsing, defaults included). ``[]`` when
    no CLI command is running."""
    if provider is None:
        return []
    try:
        return list(provider())
    except Exception:  # noqa: BLE001 - provenance must never break a write
        return []


#: attribute of a stage group naming the input files a command read besides the case and its
#: model files (a result file, a recording, a data table, a second case), for ``pilotsim rerun``
RERUN_INPUTS_ATTR = "rerun_inputs_json"


def file_sha256(path) -> str:
    """sha256 of a file's bytes ('' when it cannot be read)."""
    import hashlib

    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return ""
    return h.hexdigest()


def rerun_inputs(**files) -> str:
    """JSON for :data:`RERUN_INPUTS_ATTR`: ``parameter -> [absolute path, sha256]`` (a list of such
    pairs for a repeatable parameter, nothing for None). ``pilotsim rerun`` checks every file and
    passes its absolute path as that parameter; a name starting with ``_`` is checked only (e.g.
    the model files of a second case)."""
    import json
    from pathlib import Path

    def one(p):
        p = Path(p).resolve()
        return [str(p), file_sha256(p)]

    out = {}
    for k, v in files.items():
        if v is None or v == () or v == []:
            continue
        out[k] = [one(x) for x in v] if isinstance(v, (list, tuple)) else one(v)
    return json.dumps(out, sort_keys=True)
