"""Stage chains shared by the commands and the report (orchestration layer): the inverse chain at
positions or along a collective path, and the impedance study, each returning the HDF5 stages it
writes (:func:`pilotsim.io.hdf5.write_stages`) next to its results. The commands print and write
them; :mod:`pilotsim.orchestration.report` chains them."""
from __future__ import annotations

import numpy as np

from pilotsim.errors import CaseError

#: at most this many samples in a --path (the CLI's range limit, ``commands._common.MAX_RANGE_VALUES``)
MAX_PATH_SAMPLES = 10_000


def inverse_samples(c, model, positions=None, path_spec: str | None = None, rate: float = 100.0):
    """(pct, angles, t) of the inverse chain: ``path_spec`` FROM:TO:DURATION_S (%, %, s) sampled at
    ``rate`` (from -> to -> back, smooth), else the static ``positions`` (%; None: the case's
    ``impedance.positions_pct``) with t None."""
    from pilotsim.stages.inverse import lever_path_angles

    if path_spec:
        try:
            a, b, T = (float(x) for x in path_spec.split(":"))
        except ValueError:
            raise CaseError(f"--path: expected FROM:TO:DURATION_S, got {path_spec[:60]!r}") from None
        if not all(np.isfinite([a, b, T])) or not (0 <= a <= 100 and 0 <= b <= 100) or T <= 0:
            raise CaseError(f"--path {path_spec!r}: expected FROM and TO in [0, 100] % and DURATION_S > 0, "
                            f"all finite")
        if T * rate + 1 > MAX_PATH_SAMPLES:
            raise CaseError(f"--path {path_spec!r} at --rate {rate:g}: {int(T * rate) + 1} samples; expected at "
                            f"most {MAX_PATH_SAMPLES}")
        t = np.arange(0.0, T + 0.5 / rate, 1.0 / rate)
        pct = a + (b - a) * 0.5 * (1 - np.cos(2 * np.pi * t / T))  # smooth there and back
        ang = np.array([lever_path_angles(model, p) for p in pct])
    else:
        pct = np.array(positions or c.spec.impedance.positions_pct)
        ang = np.array([lever_path_angles(model, p) for p in pct])
        t = None
    return pct, ang, t


def inverse_stages(c, model, pct, t, res) -> dict:
    """Stages ``kinematics``, ``dynamics``, ``activation`` (and ``animation`` when the case's
    ``output.animation``) of an inverse-chain result ``res`` at the samples ``pct``/``t``."""
    from pilotsim.io.hdf5 import Dataset

    rz = res.info["reserve_torque"]
    n = len(pct)
    stage = {
        "sample": Dataset(np.arange(n), "1"),
        "time_s": Dataset(res.t, "s", ("sample",)),
        "position_pct": Dataset(pct, "%", ("sample",)),
        "inceptor_axis": list(model.inceptor.axis_names),
        "lever_angle": Dataset(res.lever_angle, "rad", ("sample", "inceptor_axis")),
        "joint": model.angle_names,
        "theta": Dataset(res.theta, "rad", ("sample", "joint")),
        "constraint_residual": Dataset(res.constraint_residual, "m", ("sample",)),
        "ergonomy": Dataset(res.ergonomy, "1", ("sample",)),
        "coordinate": _coordinate_names(model, res.q.shape[1]),
        "q": Dataset(res.q, "m|1 (Exudyn ODE2: position, Euler parameters)", ("sample", "coordinate")),
        "qd": Dataset(res.qd, "m/s|1/s", ("sample", "coordinate")),
        "qdd": Dataset(res.qdd, "m/s^2|1/s^2", ("sample", "coordinate")),
    }
    dyn = {"sample": Dataset(np.arange(n), "1"), "joint": model.angle_names,
           "torque": Dataset(res.torque, "N*m", ("sample", "joint")),
           "reserve_torque": Dataset(rz.reshape(n, -1), "N*m")}
    act = {"sample": Dataset(np.arange(n), "1"), "muscle": model.muscle_names,
           "position_pct": Dataset(pct, "%", ("sample",)),
           "a": Dataset(res.activation, "1", ("sample", "muscle")),
           "a0": Dataset(res.activation_a0, "1", ("sample", "muscle")),
           "muscle_force": Dataset(res.muscle_force, "N", ("sample", "muscle")),
           "muscle_length": Dataset(res.muscle_length, "m", ("sample", "muscle")),
           "torque_residual": Dataset(res.torque_residual, "N*m", ("sample",)),
           "tlam_torque_change": Dataset(res.tlam_torque_change, "N*m", ("sample",))}
    stages = {"kinematics": (stage, None), "dynamics": (dyn, None), "activation": (act, None)}
    if c.spec.output.animation:
        from pilotsim.stages.animation_data import inverse_animation
        from pilotsim.viz.animation import animation_to_stage

        anim = inverse_animation(model, res.q, res.lever_angle, res.activation, None if t is None else res.t,
                                 title=f"pilotsim inverse: {c.name}" + ("" if t is not None else
                                                                         " (static postures, 1 s apart)"))
        stages["animation"] = (animation_to_stage(anim), {"source": "inverse"})
    return stages


def impedance_run(c, *, positions=None, kps=None, kds=None, tls=None, intrinsic=True, progress=None):
    """(rows, freqs, stages) of the impedance study of case ``c`` (:func:`pilotsim.stages.impedance.study`):
    reflex settings ``kps`` x ``kds`` (None: the case's ``impedance.kp_values``/``kd_values``, else its
    reflex), plus the intrinsic (0, 0) setting when ``intrinsic``; TLAM levels ``tls``. ``progress``:
    called with the total number of settings first, then once per setting done (no argument)."""
    from pilotsim.stages.impedance import rows_to_stage, study

    r = c.spec.reflex
    kps = kps or (c.spec.impedance.kp_values or [r.kp if r.enabled else 0.0])
    kds = kds or (c.spec.impedance.kd_values or [r.kd if r.enabled else 0.0])
    pairs = [(a, b) for a in kps for b in kds]
    if intrinsic and (0.0, 0.0) not in pairs:
        pairs = [(0.0, 0.0)] + pairs
    n_pos = len(positions or c.spec.impedance.positions_pct)
    total = n_pos * len(pairs) * len(tls or [c.spec.activation.tlam_level])
    if progress:
        progress(total)
    rows, freqs = study(c, positions=positions, gains=pairs, tlam_levels=tls,
                        progress=(lambda: progress()) if progress else None)
    rows.sort(key=lambda x: (x.position_pct, x.tlam, x.kp, x.kd))
    data, bdft = rows_to_stage(rows, freqs)
    stages = {"impedance": (data, {"case": c.name}),
              "bdft_linear": (bdft, {"input": "seat z acceleration", "output": "lever rotation"})}
    return rows, freqs, stages


def emg_compare_stage(runs) -> tuple[dict, dict]:
    """(data, attrs) of the HDF5 stage ``emg_compare`` from :func:`pilotsim.stages.emg.track_collective`
    runs (one per objective / TLAM variant; the first one's time base, lever and tau): per run the
    model activation and EMG envelope per mapped channel, r, RMS, lag, onset/offset."""
    from pilotsim.io.hdf5 import Dataset

    tr0 = runs[0]
    data = {"time": Dataset(tr0.t, "s", ("time",)), "lever_angle": Dataset(tr0.lever_angle, "rad", ("time",)),
            "channel": list(tr0.agreement)}
    tau = tr0.tau
    if tau is not None:
        data.update({"tau": Dataset(tau.tau_s, "s", ("time",), "time to closure of the lever motion"),
                     "tau_dot": Dataset(tau.tau_dot, "1", ("time",)),
                     "gap": Dataset(tau.gap, "rad", ("time",), "lever angle still to go")})
    sched = tr0.info.get("gain_schedule")
    if sched is not None:      # pilotsim.stages.gain_schedule: K(t), its table and its source
        from pilotsim.stages.gain_schedule import schedule_attrs

        data["gain_schedule"] = schedule_attrs(sched)
    for tr in runs:
        data[tr.objective.replace("+", "__")] = {
            "onset_s": Dataset(np.array([a.onset_s for a in tr.agreement.values()]), "s", (), "(model, EMG)"),
            "offset_s": Dataset(np.array([a.offset_s for a in tr.agreement.values()]), "s", (), "(model, EMG)"),
            "activation": Dataset(np.array([tr.activation[ch] for ch in tr.agreement]), "1", ()),
            "envelope": Dataset(np.array([tr.envelope[ch] for ch in tr.agreement]), "1", ()),
            "r": Dataset(np.array([a.r for a in tr.agreement.values()]), "1"),
            "rms": Dataset(np.array([a.rms for a in tr.agreement.values()]), "1"),
            "lag_s": Dataset(np.array([a.lag_s for a in tr.agreement.values()]), "s")}
        rx = tr.info.get("reflex")
        if rx is not None:      # a '+reflex' run (pilotsim.stages.emg.reflex_tracking)
            g = data[tr.objective.replace("+", "__")]
            g["reflex_term"] = Dataset(rx.term, "1", (), "(time, muscle) unclipped reflex activation a_r")
            g["_attrs"] = {"reflex_reference_time_s": float(rx.t_ref)}
    attrs = {"source": tr0.info["source"], "normalisation": tr0.normalisation, "runs": [tr.objective for tr in runs]}
    if sched is not None:
        attrs["gain_schedule_source"] = sched.source
    return data, attrs


def _coordinate_names(model, n: int) -> list[str]:
    """Names of the ODE2 coordinates of the free arm: ``<body>.x|y|z`` (CoM position) and
    ``<body>.ep0..ep3`` (Euler parameters), 7 per body in the order of the Exudyn system."""
    from pilotsim.stages.inverse import _free_arm

    names = [f"{b}.{c}" for b in _free_arm(model).body_names for c in ("x", "y", "z", "ep0", "ep1", "ep2", "ep3")]
    return names if len(names) == n else [f"q{i}" for i in range(n)]
