"""How far is the composed pilot's alternated operating point from the joint optimum? (run on demand)

    python benchmarks/joint_optimum_check.py [CASE] [--eps 0.02] [--angle shoulder_rotation] [--impedance]

The composed operating point (:func:`pilotsim.stages.fullpilot.composed_point`) alternates each
limb's arm-only IK (ergonomy optimum with the thorax frozen) and the static equilibrium of the
whole pilot. Its fixed point makes dH/d(arm posture) = 0 with the thorax held; the JOINT optimum
(the lexicographic problem: among the static equilibria of the whole loaded pilot, the arm posture
of least ergonomy, activations by the case's objective given the posture; no relative weight
needed) also counts the thorax's response to the arm's posture. Both differ only through that
response, so the difference is measured along the arm's redundancy: the arm-only IK potential gets
a linear bias ``eps * theta_k`` (one motor angle, by default the shoulder rotation, i.e. the elbow's
swivel with the hand held), which moves the arm along its self-motion; the alternation is run to
convergence for each eps; the TRUE ergonomy H (no bias) of the final equilibrium, with the angles
measured from the final T3 pose, is recorded. A parabola through H(eps) gives the joint optimum on
this family: eps*, the angle change and the ergonomy change the alternation leaves.

The bias is applied by replacing ``pilotsim.stages.inverse.inverse_potential`` in this process
only (a measurement device; nothing in the package changes).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings

import numpy as np

warnings.filterwarnings("ignore")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default="collective_left_p50_torso")
    ap.add_argument("--eps", type=float, default=0.02, help="bias magnitude [J/rad] of the runs")
    ap.add_argument("--angle", default="shoulder_rotation", help="the arm motor angle the bias acts on")
    ap.add_argument("--impedance", action="store_true", help="also the impedance at eps = 0 and eps*")
    a = ap.parse_args(argv)

    import pilotsim.stages.inverse as inv
    from pilotsim.case.load import load_case
    from pilotsim.stages.fullpilot import composed_point, limb_chains

    case = load_case(a.case)
    limbs = limb_chains(case)
    sides = [lb.case.spec.side for lb in limbs]
    if len(set(sides)) != len(sides):
        print(f"{a.case}: two limbs on one side: the bias cannot tell them apart")
        return 2
    original = inv.inverse_potential
    n = len(limbs)

    def run(eps):
        bias = dict(zip(sides, eps))

        def biased(system, q):
            base = original(system, q)
            names = [x.name for x in system.model.angles]
            e = bias.get(system.model.side, 0.0)
            if a.angle not in names or e == 0.0:
                return base
            return base + e * inv.joint_angles(system, q)[names.index(a.angle)]
        inv.inverse_potential = biased
        try:
            t0 = time.perf_counter()
            fp = composed_point(case)
            dt = time.perf_counter() - t0
        finally:
            inv.inverse_potential = original
        s = fp.build()
        q = s.get_q()
        th_c = dict(zip([x.name for x in s.model.angles], inv.joint_angles(s, q)))
        H, H_ik, TH, names = 0.0, 0.0, [], []
        for lb in limbs:
            op = fp.info["limb_ops"][lb.prefix]
            th = np.array([th_c[lb.prefix + x.name] for x in op.model.angles])
            H += inv.ergonomy(op.model, th)
            # the arm-only IK posture of the last iteration (before the last static solve)
            H_ik += inv.ergonomy(op.model, op.info["inverse"].theta[0])
            TH.extend(np.degrees(th))
            names.extend(lb.prefix + x.name for x in op.model.angles)
        return {"eps": np.asarray(eps, float), "H": H, "H_ik": H_ik, "theta_deg": np.array(TH), "names": names,
                "R3": fp.poses[limbs[0].attach_body][1], "seconds": dt, "point": fp,
                "residual_n": fp.static_residual_n, "iterations": len(fp.history)}

    e = a.eps
    if n == 1:
        design = [[0.0], [e], [-e], [2 * e], [-2 * e]]
    else:
        design = [[0.0, 0.0], [e, 0.0], [-e, 0.0], [0.0, e], [0.0, -e], [e, e], [-e, -e], [e, -e]]
    rows = []
    for eps in design:
        r = run(eps)
        rows.append(r)
        print(f"eps {np.array2string(r['eps'], precision=3)} J/rad: H = {r['H']:.9f}, {r['iterations']} iterations, "
              f"residual {r['residual_n']:.1e} N, {r['seconds']:.1f} s", flush=True)
    E = np.array([r["eps"] for r in rows])
    H = np.array([r["H"] for r in rows])

    def basis(x):
        x = np.atleast_1d(x)
        quad = [x[i] * x[j] for i in range(n) for j in range(i, n)]
        return np.concatenate([[1.0], x, quad])
    A = np.array([basis(x) for x in E])
    coef, *_ = np.linalg.lstsq(A, H, rcond=None)
    fit_rms = float(np.sqrt(np.mean((A @ coef - H) ** 2)))
    g = coef[1:1 + n]
    Q = np.zeros((n, n))
    k = 1 + n
    for i in range(n):
        for j in range(i, n):
            if i == j:
                Q[i, i] = 2 * coef[k]
            else:
                Q[i, j] = Q[j, i] = coef[k]
            k += 1
    if not np.all(np.linalg.eigvalsh(Q) > 0):
        print(f"H(eps) is not convex on this family (Hessian eigenvalues {np.linalg.eigvalsh(Q)}): no estimate")
        return 1
    e_star = -np.linalg.solve(Q, g)
    dH = float(basis(e_star) @ coef - H[0])
    TH = np.array([r["theta_deg"] for r in rows])
    S, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(E)), E]), TH, rcond=None)
    dtheta = S[1:].T @ e_star
    G_ik, *_ = np.linalg.lstsq(A, np.array([r["H_ik"] for r in rows]), rcond=None)
    tilt = [math.degrees(math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r["R3"] @ rows[0]["R3"].T) - 1.0)))))
            for r in rows]
    print(f"\ncase {a.case}: {n} limb(s), sum of the limbs' ergonomy H(eps) quadratic fit RMS {fit_rms:.1e}")
    print(f"gradient at eps = 0: final equilibria {np.array2string(g, precision=4)}, arm-only IK postures "
          f"(each in the thorax pose its IK saw) {np.array2string(G_ik[1:1 + n], precision=4)}")
    print(f"joint optimum on the family at eps* = {np.array2string(e_star, precision=5)} J/rad: H change {dH:+.3e} "
          f"({100 * dH / H[0]:+.4f} % of H = {H[0]:.6f})")
    print("angle change the alternation leaves [deg]: " +
          ", ".join(f"{nm} {d:+.4f}" for nm, d in zip(rows[0]["names"], dtheta)))
    print(f"largest: {np.abs(dtheta).max():.4f} deg; T3 rotation over the runs: up to {max(tilt):.4f} deg "
          f"(the thorax's response to the arms' self-motion)")
    if a.impedance:
        star = run(list(e_star))
        print(f"at eps*: H = {star['H']:.9f} (fit {basis(e_star) @ coef:.9f})")
        for label, r in (("alternation (eps = 0)", rows[0]), ("joint optimum (eps*)", star)):
            if n == 1:
                from pilotsim.stages.fullpilot import carried_bdft

                b = carried_bdft(r["point"])
                k3 = int(np.argmin(np.abs(b.freqs_hz - 3.0)))
                print(f"{label}: J {b.J:.5f} kg m^2, K {b.K:.4f} N m/rad, R {b.R:.5f} N m s/rad, f {b.f_hz:.4f} Hz, "
                      f"zeta {b.zeta:.5f}, |H(3 Hz)| {abs(b.H[k3]):.6e} rad/(m/s^2)")
            else:
                from pilotsim.stages.fullpilot import two_arm_linear
                from pilotsim.stages.linear import equivalent_impedance

                _, lm = two_arm_linear(r["point"])
                imp = equivalent_impedance(lm)
                print(f"{label}: diagonal K {np.array2string(np.diag(imp.K), precision=4)} N m/rad, "
                      f"J {np.array2string(np.diag(imp.J), precision=5)} kg m^2, f {np.array2string(imp.f_hz, precision=4)} Hz, "
                      f"zeta {np.array2string(imp.zeta, precision=4)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
