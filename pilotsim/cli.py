"""The ``pilotsim`` command line.

Thin: each sub-command lives in ``pilotsim/commands/<name>.py`` and exposes a click command
named ``command``; this module discovers and registers them. Errors of the
:class:`~pilotsim.errors.PilotsimError` family become one-line messages with exit code 2
(bad input) or 3 (solver failure), never tracebacks.
"""
from __future__ import annotations

import importlib
import pkgutil
import sys
import warnings

import click

from pilotsim import __version__
from pilotsim.errors import DataWarning, PilotsimError

_show_warning = warnings.showwarning


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings of pilotsim's own data checks as one line on stderr (no source line)."""
    if issubclass(category, DataWarning):
        click.echo(f"Warning: {message}", err=True)
    else:
        _show_warning(message, category, filename, lineno, file, line)


class PilotsimGroup(click.Group):
    def invoke(self, ctx):
        from pilotsim import paths

        warnings.showwarning = _one_line_warning
        paths.reporter = lambda text: click.echo(f"using {text}", err=True)
        paths._reported.clear()
        try:
            return super().invoke(ctx)
        except PilotsimError as exc:
            click.echo(f"Error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("Interrupted: no result file was written for the unfinished stage.", err=True)
            ctx.exit(130)
        finally:
            from pilotsim.io import hdf5

            paths.reporter = None
            hdf5.ALLOW_REPLACE = False


@click.group(cls=PilotsimGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pilotsim")
def main():
    """pilotsim: biodynamic feedthrough and rotorcraft-pilot coupling from declarative cases."""


def _register() -> None:
    from pilotsim import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"pilotsim.commands.{info.name}")
        cmd = getattr(mod, "command", None)
        if isinstance(cmd, click.Command):
            main.add_command(cmd)


_register()

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
