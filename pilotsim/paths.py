"""Where shipped models and cases are found.

Resolution rule for a model or case *name* (documented in the README):

1. a path (it contains a folder separator or ends in .yaml/.yml/.toml): absolute, or relative
   to the referring case file's folder, then to the current directory;
2. each folder in the environment variable ``PILOTSIM_PATH`` (``os.pathsep``-separated), which
   may hold ``models/`` and ``cases/`` sub-folders or the files directly;
3. the top-level ``models/`` / ``cases/`` folders of a pilotsim source checkout: the checkout
   that holds the current directory (a folder at or above it with a ``pyproject.toml`` of the
   project ``pilotsim``), then the checkout the package runs from (editable install);
4. the copies shipped inside the installed package (``pilotsim/shipped/{models,cases}``).

So an edited ``cases/collective_left_p50.yaml`` of a checkout is the one used there, also after a
non-editable ``pip install .``. :func:`origin` says which of these a file came from;
:func:`report_resolved` tells the command line which file a bare name resolved to.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
_SUFFIXES = ("", ".yaml", ".yml", ".toml")
_PROJECT_RE = re.compile(r'^\s*name\s*=\s*["\']pilotsim["\']\s*$', re.MULTILINE)

#: callable(str) that the CLI sets to print which file a bare name resolved to (None: silent)
reporter = None
_reported: set = set()


def _is_checkout(folder: Path) -> bool:
    p = folder / "pyproject.toml"
    try:
        return p.is_file() and bool(_PROJECT_RE.search(p.read_text(encoding="utf-8", errors="replace")))
    except OSError:
        return False


def checkout_roots() -> list[Path]:
    """pilotsim source checkouts searched (step 3): the one holding the current directory, then
    the one of the running package (when it is not installed into site-packages)."""
    roots: list[Path] = []
    cwd = Path.cwd().resolve()
    for folder in (cwd, *cwd.parents):
        if _is_checkout(folder):
            roots.append(folder)
            break
    pkg_root = PACKAGE_DIR.parent
    if (pkg_root / "pyproject.toml").exists() and pkg_root not in roots:
        roots.append(pkg_root)
    return roots


def shipped_dirs(kind: str) -> list[Path]:
    """Folders searched for ``kind`` in ('models', 'cases'), in order."""
    dirs: list[Path] = []
    for p in os.environ.get("PILOTSIM_PATH", "").split(os.pathsep):
        if p:
            dirs += [Path(p) / kind, Path(p)]
    dirs += [root / kind for root in checkout_roots()]
    dirs.append(PACKAGE_DIR / "shipped" / kind)
    out: list[Path] = []
    for d in dirs:
        if d.is_dir() and d.resolve() not in out:
            out.append(d.resolve())
    return out


def is_bare_name(name) -> bool:
    name = str(name)
    return not ("/" in name or os.sep in name or name.endswith((".yaml", ".yml", ".toml")))


def resolve(name: str | os.PathLike, kind: str, relative_to: Path | None = None) -> Path | None:
    """Return the file for ``name`` or ``None`` when it cannot be found."""
    name = str(name)
    if not is_bare_name(name):
        bases = ([relative_to] if relative_to else []) + [Path.cwd()]
        for base in bases:
            p = Path(name) if Path(name).is_absolute() else base / name
            if p.is_file():
                return p.resolve()
        return None
    for d in shipped_dirs(kind):
        for suf in _SUFFIXES:
            p = d / (name + suf)
            if p.is_file():
                return p.resolve()
    return None


def origin(path: Path) -> str:
    """Which step of the resolution rule ``path`` belongs to, in words."""
    path = Path(path).resolve()
    for p in os.environ.get("PILOTSIM_PATH", "").split(os.pathsep):
        if p and Path(p).resolve() in path.parents:
            return "PILOTSIM_PATH"
    if (PACKAGE_DIR / "shipped") in path.parents:
        return "shipped with the installed package"
    for root in checkout_roots():
        if root in path.parents:
            return f"checkout {root}"
    return "file"


def report_resolved(name, kind: str, path: Path) -> None:
    """Tell :data:`reporter` (the CLI) once per process which file the bare ``name`` resolved to."""
    if reporter is None or not is_bare_name(name) or (kind, str(path)) in _reported:
        return
    _reported.add((kind, str(path)))
    reporter(f"{kind[:-1]} '{name}': {path} ({origin(path)})")


def list_shipped(kind: str) -> dict[str, Path]:
    """Names of shipped files of ``kind`` -> path (first folder wins)."""
    out: dict[str, Path] = {}
    for d in shipped_dirs(kind):
        for p in sorted(d.glob("*.y*ml")) + sorted(d.glob("*.toml")):
            out.setdefault(p.stem, p)
    return out
