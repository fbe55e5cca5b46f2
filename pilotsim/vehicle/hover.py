"""Hover trim and heave derivatives of a single main rotor (Padfield, Helicopter Flight Dynamics,
ch. 3-4; docs/methods.md section 8).

Blade element theory with uniform inflow, untwisted rectangular blades, no tip loss:

    C_T = (a0 s / 2) (theta0 / 3 - lambda / 2),   lambda = lambda_i + mu_z

momentum theory in hover/climb, ``C_T = 2 lambda_i (lambda_i + mu_z)``, and trim thrust = weight:

    C_T = M g / (rho A (Omega R)^2),   lambda0 = sqrt(C_T / 2)

Eliminating the inflow perturbation (quasi-steady) gives the hover derivatives

    dC_T/dmu_z    = -2 a0 s lambda0 / (16 lambda0 + a0 s)
    dC_T/dtheta0  =  8 a0 s lambda0 / (3 (16 lambda0 + a0 s))
    Z_w           =  rho A (Omega R)   dC_T/dmu_z   / M      [1/s]      (< 0)
    Z_theta0      = -rho A (Omega R)^2 dC_T/dtheta0 / M      [m/s^2/rad] (< 0)

Sign conventions: ``mu_z = v / (Omega R)`` with ``v`` the *climb* velocity (up positive), so
dC_T/dmu_z < 0 (climbing unloads the rotor). ``Z_w`` and ``Z_theta0`` are the flight-mechanics
derivatives, force along body z pointing *down*: ``w_FM' = Z_w w_FM + Z_theta0 theta0``. pilotsim
uses z *up* (docs/developing.md); with ``w = -w_FM`` the same physics reads
``w' = Z_w w - Z_theta0 theta0``: raising the collective accelerates the helicopter upward.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pilotsim.vehicle.params import VehicleParams

#: Pitt-Peters apparent-mass coefficient of the uniform inflow, 8/(3 pi) = 0.849
#: (Pitt & Peters 1981, Vertica 5(1); Padfield ch. 3: tau_lambda = 0.849 / (4 lambda0 Omega)).
PITT_PETERS_M11 = 8.0 / (3.0 * math.pi)


@dataclass(frozen=True)
class HoverTrim:
    """Hover trim point and heave derivatives (see module docstring for the formulas)."""

    thrust_n: float
    ct: float
    lambda0: float
    dct_dmu_z: float
    dct_dtheta0: float
    z_w_per_s: float
    z_theta0_m_s2_rad: float
    thrust_scale_n: float  # rho A (Omega R)^2: thrust per unit C_T
    lock_number: float
    inflow_tau_s: float  # Pitt-Peters uniform inflow time constant in hover


def hover_trim(p: VehicleParams) -> HoverTrim:
    """Hover trim (thrust = weight, momentum inflow) and the Padfield heave derivatives."""
    thrust_scale = p.rho_kg_m3 * p.disc_area_m2 * p.tip_speed_m_s**2
    thrust = p.mass_kg * p.gravity_m_s2
    ct = thrust / thrust_scale
    lam0 = math.sqrt(ct / 2.0)
    a_s = p.lift_slope_per_rad * p.solidity
    den = 16.0 * lam0 + a_s
    dct_dmu = -2.0 * a_s * lam0 / den
    dct_dth = 8.0 * a_s * lam0 / (3.0 * den)
    z_w = p.rho_kg_m3 * p.disc_area_m2 * p.tip_speed_m_s * dct_dmu / p.mass_kg
    z_th = -thrust_scale * dct_dth / p.mass_kg
    tau = PITT_PETERS_M11 / (4.0 * lam0 * p.omega_rad_s)
    return HoverTrim(thrust_n=thrust, ct=ct, lambda0=lam0, dct_dmu_z=dct_dmu, dct_dtheta0=dct_dth,
                     z_w_per_s=z_w, z_theta0_m_s2_rad=z_th, thrust_scale_n=thrust_scale,
                     lock_number=p.lock_number, inflow_tau_s=tau)
