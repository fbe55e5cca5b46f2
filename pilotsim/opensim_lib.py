"""The optional ``opensim`` wheel (OpenSim 4.x Python bindings), imported with its log file off.

OpenSim's logger opens a file sink ``opensim.log`` lazily, in the process's current folder at the
time of its first message; ``osim.Model(path)`` changes into the model file's folder while it
reads, so the file lands either in the caller's working folder or next to the model (e.g. in a
read-only reference folder). :func:`import_opensim` removes that sink before anything is logged;
the console sink stays, so messages still reach the console (stdout). Every pilotsim module, test, benchmark and
docs script that uses OpenSim imports it through this function (checked by
``tests/test_architecture.py``). The logger is process-global, so one call covers the process.
"""
from __future__ import annotations

_sink_removed = False


def import_opensim():
    """The ``opensim`` module with its file sink removed (``ImportError`` if it is not installed)."""
    global _sink_removed
    import opensim

    if not _sink_removed:
        opensim.Logger.removeFileSink()
        _sink_removed = True
    return opensim
