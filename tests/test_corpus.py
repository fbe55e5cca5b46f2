"""A generated corpus of malformed inputs and CLI calls (issue 19.4), run in-process with click's
CliRunner. Every entry must give: the expected exit code, ONE line on the output starting with
"Error:", the file (or option) and the key named, no traceback, and nothing written in the
working folder.

``python tests/test_corpus.py`` runs the corpus outside pytest and prints the counts by class
(the numbers in docs/reliability.md).
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "cases" / "collective_left_p50.yaml"
TWO = ROOT / "cases" / "full_pilot_two_arms.yaml"
NAN, INF = float("nan"), float("inf")


@dataclass
class Entry:
    id: str
    cls: str                                     #: class of the fault (for the counts)
    args: list[str]                              #: CLI arguments ("{dir}" = the working folder)
    files: dict[str, bytes] = field(default_factory=dict)   #: files written before the call
    named: list[str] = field(default_factory=list)          #: strings the error line must hold
    code: int = 2


def _yaml(data) -> bytes:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True).encode()


def _set(data: dict, key: str, value):
    node = data
    parts = key.split(".")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return data


#: (key, bad values, key expected in the message (None: the key itself))
BAD_VALUES = [
    ("inceptor.position_pct", [150, -1, NAN, INF, "x"], None),
    ("inceptor.mass_kg", [-1, 0, NAN], None),
    ("inceptor.length_m", [0, 10, INF], None),
    ("inceptor.stiffness_n_m_rad", [-1, INF], None),
    ("inceptor.damping_n_m_s_rad", [-1, NAN], None),
    ("inceptor.spring_neutral_pct", [101], None),
    ("inceptor.travel_deg", [[15, -10], [1], [NAN, 1]], None),
    ("inceptor.pivot_m", [[0, 0], [0, INF, 0]], None),
    ("pilot.stature_m", [0.5, 3, NAN], None),
    ("pilot.body_mass_kg", [-1, INF], None),
    ("pilot.strength_percentile", [0, 100, NAN], None),
    ("pilot.sex", ["x"], None),
    ("reflex.kp", [-1, NAN, INF], None),
    ("reflex.kd", [-1], None),
    ("reflex.delay_s", [-0.1, 1, NAN], None),
    ("reflex.scale", [{"forearm": [-1, 1]}], None),
    ("impedance.positions_pct", [[150], [-5], [], [NAN]], None),
    ("impedance.band_hz", [[10, 1], [0, 5], [1, INF]], None),
    ("impedance.n_freq", [1, 10 ** 6], None),
    ("impedance.kp_values", [[-1]], None),
    ("sweep.freqs_hz", [[0], [-1], [], [NAN]], None),
    ("sweep.duration_s", [INF, 0], None),
    ("sweep.dt_s", [0, 1], None),
    ("sweep.settle_s", [-1, 50], "sweep"),
    ("sweep.workers", [-1], None),
    ("multisine.band_hz", [[5, 1]], None),
    ("multisine.duration_s", [NAN], None),
    ("compare.band_hz", [[8, 1]], None),
    ("shoulder_position_m", [[0, 0], [0, NAN, 0], "x"], None),
    ("gravity_m_s2", [[0, 0, INF]], None),
    ("default_activation", [2, -1], None),
    ("muscle_activation", [{"x": 2}], None),
    ("activation.min_activation", [1, -0.1], None),
    ("activation.weights", [{"biceps": -1}], None),
    ("name", ["../../x", "a/b", "", ".x"], None),
    ("side", ["up"], None),
    ("inceptor.kind", ["stick"], "inceptor"),
]
#: beyond the general bound on numbers (pilotsim.schema.MAX_ABS_FLOAT = 1e12): (key, value)
BOUND_VALUES = [("inceptor.stiffness_n_m_rad", 1e308), ("reflex.kd", 1e13), ("gravity_m_s2", [0, 0, -1e20]),
                ("activation.weights", {"Biceps": 1e15})]

#: misspelt keys: (key path, expected text)
TYPOS = [("inceptor.positon_pct", "did you mean 'position_pct'"), ("reflx", "did you mean 'reflex'"),
         ("sweep.freq_hz", "did you mean 'freqs_hz'"), ("pilot.stature", "did you mean 'stature_m'"),
         ("impedance.positions", "did you mean 'positions_pct'")]


def corpus() -> list[Entry]:
    base = yaml.safe_load(ARM.read_text())
    arm_text = ARM.read_bytes()
    out: list[Entry] = []
    imp = ["impedance", "case.yaml", "--position", "50", "--kp", "0", "--kd", "0", "--no-intrinsic"]
    # 1. bad values in a case file
    for key, values, shown in BAD_VALUES:
        for i, v in enumerate(values):
            d = _set(copy.deepcopy(base), key, v)
            out.append(Entry(f"value-{key}-{i}", "value (range, NaN/inf, type)", imp,
                             {"case.yaml": _yaml(d)}, ["case.yaml", shown or key]))
    for key, v in BOUND_VALUES:
        d = _set(copy.deepcopy(base), key, v)
        out.append(Entry(f"bound-{key}", "value (range, NaN/inf, type)", imp, {"case.yaml": _yaml(d)},
                         ["case.yaml", key, "general bound"]))
    # 2. the same values by --set: the message names --set and the key
    for key, values, shown in BAD_VALUES[:12]:
        v = values[0]
        text = yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()
        out.append(Entry(f"set-{key}", "--set value", ["impedance", str(ARM), "--set", f"{key}={text}"],
                         {}, ["--set", shown or key]))
    # 3. misspelt keys
    for key, hint in TYPOS:
        d = copy.deepcopy(base)
        leaf = key.split(".")
        if len(leaf) == 1:
            d[key] = d.pop("reflex", {})
        else:
            d.setdefault(leaf[0], {})[leaf[1]] = 1
        out.append(Entry(f"typo-{key}", "unknown key", imp, {"case.yaml": _yaml(d)}, ["case.yaml", hint]))
    # 4. file structure
    deep = lambda n: ("name: x\ndescription: " + "[" * n + "]" * n + "\n").encode()   # noqa: E731
    bomb = ["a0: &a0 [" + ",".join(["lol"] * 9) + "]"] + \
        [f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)] + ["name: *a8"]
    structure = {
        "non-utf8": (arm_text + b"\ndescription: \xff\xfe\n", "not UTF-8"),
        "latin1": ("name: caf\u00e9\n".encode("latin-1"), "not UTF-8"),
        "utf16": ("name: x\n".encode("utf-16"), "not UTF-8"),
        "nul-bytes": (b"name: x\x00\x00", "NUL"),
        "binary": (bytes(range(256)) * 4, "not UTF-8"),
        "too-big": (arm_text + b"\n#" + b"x" * 1_100_000, "bytes"),
        "deep-100": (deep(100), "nested deeper"),
        "deep-5000": (deep(5000), "nested deeper"),
        "deep-20000": (deep(20000), "nested deeper"),
        "deep-block": ("".join(" " * i + "k:\n" for i in range(80)).encode(), "nested deeper"),
        "alias-bomb": ("\n".join(bomb).encode(), "alias"),
        "alias-plain": (arm_text + b"\nx: &v 1\ny: *v\n", "alias"),
        "merge-key": (arm_text + b"\nx: &p {backrest: false}\nseat:\n  <<: *p\n", "alias"),
        "dup-top": (arm_text + b"\nname: again\n", "duplicate key 'name'"),
        "dup-nested": (b"name: a\nreflex:\n  kp: 1\n  kp: 2\n", "duplicate key 'kp'"),
        "top-list": (b"- 1\n- 2\n", "expected a mapping"),
        "top-scalar": (b"just text\n", "expected a mapping"),
        "empty": (b"", "missing required key"),
        "bad-yaml-bracket": (b"name: [1, 2\n", "not valid YAML"),
        "bad-yaml-tab": (b"name: x\n\tmodel: y\n", "not valid YAML"),
        "bad-yaml-indent": (b"a:\n  b: 1\n c: 2\n", "not valid YAML"),
        "control-char": (b"name: x\x07\n", "not valid YAML"),
        "float-tag": (b"name: x\nmodel: !!float abc\n", "not valid YAML"),       # was a traceback
        "int-tag": (b"name: x\nmodel: !!int x\n", "not valid YAML"),
        "bad-date": (b"name: x\nmodel: 2020-13-45\n", "not valid YAML"),
    }
    for k, (blob, text) in structure.items():
        out.append(Entry(f"file-{k}", "file structure", imp, {"case.yaml": blob}, ["case.yaml", text]))
    toml = {"toml-bad": (b"name = \n", "not valid TOML"), "toml-nan": (b"name = 'x'\nmodel = 'm'\n"
            b"shoulder_position_m = [0.0, nan, 0.0]\n", "shoulder_position_m"),
            "toml-dup": (b"name = 'a'\nname = 'b'\n", "not valid TOML")}
    for k, (blob, text) in toml.items():
        out.append(Entry(f"file-{k}", "file structure",
                         ["impedance", "case.toml"], {"case.toml": blob}, ["case.toml", text]))
    out.append(Entry("file-missing", "file structure", ["impedance", "nope.yaml"], {}, ["nope.yaml", "not found"]))
    # 5. cross-field checks on the model
    cross = [
        ("muscle_activation", {"no_such_muscle": 0.2}, "muscle_activation: unknown muscle 'no_such_muscle'"),
        ("activation.weights", {"no_such_muscle": 2.0}, "activation.weights: unknown muscle or group"),
        ("activation.tlam_weights", {"no_such": 1.0}, "activation.tlam_weights: unknown muscle or group"),
        ("reflex.scale", {"no_such": [1, 1]}, "reflex.scale: unknown muscle or group"),
        ("posture", {"levels": "all"}, "posture: the model"),
        ("model", "no_such_model", "no_such_model"),
    ]
    for key, v, text in cross:
        d = _set(copy.deepcopy(base), key, v)
        out.append(Entry(f"cross-{key}", "cross-field", imp, {"case.yaml": _yaml(d)}, [text]))
    two = yaml.safe_load(TWO.read_text())
    two["extra_inceptors"] = []
    out.append(Entry("cross-second-hand", "cross-field", ["impedance", "case.yaml", "--position", "50"],
                     {"case.yaml": _yaml(two)}, ["case.yaml", "extra_inceptors", "hand 'right'"]))
    # 6. CLI options
    c = str(ARM)
    opts = [
        (["sweep", c, "--freqs", "1:8:0"], "--freqs"), (["sweep", c, "--freqs", "8:1:0.5"], "--freqs"),
        (["sweep", c, "--freqs", "-1,2"], "--freqs"), (["sweep", c, "--freqs", "1:inf:1"], "--freqs"),
        (["sweep", c, "--workers", "-1"], "--workers"), (["sweep", c, "--position", "150"], "--position"),
        (["sweep", c, "--amplitude", "inf"], "--amplitude"), (["sweep", c, "--amplitude", "0"], "--amplitude"),
        (["impedance", c, "--position", "90:10:10"], "--position"), (["impedance", c, "--position", "1:5:0"],
                                                                     "--position"),
        (["impedance", c, "--position", "10,150"], "--position"), (["impedance", c, "--kp", "nan"], "--kp"),
        (["impedance", c, "--kp", "0:inf:1"], "--kp"), (["impedance", c, "--kp", "0:2:0.5:1"], "--kp"),
        (["impedance", c, "--kd", "-1"], "--kd"), (["impedance", c, "--tlam", "x"], "--tlam"),
        (["impedance", c, "--delay", "nan"], "--delay"), (["impedance", c, "--delay", "-1"], "--delay"),
        (["impedance", c, "--position", "0:100:1e-9"], "--position"),
        (["inverse", c, "--path", "10:90:0"], "--path"), (["inverse", c, "--path", "10:190:4"], "--path"),
        (["inverse", c, "--path", "10:90:inf"], "--path"), (["inverse", c, "--path", "a:b"], "--path"),
        (["inverse", c, "--path", "10:90:4", "--rate", "0"], "--rate"),
        (["inverse", c, "--path", "10:90:1e9"], "--path"), (["inverse", c, "--position", "10:90:0"], "--position"),
        (["multisine", c, "--rms", "-1"], "--rms"), (["multisine", c, "--duration", "inf"], "--duration"),
        (["multisine", c, "--position", "nan"], "--position"), (["report", c, "--workers", "-1"], "--workers"),
        (["refs", "mayo-meso", "--freq", "nan"], "--freq"), (["refs", "mayo-meso", "--lever-length", "-1"],
                                                            "--lever-length"),
        (["batch", c, "--workers", "-1"], "--workers"), (["impedance", c, "--set", "noequals"], "--set"),
        (["impedance", c, "--set", "reflex..kp=1"], "--set"), (["impedance", c, "--set", "nokey=1"], "nokey"),
        (["impedance", c, "--set", "description=[&a x, *a]"], "--set"),
        (["impedance", c, "--set", "reflex.kp.x=1"], "--set"), (["sweep"], "CASE"),
        (["impedance", c, "--set", "reflex.kp=!!float abc"], "--set reflex.kp"),   # YAML cannot: a string
        (["impedance", c, "--set", "reflex.kp=2020-13-45"], "--set reflex.kp"),
        (["impedance", c, "--set", "reflex.kp=[1,"], "--set reflex.kp"),
        (["impedance", c, "--no-such-option"], "--no-such-option"),
    ]
    for i, (args, opt) in enumerate(opts):
        out.append(Entry(f"cli-{args[0]}-{i}", "CLI option", args, {}, [opt]))
    # 7. grid files
    g = {"base": str(ARM), "grid": {"reflex.kp": [0.0, 0.8]}}
    grids = {
        "self-base": ({"base": "grid.yaml"}, "is this grid file itself"),
        "grid-base": ({"base": "other.yaml"}, "is a grid file"),
        "name-slash": ({**g, "name": "../x"}, "name"),
        "huge": ({**g, "grid": {k: list(range(40)) for k in ("reflex.kp", "reflex.kd", "pilot.age_yr",
                                                              "inceptor.position_pct", "reflex.delay_s")}},
                 "expected at most"),
        "unknown-key": ({**g, "grid": {"reflex.kpp": [1]}}, "reflex.kpp"),
        "zip-lengths": ({**g, "zip": {"reflex.kd": [1, 2], "pilot.age_yr": [30]}}, "equal lengths"),
        "empty-list": ({**g, "grid": {"reflex.kp": []}}, "empty list"),
        "grid-typo": ({**g, "gird": {}}, "did you mean 'grid'"),
    }
    for k, (d, text) in grids.items():
        files = {"grid.yaml": _yaml(d)}
        if k == "grid-base":
            files["other.yaml"] = _yaml({"base": str(ARM)})
        out.append(Entry(f"grid-{k}", "grid file", ["batch", "grid.yaml", "--dry-run", "--out", "{dir}/o"],
                         files, ["grid.yaml", text]))
    # 8. output locations that cannot be written
    out.append(Entry("os-out-under-file", "output location", ["impedance", c, "--out", "afile/r.h5"],
                     {"afile": b""}, ["afile", "expected a folder"]))
    out.append(Entry("os-outdir-file", "output location", ["impedance", c, "--set", "output.dir=afile"],
                     {"afile": b""}, ["afile", "expected a folder"]))
    out.append(Entry("os-out-folder", "output location", ["sweep", c, "--out", "adir"],
                     {"adir/keep": b""}, ["adir", "is a directory"]))
    out.append(Entry("os-batch-out-file", "output location", ["batch", c, "--out", "afile"],
                     {"afile": b""}, ["afile", "expected a folder"]))
    return out


ENTRIES = corpus()


def run_entry(e: Entry, folder: Path):
    """Run one entry in ``folder``; returns (exit code, output lines, files written)."""
    from click.testing import CliRunner

    from pilotsim.cli import main

    for name, blob in e.files.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(blob)
    before = {p: p.stat().st_mtime_ns for p in folder.rglob("*")}
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        r = CliRunner().invoke(main, [a.replace("{dir}", str(folder)) for a in e.args])
    finally:
        os.chdir(cwd)
    after = {p: p.stat().st_mtime_ns for p in folder.rglob("*")}
    written = sorted(str(p.relative_to(folder)) for p in after if before.get(p) != after[p])
    # the CLI's informational 'using <kind> ...' lines (which file a bare name resolved to, on
    # stderr, issue 16) are not part of the error
    lines = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("using ")]
    return r.exit_code, lines, written, r


def check_entry(e: Entry, code, lines, written, r) -> list[str]:
    """What is wrong with the outcome of ``e`` (empty: as promised)."""
    bad = []
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        bad.append(f"exception {type(r.exception).__name__}: {r.exception}")
    if code != e.code:
        bad.append(f"exit code {code}, expected {e.code}")
    if len(lines) != 1 or not lines[0].startswith("Error: "):
        bad.append(f"{len(lines)} lines: {lines[:3]}")
    text = " ".join(lines)
    if "Traceback" in text:
        bad.append("traceback")
    for s in e.named:
        if s not in text:
            bad.append(f"{s!r} not named")
    if written:
        bad.append(f"wrote {written}")
    return bad


def test_corpus_is_large_enough():
    assert len(ENTRIES) >= 100
    assert len({e.id for e in ENTRIES}) == len(ENTRIES), "entry ids must be unique"


@pytest.mark.parametrize("e", ENTRIES, ids=[e.id for e in ENTRIES])
def test_corpus_entry(e, tmp_path):
    code, lines, written, r = run_entry(e, tmp_path)
    problems = check_entry(e, code, lines, written, r)
    assert not problems, f"{e.id}: {problems}; output: {lines[:3]}"


if __name__ == "__main__":   # the counts of docs/reliability.md
    import collections
    import tempfile
    import time

    by_cls, fails = collections.Counter(), collections.Counter()
    t0 = time.perf_counter()
    for e in ENTRIES:
        with tempfile.TemporaryDirectory() as d:
            problems = check_entry(e, *run_entry(e, Path(d)))
        by_cls[e.cls] += 1
        if problems:
            fails[e.cls] += 1
            print(f"FAIL {e.id}: {problems}")
    for k in by_cls:
        print(f"{k}: {by_cls[k] - fails[k]}/{by_cls[k]} as promised")
    print(f"total: {sum(by_cls.values()) - sum(fails.values())}/{sum(by_cls.values())} in "
          f"{time.perf_counter() - t0:.1f} s")
