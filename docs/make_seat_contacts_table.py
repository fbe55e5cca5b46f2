"""The seat-contact table of docs/fullpilot.md ("Full pilot with the backrest"): the one-arm carried
pilot (``fullpilot.compare`` on ``collective_left_p50_torso``) and the two-arm pilot with a passive
torso (``full_pilot_two_arms`` with ``posture=null``) on the seat pan only, with the backrest, and
with backrest and belt (FLAGGED contact values, docs/fullpilot.md). Prints the markdown table and
the carried BDFT's change against the pan alone (about 3 min on an idle machine).

Run from the repository root:  python docs/make_seat_contacts_table.py
"""
import pilotsim  # noqa: F401  first: it sets single-threaded BLAS before numpy loads
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from pilotsim.case.load import load_case  # noqa: E402
from pilotsim.stages import fullpilot as fpm  # noqa: E402
from pilotsim.stages.linear import equivalent_impedance  # noqa: E402

SEATS = [([], "pan only"), (["seat.backrest=true"], "+ backrest"),
         (["seat.backrest=true", "seat.belt=true"], "+ backrest + belt")]
FREQS = np.geomspace(0.5, 10.0, 400)


def _coupling(lm, f):
    """|collective / cyclic| rotation (roll, pitch) when the cyclic is moved by a torque at f Hz."""
    G = fpm.cross_coupling(lm, np.atleast_1d(f))["G"]
    return np.abs(G[0, 1:, :] / np.stack([G[1, 1], G[2, 2]]))


def one_arm(ov, add):
    r = fpm.compare(load_case("collective_left_p50_torso", ov))
    fp, c, same = r["point"], r["carried"], r["clamped_same"]
    rv = np.degrees(Rotation.from_matrix(fp.poses["T3"][1]).as_rotvec())
    add("one arm: operating-point iterations, static residual N",
        f"{len(fp.history)}, {fp.history[-1]['residual_after_n']:.1e}")
    add("T3 rotation vector deg (lateral lean, pitch)", f"[{rv[0]:+.2f}, {rv[1]:+.2f}]")
    add("shoulder at equilibrium m", str(np.round(fp.history[-1]["shoulder_eq_m"], 3).tolist()))
    add("carried collective J kg m^2 / K N m/rad / R N m s/rad (Guyan)", f"{c.J:.4f} / {c.K:.2f} / {c.R:.2f}")
    add("carried f Hz / zeta (Guyan)", f"{c.f_hz:.3f} / {c.zeta:.3f}")
    add("carried damped modes below 4 Hz", ", ".join(f"{x:.2f}" for x in c.modes_hz[c.modes_hz < 4.0]))
    add("clamped at the same shoulder pose: f Hz / zeta", f"{same.f_hz:.3f} / {same.zeta:.3f}")
    d = fpm.band_difference(c, same, 0.5, 10.0)
    add("carried minus clamped (same pose), 0.5-10 Hz dB", f"{d['db_min']:+.2f} .. {d['db_max']:+.2f}")
    off = []
    for s, label in ((fp.build(kp=0.0, kd=0.0), "carried, reflex off"),
                     (fp.arm_op.build(kp=0.0, kd=0.0), "clamped, reflex off")):
        off.append(fpm.linear_bdft(s, label=label).K)
        s.close_solver()
    add("reflex off: carried K vs clamped K N m/rad", f"{off[0]:.2f} {'≤' if off[0] <= off[1] else '>'} {off[1]:.2f}")
    return c


def two_arms(ov, add):
    p = fpm.two_arm_point(load_case("full_pilot_two_arms", ov + ["posture=null"]))
    _, lm = fpm.two_arm_linear(p)
    imp = equivalent_impedance(lm)
    add("two arms: iterations, T3 tilt deg", f"{len(p.history)}, {p.info['t3_tilt_deg']:.2f}")
    add("two arms: collective / cyclic diagonal f Hz (Guyan)", " / ".join(f"{x:.3f}" for x in imp.f_hz))
    r1, r2, r5 = (_coupling(lm, f)[:, 0] for f in (1.0, 2.0, 5.0))
    add("collective per cyclic rotation, roll / pitch, at 1 Hz", f"{r1[0]:.3f} / {r1[1]:.3f}")
    add("same at 2 Hz / 5 Hz (roll)", f"{r2[0]:.3f} / {r5[0]:.3f}")
    ratio = _coupling(lm, FREQS)
    add("maximum over 0.5-10 Hz (roll / pitch)", f"{ratio[0].max():.2f} / {ratio[1].max():.2f} at "
        f"{FREQS[np.argmax(ratio[0])]:.2f} / {FREQS[np.argmax(ratio[1])]:.2f} Hz")


def main():
    rows, carried = {}, {}

    def add(key, value):
        rows.setdefault(key, []).append(value)
    for ov, label in SEATS:
        carried[label] = one_arm(ov, add)
        two_arms(ov, add)
        print(f"{label}: done", flush=True)
    print("\n| | " + " | ".join(label for _, label in SEATS) + " |")
    print("|---|---|---|---|")
    for key, values in rows.items():
        print(f"| {key} | " + " | ".join(values) + " |")
    for label in ("+ backrest", "+ backrest + belt"):
        d = fpm.band_difference(carried[label], carried["pan only"], 0.5, 10.0)
        print(f"\ncarried BDFT, {label} minus pan only: {d['db_min']:+.1f} dB ({d['f_at_db_min']:.2f} Hz) to "
              f"{d['db_max']:+.1f} dB ({d['f_at_db_max']:.2f} Hz), RMS {d['db_rms']:.1f} dB")


if __name__ == "__main__":
    main()
