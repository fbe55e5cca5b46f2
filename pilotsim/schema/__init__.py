"""Shared helpers for the strict pydantic schemas of case and model files.

Files are read raw (YAML or TOML -> dict), ``--set`` overrides are applied to that dict, and the
result is validated once. Validation errors become ONE line naming the file, the key path, what
was received and what was expected, with a "did you mean" for unknown keys.
"""
from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from pilotsim.errors import CaseError


#: general bound on the magnitude of every float of a case, model or grid file where the
#: schema states no physical one: a bound of representation, not of physics. The largest value
#: in a shipped file is 2.13e6 (a torso joint stiffness, N/m); 1e12 leaves six orders of magnitude
#: and keeps products and squares of two such values far from float overflow (1.8e308), which
#: is what a value like 1e308 caused (K = inf stored as an "unstable" setting)
MAX_ABS_FLOAT = 1e12


def _first_too_large(value):
    """(item path, value) of the first float with ``|x| > MAX_ABS_FLOAT`` inside ``value``
    (lists, tuples and dicts searched; sub-models validate themselves), or None."""
    stack = [(value, "")]
    while stack:
        x, where = stack.pop()
        if isinstance(x, float):
            if abs(x) > MAX_ABS_FLOAT:
                return where, x
        elif isinstance(x, (list, tuple)):
            stack += [(y, f"{where}[{i}]") for i, y in reversed(list(enumerate(x)))]
        elif isinstance(x, dict):
            stack += [(y, f"{where}[{k!r}]") for k, y in reversed(list(x.items()))]
    return None


class Strict(BaseModel):
    """Base of every schema model: unknown keys rejected, frozen after validation, NaN/inf
    refused, and every float within +-:data:`MAX_ABS_FLOAT` (fields with a stated physical
    bound check it themselves, with their own message)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=False, allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _general_float_bound(cls, v):
        bad = _first_too_large(v)
        if bad is not None:
            where, x = bad
            raise ValueError(f"{'item ' + where + ': ' if where else ''}|value| {abs(x):.3g} exceeds the general "
                             f"bound {MAX_ABS_FLOAT:g} on numbers (pilotsim.schema.MAX_ABS_FLOAT)")
        return v


#: largest case/model/grid file read [bytes] (the largest shipped model is ~40 kB)
MAX_FILE_BYTES = 1_000_000
#: deepest nesting of mappings/lists accepted in an input file (shipped files: <= 6)
MAX_DEPTH = 64


class InputError(ValueError):
    """A structural problem of an input text (alias, duplicate key, too deep); ``read_raw`` and
    ``apply_overrides`` turn it into the caller's one-line error."""


def _strict_loader(base):
    """A loader class on ``base`` that rejects YAML aliases (so an alias bomb is never
    expanded) and duplicate mapping keys (instead of silently keeping the last one)."""

    class _Strict(base):
        def construct_object(self, node, deep=False):
            if node in self.constructed_objects:   # a node met a second time: an alias (*name)
                raise InputError(f"line {node.start_mark.line + 1}: the value anchored there (&name) is used "
                                 f"again by an alias (*name); aliases and merge keys (<<) are not "
                                 f"supported, write the values out")
            return super().construct_object(node, deep=deep)

        def construct_mapping(self, node, deep=False):
            if isinstance(node, yaml.MappingNode):
                self.flatten_mapping(node)
                seen = {}
                for key_node, _ in node.value:
                    if not isinstance(key_node, yaml.ScalarNode):
                        continue   # a complex key: no duplicate check (pydantic rejects it anyway)
                    k = key_node.value
                    if k in seen:
                        raise InputError(f"line {key_node.start_mark.line + 1}: duplicate key "
                                         f"{_short_repr(k)} (first at line {seen[k]})")
                    seen[k] = key_node.start_mark.line + 1
            return super().construct_mapping(node, deep=deep)

    return _Strict


_PyLoader = _strict_loader(yaml.SafeLoader)
_CLoader = _strict_loader(yaml.CSafeLoader) if getattr(yaml, "__with_libyaml__", False) else None


def _short_repr(value, width: int = 60) -> str:
    """``repr`` of ``value`` cut to ``width`` characters without formatting the whole of a big
    value (reprlib limits every level), always one line."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring = r.maxother = width
    r.maxlist = r.maxtuple = r.maxdict = r.maxset = 6
    r.maxlevel = 3
    text = " ".join(r.repr(value).split())
    return text if len(text) <= width else text[: width - 3] + "..."


def data_depth(data) -> int:
    """Nesting depth of dicts/lists in ``data`` (iterative: no recursion limit)."""
    best, stack = 0, [(data, 1)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, dict):
            children = node.values()
        elif isinstance(node, (list, tuple)):
            children = node
        else:
            continue
        best = max(best, d)
        if best > MAX_DEPTH:
            return best
        stack += [(c, d + 1) for c in children]
    return best


def yaml_load(text: str):
    """YAML text -> data with the strict loader (aliases and duplicate keys rejected, with
    :class:`InputError`), using libyaml's parser when PyYAML has it (the same SafeLoader
    constructors and resolvers; ~10x faster: the model files are read at every full-pilot
    iteration). A text libyaml rejects is re-read by the pure-Python loader, so that errors carry
    its messages (except for too deep nesting, which libyaml reports itself).

    A scalar the safe constructors cannot convert (``!!float abc``, ``!!int x``, a date-like
    ``2020-13-45``) raises ``yaml.YAMLError`` like any other invalid YAML (the constructors raise
    a bare ValueError, which used to escape as a traceback): a file with it is refused with one
    line, a ``--set`` value with it is taken as a string (:func:`apply_overrides`)."""
    try:
        if _CLoader is not None:
            try:
                return yaml.load(text, Loader=_CLoader)  # noqa: S506 - a safe loader
            except yaml.YAMLError as exc:
                if "nesting depth" in str(exc):
                    raise InputError(f"nested deeper than {MAX_DEPTH} levels") from None
        try:
            return yaml.load(text, Loader=_PyLoader)  # noqa: S506 - a safe loader
        except RecursionError:
            raise InputError(f"nested deeper than {MAX_DEPTH} levels") from None
    except InputError:
        raise
    except (ValueError, TypeError, OverflowError) as exc:
        raise yaml.constructor.ConstructorError(
            None, None, f"a value cannot be converted to its YAML type ({_short_repr(str(exc))}); "
                        f"quote it to make it a string") from None


def read_raw(path: Path, error=CaseError) -> dict[str, Any]:
    """Read a YAML or TOML file into a plain dict; every problem is ONE line of ``error``: not a
    file, unreadable (OS error), larger than :data:`MAX_FILE_BYTES`, not UTF-8, not valid
    YAML/TOML, aliases, duplicate keys, deeper than :data:`MAX_DEPTH`, not a mapping."""
    path = Path(path)
    kind = "TOML" if path.suffix == ".toml" else "YAML"
    try:
        if not path.is_file():
            raise error(f"{path}: file not found" + (" (it is a folder)" if path.is_dir() else ""))
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise error(f"{path}: file of {size} bytes; expected at most {MAX_FILE_BYTES} bytes "
                        f"(pilotsim.schema.MAX_FILE_BYTES)")
        with open(path, "rb") as fh:
            blob = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read the file ({exc.strerror or type(exc).__name__})") from None
    if len(blob) > MAX_FILE_BYTES:
        raise error(f"{path}: larger than {MAX_FILE_BYTES} bytes (pilotsim.schema.MAX_FILE_BYTES)")
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}: 0x{blob[exc.start]:02x}); "
                    f"expected a UTF-8 {kind} file") from None
    if "\x00" in text:
        raise error(f"{path}: contains NUL bytes (a binary file?); expected a UTF-8 {kind} file")
    try:
        data = tomllib.loads(text) if kind == "TOML" else yaml_load(text)
    except InputError as exc:
        raise error(f"{path}: not accepted {kind}: {exc}") from None
    except RecursionError:
        raise error(f"{path}: not accepted {kind}: nested deeper than {MAX_DEPTH} levels") from None
    except (yaml.YAMLError, tomllib.TOMLDecodeError) as exc:
        first = str(exc).strip().splitlines()
        msg = " ".join(s.strip() for s in first[:3])
        raise error(f"{path}: not valid {kind}: {msg[:200]}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise error(f"{path}: expected a mapping of keys at the top level, got {type(data).__name__}")
    if data_depth(data) > MAX_DEPTH:
        raise error(f"{path}: not accepted {kind}: nested deeper than {MAX_DEPTH} levels")
    return data


def _union_models(ann) -> list:
    import typing

    out = []
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    for a in typing.get_args(ann):
        out += _union_models(a)
    return out


def _tag_of(cls) -> str | None:
    """The discriminator value of a tagged-union member (its Literal ``kind``/``type`` field)."""
    import typing

    for key in ("kind", "type"):
        f = getattr(cls, "model_fields", {}).get(key)
        if f is not None and typing.get_origin(f.annotation) is typing.Literal:
            args = typing.get_args(f.annotation)
            if len(args) == 1:
                return args[0]
    return None


def _walk(model_cls, loc: tuple):
    """Resolve ``loc`` through the schema: (clean loc without union tags, class at the parent)."""
    cls: Any = model_cls
    clean = []
    pending_union: list = []
    for i, part in enumerate(loc):
        if pending_union:
            match = [m for m in pending_union if _tag_of(m) == part]
            pending_union = []
            if match:
                cls = match[0]
                continue
        clean.append(part)
        if i == len(loc) - 1 or isinstance(part, int) or cls is None:
            continue
        fields = getattr(cls, "model_fields", None)
        if not fields or part not in fields:
            cls = None
            continue
        models = _union_models(fields[part].annotation)
        if len(models) > 1 and all(_tag_of(m) for m in models):
            pending_union = models
            cls = models[0]
        else:
            cls = models[0] if models else None
    return tuple(clean), cls


def _fields_at(model_cls: type[BaseModel], loc: tuple) -> list[str]:
    """Field names valid at the parent of ``loc`` (best effort, for did-you-mean)."""
    _, cls = _walk(model_cls, loc)
    fields = getattr(cls, "model_fields", None) if cls is not None else None
    return list(fields) if fields else []


def _first_model(ann):
    import typing

    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in typing.get_args(ann):
        m = _first_model(a)
        if m is not None:
            return m
    return None


def _loc_str(loc: tuple) -> str:
    out = ""
    for p in loc:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out or "<top level>"


def _named_item(data, loc: tuple) -> tuple[str, str] | None:
    """(its key, its ``name``) of the innermost named list item on ``loc`` in the input ``data``
    (e.g. ('muscles[3]', 'biceps') for muscles[3].hill.Lopt_m), or None."""
    name, cur, path = None, data, ()
    for p in loc:
        try:
            cur = cur[p]
        except (KeyError, IndexError, TypeError):
            break
        path += (p,)
        if isinstance(p, int) and isinstance(cur, dict) and isinstance(cur.get("name"), str):
            name = (_loc_str(path), cur["name"])
    return name


def format_validation_error(exc: ValidationError, source: str, model_cls: type[BaseModel], data=None) -> str:
    """The first error of ``exc`` as one line: ``source: key: problem (got ...)``; with the input
    ``data``, a key inside a named list item also names it (``...(got -1; muscles[0] is 'biceps')``)."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    valid = _fields_at(model_cls, loc)
    loc, _ = _walk(model_cls, loc)  # drop discriminator tags pydantic inserts (e.g. 'collective')
    key = _loc_str(loc)
    item = _named_item(data, loc) if data is not None else None
    named = f"; {item[0]} is '{item[1]}'" if item is not None else ""
    typ = err["type"]
    if typ == "extra_forbidden":
        hint = difflib.get_close_matches(str(loc[-1]), valid, n=1)
        msg = f"{source}: unknown key '{key}'"
        if hint:
            msg += f"; did you mean '{hint[0]}'?"
        elif valid:
            msg += f"; expected one of: {', '.join(valid)}"
        return msg + (f" ({named[2:]})" if named else "")
    if typ == "missing":
        return f"{source}: missing required key '{key}'" + (f" ({named[2:]})" if named else "")
    got_s = _short_repr(err.get("input"))
    text = " ".join(err["msg"].replace("Value error, ", "").split())
    if len(text) > 300:
        text = text[:297] + "..."
    return f"{source}: {key}: {text} (got {got_s}{named})"


def validate(model_cls: type[BaseModel], data: dict, source: str, error=CaseError):
    try:
        return model_cls.model_validate(data)
    except ValidationError as exc:
        raise error(format_validation_error(exc, source, model_cls, data)) from None
    except RecursionError:
        raise error(f"{source}: nested deeper than the schema allows") from None


def apply_overrides(data: dict, overrides: list[str] | tuple[str, ...], source: str = "--set",
                    error=CaseError) -> dict:
    """Apply ``a.b.c=value`` overrides (value parsed as YAML) to a nested dict, in place."""
    for item in overrides:
        if "=" not in item:
            raise error(f"{source} {item!r}: expected KEY.PATH=VALUE")
        key, value = item.split("=", 1)
        if len(item) > 10_000:
            raise error(f"{source} {key.strip()[:60]}: value of {len(value)} characters; expected at most 10000")
        try:
            val = yaml_load(value)
        except InputError as exc:
            raise error(f"{source} {key.strip()}: {exc}") from None
        except yaml.YAMLError:
            val = value
        if data_depth(val) > MAX_DEPTH:
            raise error(f"{source} {key.strip()}: nested deeper than {MAX_DEPTH} levels")
        parts = key.strip().split(".")
        if not all(parts):
            raise error(f"{source} {item[:60]!r}: expected KEY.PATH=VALUE with non-empty key parts")
        node = data
        for p in parts[:-1]:
            if p not in node or node[p] is None:
                node[p] = {}
            if not isinstance(node[p], dict):
                raise error(f"{source} {key}: '{p}' is not a section (got {_short_repr(node[p])})")
            node = node[p]
        node[parts[-1]] = val
    return data
