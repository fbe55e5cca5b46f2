"""pilotsim's public Python API: the CLI's stages as functions returning python-control objects.

Names follow the command line (``pilotsim check``, ``inverse``, ``impedance``, ``compare``,
``refs``, ``bounce``); everything is also available as ``pilotsim.<name>`` (loaded lazily, so
``import pilotsim`` stays light). Documented with a runnable example in ``docs/api.md``.

=====================  ====================================================================
``load_case``          a case by name or path, with ``key.path=value`` overrides
``check``              build the model and test that the grip is reachable (dict)
``inverse``            inverse chain (posture, torques, activations) at lever positions
``impedance``          J, K, R, f, zeta and the linear BDFT per setting (:class:`Impedance`)
``bdft``               the linear BDFT of one setting as a named ``control.StateSpace``
``reference``          a published pilot model as lever rotation per seat acceleration (TF)
``compare``            score a BDFT against references (``pilotsim.stages.compare``)
``critical_gearing``   the collective-bounce critical gearing of a pilot LTI with a vehicle
``read_bdft``          a result file's linear BDFT back as ``control.FrequencyResponseData``
``read_impedance``     a result file's impedance table back as an :class:`Impedance`
``pose``               the limb at given joint angles: lengths, moment arms (``pilotsim pose``)
=====================  ====================================================================
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

__all__ = ["load_case", "check", "inverse", "impedance", "Impedance", "bdft", "reference", "compare",
           "critical_gearing", "read_bdft", "read_impedance", "pose"]

#: signal names of the BDFT objects: seat vertical acceleration [m/s^2] -> inceptor rotation [rad]
BDFT_INPUT, BDFT_OUTPUT = "seat_acc_z", "lever_rotation"


def load_case(case, overrides=()):
    """A validated case (:class:`pilotsim.case.load.Case`) from a name or path and ``--set``-style
    overrides, e.g. ``load_case("collective_left_p50", ["reflex.kp=2"])``."""
    from pilotsim.case.load import Case, load_case as _load

    if isinstance(case, Case):
        if overrides:
            raise ValueError("load_case: overrides apply to a case name or path, not to a loaded Case")
        return case
    return _load(case, list(overrides))


def check(case, overrides=()) -> dict:
    """What ``pilotsim check`` tests: the model builds, and the grip is reachable at the case's
    lever position and at its impedance positions. Returns ``{'case', 'model', 'dof',
    'muscles', 'reachable': [(position_pct, IK residual [m] or None, message)]}``."""
    from pilotsim.backend.exudyn_backend import ExudynSystem
    from pilotsim.model.assembly import build_from_case
    from pilotsim.stages.inverse import grip_reachability, seat_fixed_limb

    c = load_case(case, overrides)
    model = build_from_case(c)
    dof = ExudynSystem(model).dof()["degreeOfFreedom"]
    reach = []
    if seat_fixed_limb(model):
        inc = c.spec.inceptor
        pos = sorted({float(inc.position_pct), *map(float, c.spec.impedance.positions_pct)}) \
            if inc.kind == "collective" else [None]
        reach = grip_reachability(c, pos)
    return {"case": c.name, "model": model.name, "dof": int(dof), "muscles": list(model.muscle_names),
            "reachable": reach}


def inverse(case, positions_pct=None, overrides=()):
    """Inverse chain at collective positions [% of travel] (default: the case's impedance
    positions): :class:`pilotsim.stages.inverse.InverseResult` (posture ``q``, joint angles
    ``theta``, torques, activations ``activation``, muscle forces) with one row per position."""
    from pilotsim.stages.equilibrium import model_at
    from pilotsim.stages.inverse import lever_path_angles, run_inverse

    c = load_case(case, overrides)
    model = model_at(c, None)
    pct = list(positions_pct) if positions_pct is not None else list(c.spec.impedance.positions_pct)
    return run_inverse(c, model, np.array([lever_path_angles(model, p) for p in pct]))


@dataclass
class Impedance:
    """The result of :func:`impedance`: one row per (position, Kp, Kd, TLAM) setting."""

    rows: list
    freqs_hz: np.ndarray
    case: object = None

    @property
    def labels(self) -> list[str]:
        return [f"{r.position_pct:g}% Kp={r.kp:g} Kd={r.kd:g}" + (f" TLAM={r.tlam:g}" if r.tlam else "")
                for r in self.rows]

    def table(self) -> list[dict]:
        """One dict per setting and inceptor axis: position_pct, kp, kd, axis, J_kg_m2, K_n_m_rad,
        R_n_m_s_rad, f_hz, zeta (NaN when K <= 0), stable."""
        out = []
        for r in self.rows:
            for i, n in enumerate(r.names):
                out.append({"position_pct": r.position_pct, "kp": r.kp, "kd": r.kd, "axis": n,
                            "J_kg_m2": float(r.J[i, i]), "K_n_m_rad": float(r.K[i, i]),
                            "R_n_m_s_rad": float(r.R[i, i]), "f_hz": float(r.f_hz[i]), "zeta": float(r.zeta[i]),
                            "stable": bool(r.stable)})
        return out

    def frd(self, setting: int = 0) -> ct.FrequencyResponseData:
        """The linear BDFT of one setting on the case's frequency grid, named by the setting."""
        return ct.frd(np.asarray(self.rows[setting].H), 2 * np.pi * np.asarray(self.freqs_hz, float),
                      name=self.labels[setting], inputs=[BDFT_INPUT], outputs=[BDFT_OUTPUT])

    def write(self, path, *, overwrite: bool = False) -> Path:
        """Write the stages ``impedance`` and ``bdft_linear`` (as ``pilotsim impedance`` does)."""
        from pilotsim.io.hdf5 import write_stages
        from pilotsim.stages.impedance import rows_to_stage

        data, bdft_ = rows_to_stage(self.rows, self.freqs_hz)
        text = getattr(self.case, "resolved_text", None)
        name = getattr(self.case, "name", "")
        return write_stages(path, {"impedance": (data, {"case": name}),
                                   "bdft_linear": (bdft_, {"input": "seat z acceleration", "output": "lever rotation"})},
                            case_text=text, command_line=["pilotsim.api.impedance", name], overwrite=overwrite)


def impedance(case, positions_pct=None, *, kp=None, kd=None, overrides=()) -> Impedance:
    """Equivalent impedance and linear BDFT (``pilotsim impedance``) at collective positions
    [% of travel] (default: the case's) for the reflex gains ``kp``, ``kd`` (lists; default the
    case's). Statically unstable settings have f, zeta NaN and ``stable`` False."""
    from pilotsim.stages.impedance import study

    c = load_case(case, overrides)
    as_list = lambda v: None if v is None else [float(x) for x in np.atleast_1d(v)]  # noqa: E731
    kps, kds = as_list(kp), as_list(kd)
    gains = None
    if kps is not None or kds is not None:
        r = c.spec.reflex
        kps = kps or [r.kp if r.enabled else 0.0]
        kds = kds or [r.kd if r.enabled else 0.0]
        gains = [(a, b) for a in kps for b in kds]
    rows, freqs = study(c, positions=list(positions_pct) if positions_pct is not None else None, gains=gains)
    return Impedance(rows, np.asarray(freqs), c)


def bdft(case, position_pct=None, *, kp=None, kd=None, overrides=()) -> ct.StateSpace:
    """The linear BDFT of a collective case at one lever position as a ``control.StateSpace``
    (input ``seat_acc_z`` [m/s^2], output ``lever_rotation`` [rad]; a reflex delay enters as a
    Pade approximation), named after the case and setting."""
    from pilotsim.vehicle import case_pilot

    c = load_case(case, overrides)
    cp = case_pilot(c, position_pct, kp=kp, kd=kd, require_stable=False)
    s = cp.sys
    return ct.ss(s.A, s.B, s.C, s.D, inputs=[BDFT_INPUT], outputs=[BDFT_OUTPUT],
                 name=f"{c.name} {cp.position_pct:g}% Kp={cp.kp:g} Kd={cp.kd:g}")


def reference(name: str, lever_length_m: float) -> ct.TransferFunction:
    """A published pilot model (``pilotsim refs``: 'mayo-meso', 'mayo-ecto', or a reference file)
    as lever rotation per seat acceleration for a lever of ``lever_length_m`` (docs/methods.md 7)."""
    from pilotsim.references import load_reference, to_lever_rotation

    ref = load_reference(name)
    tf = to_lever_rotation(ref, lever_length_m, alpha=tuple(ref.params.get("alpha_rad_s", (-0.05, -0.1))),
                           sign=int(ref.params.get("axis_sign", 1)))
    return ct.tf(tf.num, tf.den, inputs=[BDFT_INPUT], outputs=[BDFT_OUTPUT], name=ref.name)


def compare(model, references=("mayo-meso", "mayo-ecto"), *, lever_length_m: float, band_hz=(1.0, 8.0),
            freqs_hz=None):
    """Score a model BDFT (a ``FrequencyResponseData``, any LTI with ``freqs_hz``, or
    ``(freqs_hz, H)``) against references (names or LTI objects) over ``band_hz``:
    :class:`pilotsim.stages.compare.ComparisonResult` (``.rows()``, ``.format()``)."""
    from pilotsim.stages.compare import compare_frf

    if isinstance(model, ct.FrequencyResponseData):
        f = np.asarray(model.omega) / (2 * np.pi)
        H = np.asarray(model.frdata).reshape(-1)
    elif isinstance(model, tuple):
        f, H = (np.asarray(v) for v in model)
    else:
        if freqs_hz is None:
            raise ValueError("compare: give freqs_hz for an LTI model")
        f = np.asarray(freqs_hz, float)
        H = np.asarray(model(2j * np.pi * f)).reshape(-1)
    refs = {}
    for r in references:
        lti = reference(r, lever_length_m) if isinstance(r, str) else r
        refs[r if isinstance(r, str) else (getattr(r, "name", None) or f"ref{len(refs)}")] = lti
    return compare_frf(f, H, refs, band=tuple(band_hz))


def critical_gearing(pilot, vehicle: str = "bo105", *, g_max: float = 10.0, coning: bool = True):
    """Collective-bounce critical gearing (``pilotsim bounce``): the smallest gearing G [rad/rad]
    at which the loop vehicle -> seat acceleration -> ``pilot`` (an LTI, seat acceleration ->
    lever rotation) -> collective becomes unstable, and the frequency [Hz] there; (inf, nan) when
    it stays stable up to ``g_max``."""
    from pilotsim.vehicle import critical_gearing as _crit, heave_model, load_vehicle

    veh = heave_model(load_vehicle(vehicle), coning=coning)
    return _crit(veh, pilot, g_max=g_max)


def read_bdft(path) -> list[ct.FrequencyResponseData]:
    """The ``bdft_linear`` group of a result file as one ``FrequencyResponseData`` per setting,
    named by the setting labels (the objects :meth:`Impedance.frd` gives)."""
    from pilotsim.io.hdf5 import read_stage

    b = read_stage(path, "bdft_linear")
    f = np.asarray(b["frequency_hz"], float)
    H = np.atleast_2d(b["lever_rotation"])
    labels = list(b.get("labels", [str(i) for i in range(len(H))]))
    return [ct.frd(h, 2 * np.pi * f, name=lab, inputs=[BDFT_INPUT], outputs=[BDFT_OUTPUT])
            for h, lab in zip(H, labels)]


def read_impedance(path) -> list[dict]:
    """The ``impedance`` group of a result file as the rows of :meth:`Impedance.table`."""
    from pilotsim.io.hdf5 import read_stage
    from pilotsim.stages.impedance import stable_flags

    g = read_stage(path, "impedance")
    n = len(g["position_pct"])
    names = list(g.get("inceptor_axis", ["lever"]))
    k = len(names)
    mat = lambda key: np.asarray(g[key], float).reshape(n, k, k)  # noqa: E731
    J, K, R = mat("J_kg_m2"), mat("K_n_m_rad"), mat("R_n_m_s_rad")
    f, z = (np.asarray(g[key], float).reshape(n, k) for key in ("f_hz", "zeta"))
    st = stable_flags(g)
    out = []
    for s in range(n):
        for i, name in enumerate(names):
            out.append({"position_pct": float(g["position_pct"][s]), "kp": float(g["kp"][s]),
                        "kd": float(g["kd"][s]), "axis": name, "J_kg_m2": float(J[s, i, i]),
                        "K_n_m_rad": float(K[s, i, i]), "R_n_m_s_rad": float(R[s, i, i]),
                        "f_hz": float(f[s, i]), "zeta": float(z[s, i]), "stable": bool(st[s])})
    return out


def pose(case, coords_deg: dict, overrides=()):
    """The case's limb (no inceptor) with the motor angles ``coords_deg`` {name: deg} set and the
    others at their reference values: :class:`pilotsim.stages.pose.PoseResult` (angles, muscle
    lengths and moment arms -dl/dtheta at the pose, body poses)."""
    from pilotsim.stages.pose import pose as _pose

    return _pose(load_case(case, overrides), dict(coords_deg))
