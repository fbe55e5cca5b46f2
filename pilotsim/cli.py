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
        warnings.showwarning = _one_line_warning
        try:
            return super().invoke(ctx)
        except PilotsimError as exc:
            click.echo(f"Error: {exc}", err=True)
            ctx.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("Interrupted: no result file was written for the unfinished stage.", err=True)
            ctx.exit(130)
        except click.UsageError as exc:   # bad option value / missing argument: one line too
            if type(exc).__name__ == "NoArgsIsHelpError":
                raise
            where = exc.ctx.command_path if exc.ctx is not None else "pilotsim"
            click.echo(f"Error: {where}: {' '.join(exc.format_message().split())} (see {where} --help)",
                       err=True)
            ctx.exit(exc.exit_code)
        except OSError as exc:             # permission denied, not a directory, disk full, ...
            click.echo(f"Error: {os_error_line(exc)}", err=True)
            ctx.exit(OS_ERROR_EXIT_CODE)
        except MemoryError:
            click.echo("Error: out of memory (a very large grid or range?); nothing was written", err=True)
            ctx.exit(OS_ERROR_EXIT_CODE)


#: exit code of an error of the operating system (permissions, disk full, not a directory ...)
OS_ERROR_EXIT_CODE = 4


def os_error_line(exc: OSError) -> str:
    """One line for an OSError: the file(s), the system's reason, the errno name."""
    import errno

    where = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f)
    why = exc.strerror or " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, (FileExistsError, NotADirectoryError)) and exc.filename:
        why += " (a path component is a file where a folder is expected)"
    code = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    return f"{where + ': ' if where else ''}{why}{f' ({code})' if code else ''}; the unfinished stage wrote no result"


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


try:
    _register()
except KeyboardInterrupt:  # Ctrl-C while the sub-commands are imported: nothing has run yet
    print("Interrupted: nothing was run.", file=sys.stderr)
    sys.exit(130)

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
