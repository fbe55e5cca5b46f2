"""Motion-capture and EMG recordings: C3D (ezc3d) and CSV with units in the header.

A :class:`Recording` holds markers (positions in metres, seat/lab frame of the file) and analog
channels (EMG in volts, forces ...) on their own time bases. Reading never guesses: the marker
unit comes from the C3D ``POINT:UNITS`` parameter (mm, cm or m), channel names and units from
``ANALOG:LABELS``/``ANALOG:UNITS``; a CSV gives every column as ``name [unit]`` and a ``time [s]``
column (the style ``pilotsim export`` writes); marker columns are ``<name>_x [m]`` etc.
Missing samples (C3D residual < 0, NaN) stay NaN.
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pilotsim.errors import DataError

_LENGTH = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_HEADER = re.compile(r"^\s*(?P<name>.+?)\s*\[(?P<unit>[^\]]*)\]\s*$")


@dataclass
class Recording:
    path: Path
    marker_names: list[str]
    markers: np.ndarray            # (T, M, 3) [m]
    marker_rate_hz: float
    analog_names: list[str]
    analogs: np.ndarray            # (Ta, A)
    analog_rate_hz: float
    analog_units: list[str] = field(default_factory=list)
    first_time_s: float = 0.0

    @property
    def marker_times(self) -> np.ndarray:
        return self.first_time_s + np.arange(self.markers.shape[0]) / self.marker_rate_hz

    @property
    def analog_times(self) -> np.ndarray:
        return self.first_time_s + np.arange(self.analogs.shape[0]) / self.analog_rate_hz

    @property
    def duration_s(self) -> float:
        n = max(self.markers.shape[0] / max(self.marker_rate_hz, 1e-300) if self.markers.size else 0.0,
                self.analogs.shape[0] / max(self.analog_rate_hz, 1e-300) if self.analogs.size else 0.0)
        return float(n)

    def _find(self, names: list[str], name: str, what: str) -> int:
        if name in names:
            return names.index(name)
        # C3D labels often carry a subject prefix ('Subject:ACRO') or a sensor suffix ('Biceps.EMG4')
        hits = [i for i, n in enumerate(names) if n.split(":")[-1] == name or n.split(".")[0] == name]
        if len(hits) == 1:
            return hits[0]
        raise DataError(f"{self.path}: {what} '{name}' not in the recording "
                        f"({'ambiguous: ' + ', '.join(names[i] for i in hits) if hits else 'has: ' + ', '.join(names[:12])}"
                        f"{'' if hits or len(names) <= 12 else ', ...'})")

    def channel(self, name: str) -> np.ndarray:
        """One analog channel by its label (exact, or unique up to a prefix/suffix)."""
        return self.analogs[:, self._find(self.analog_names, name, "analog channel")]

    def marker(self, name: str) -> np.ndarray:
        """(T, 3) trajectory [m] of one marker."""
        return self.markers[:, self._find(self.marker_names, name, "marker")]


def read_recording(path) -> Recording:
    """A C3D or CSV recording (by suffix)."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"{p}: recording not found")
    if p.suffix.lower() == ".c3d":
        return read_c3d(p)
    if p.suffix.lower() == ".csv":
        return read_csv(p)
    raise DataError(f"{p}: unknown recording format '{p.suffix}' (expected .c3d or .csv)")


def read_c3d(path) -> Recording:
    """C3D by ezc3d: markers in metres (``POINT:UNITS``), analogs as stored (``ANALOG:UNITS``)."""
    import ezc3d

    p = Path(path)
    try:
        c = ezc3d.c3d(str(p))
    except Exception as exc:  # noqa: BLE001 - ezc3d raises RuntimeError/IOError with its own text
        raise DataError(f"{p}: not a readable C3D file ({str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__})") from None
    par = c["parameters"]
    pts = np.asarray(c["data"]["points"], float)          # (4, M, T)
    an = np.asarray(c["data"]["analogs"], float)          # (1, A, Ta)
    m_names = [str(s) for s in par["POINT"]["LABELS"]["value"]] if pts.shape[1] else []
    unit = str(par["POINT"].get("UNITS", {}).get("value", ["mm"])[0]).strip().lower() if pts.shape[1] else "m"
    if unit not in _LENGTH:
        raise DataError(f"{p}: POINT:UNITS '{unit}' is not a length unit pilotsim knows (mm, cm, m)")
    xyz = pts[:3].transpose(2, 1, 0) * _LENGTH[unit]      # (T, M, 3)
    if "residuals" in c["data"] and np.size(c["data"]["residuals"]):
        res = np.asarray(c["data"]["residuals"], float)[0].T   # (T, M)
        xyz[res < 0] = np.nan
    a_names = [str(s) for s in par["ANALOG"]["LABELS"]["value"]] if an.shape[1] else []
    a_units = [str(s) for s in par["ANALOG"].get("UNITS", {}).get("value", [])] if an.shape[1] else []
    rate_m = float(par["POINT"]["RATE"]["value"][0])
    rate_a = float(par["ANALOG"]["RATE"]["value"][0]) if an.shape[1] else 0.0
    first = int(c["header"]["points"]["first_frame"]) if "header" in c else 0
    return Recording(p, m_names, xyz, rate_m, a_names, an[0].T.copy(), rate_a,
                     a_units + [""] * (len(a_names) - len(a_units)), first / rate_m if rate_m > 0 else 0.0)


def read_csv(path) -> Recording:
    """CSV with a header of ``name [unit]`` columns and a ``time [s]`` column, one common time
    base. Columns ``<marker>_x/_y/_z [m|mm]`` are markers; every other column is an analog channel."""
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{p}: cannot read the CSV ({type(exc).__name__})") from None
    if len(rows) < 3:
        raise DataError(f"{p}: expected a header and at least two rows")
    cols = []
    for k, h in enumerate(rows[0]):
        m = _HEADER.match(h)
        if not m:
            raise DataError(f"{p}: column {k + 1} '{h}': expected 'name [unit]' (e.g. 'time [s]', 'Biceps [V]')")
        cols.append((m["name"], m["unit"].strip()))
    try:
        data = np.array([[float(x) if x.strip() else np.nan for x in r] for r in rows[1:] if r], float)
    except ValueError as exc:
        raise DataError(f"{p}: not a number in the data ({exc})") from None
    if data.shape[1] != len(cols):
        raise DataError(f"{p}: rows have {data.shape[1]} values, the header {len(cols)} columns")
    names = [c[0] for c in cols]
    if "time" not in names or cols[names.index("time")][1] != "s":
        raise DataError(f"{p}: expected a 'time [s]' column")
    t = data[:, names.index("time")]
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * max(dt.mean(), 1e-12) + 1e-9:
        raise DataError(f"{p}: time [s] must increase with a constant step")
    rate = 1.0 / float(dt.mean())
    mk: dict[str, list] = {}
    an_names, an_cols, an_units = [], [], []
    for k, (name, unit) in enumerate(cols):
        if name == "time":
            continue
        m = re.match(r"^(?P<m>.+)_(?P<ax>[xyz])$", name)
        if m and unit in _LENGTH:
            mk.setdefault(m["m"], [None, None, None])["xyz".index(m["ax"])] = data[:, k] * _LENGTH[unit]
        else:
            an_names.append(name)
            an_cols.append(data[:, k])
            an_units.append(unit)
    bad = [m for m, v in mk.items() if any(x is None for x in v)]
    if bad:
        raise DataError(f"{p}: marker '{bad[0]}' needs the three columns {bad[0]}_x, _y, _z")
    markers = np.stack([np.column_stack(v) for v in mk.values()], axis=1) if mk else np.zeros((len(t), 0, 3))
    analogs = np.column_stack(an_cols) if an_cols else np.zeros((len(t), 0))
    return Recording(p, list(mk), markers, rate, an_names, analogs, rate, an_units, float(t[0]))
