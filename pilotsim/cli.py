"""The ``pilotsim`` command line.

Thin: each sub-command lives in ``pilotsim/commands/<name>.py`` and exposes a click command
named ``command``; this module discovers them lazily: the command name is the module name with
``-`` for ``_``, the one-line help in ``pilotsim --help`` is read from the module's source (ast,
no import), and a module is imported only when its command runs, so ``pilotsim --version`` and
``--help`` start without numpy/scipy/Exudyn. Errors of the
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


def _command_modules() -> dict[str, str]:
    """command name -> module name of ``pilotsim/commands/`` (modules starting with ``_`` excluded)."""
    from pilotsim import commands

    return {info.name.replace("_", "-"): info.name
            for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name)
            if not info.name.startswith("_")}


def _short_help(module: str) -> str:
    """First docstring line of the module's click command function, read without importing it."""
    import ast
    from pathlib import Path

    from pilotsim import commands

    src = Path(commands.__path__[0]) / f"{module}.py"
    try:
        text = src.read_text(encoding="utf-8")
    except OSError:
        return ""
    # parse only the ``def command`` block (compiling all 27 modules whole took ~0.3 s of --help)
    lines = text.splitlines()
    start = next((i for i, ln in enumerate(lines) if ln.startswith("def command(")), None)
    if start is not None:
        end = next((k for k in range(start + 1, len(lines)) if lines[k].strip() and not lines[k][0].isspace()
                    and not lines[k].startswith((")", "#"))), len(lines))
        text = "\n".join(lines[start:end])
    try:
        tree = ast.parse(text)
    except SyntaxError:
        try:
            tree = ast.parse(src.read_text(encoding="utf-8"))
        except (OSError, SyntaxError):
            return ""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == "command":
            doc = ast.get_docstring(node) or ""
            return doc.strip().split("\n\n")[0].replace("\n", " ")
    return ""


class _LazyCommand(click.Command):
    """Placeholder shown in ``--help`` (name and short help) until the real command is needed."""

    def __init__(self, name, module):
        super().__init__(name, help=_short_help(module) or None)
        self.module = module


class PilotsimGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(_command_modules()))

    def get_command(self, ctx, name):
        cmd = super().get_command(ctx, name)
        if cmd is not None:
            return cmd
        module = _command_modules().get(name)
        if module is None:
            return None
        mod = importlib.import_module(f"pilotsim.commands.{module}")
        cmd = getattr(mod, "command", None)
        if not isinstance(cmd, click.Command):
            return None
        self.add_command(cmd, name)
        return cmd

    def format_commands(self, ctx, formatter):
        """The command list of ``--help`` from the modules' sources (no import)."""
        mods = _command_modules()
        limit = formatter.width - 6 - max(map(len, mods), default=0)
        rows = []
        for name, module in mods.items():
            cmd = self.commands.get(name) or _LazyCommand(name, module)
            rows.append((name, cmd.get_short_help_str(limit)))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)

    def invoke(self, ctx):
        from pilotsim import paths, runinfo

        warnings.showwarning = _one_line_warning
        runinfo.provider = _click_command_chain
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
        finally:
            paths.reporter = None
            runinfo.provider = None
            hdf5 = sys.modules.get("pilotsim.io.hdf5")
            if hdf5 is not None:
                hdf5.ALLOW_REPLACE = False


def _json_safe(v):
    """A parameter value as JSON data (tuples -> lists, paths and other objects -> str)."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    return str(v)


def _click_command_chain() -> list[dict]:
    """The running sub-commands (outermost first) and their parameters, from click's contexts
    (a command run by another one with ``ctx.invoke`` has its own context)."""
    ctx = click.get_current_context(silent=True)
    chain = []
    while ctx is not None and ctx.parent is not None:   # the root group has no parameters of a stage
        chain.append({"command": ctx.command.name or ctx.info_name,
                      "params": {k: _json_safe(v) for k, v in ctx.params.items()}})
        ctx = ctx.parent
    return chain[::-1]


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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
