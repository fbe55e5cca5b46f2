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
