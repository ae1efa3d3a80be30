"""Running resistance (Kokujikan No. 281, Ch.1 §6-4 (1)).

    R = mu_r * m * g + m * g * sin(theta) + mu_a*A * V^2 * g

R running resistance [N], mu_r rolling resistance coefficient [kg/kg], m vehicle mass at the
time of test [kg], mu_a*A air resistance coefficient x frontal projected area
[kg/(km/h)^2], V vehicle speed [km/h], g = 9.80665 m/s^2, theta longitudinal gradient [rad].
The Attached Sheets give the same load as ``Fr = la + lb*V + lc*V^2`` in kgf (V in km/h),
``la = mu_r * m``; :func:`sheet_load_n` is that form plus the gradient term.
"""
from __future__ import annotations

import math


from hdhils.kernel import inlined


@inlined
def gradient_rad(koubai_pct):
    """Gradient angle from the slope input ``koubai`` [%] (rise over run x 100)."""
    return math.atan(koubai_pct / 100.0)


@inlined
def gradient_sine(koubai_pct):
    """sin(theta) of the slope input ``koubai`` [%]: sin(atan(s)) = s / sqrt(1 + s^2), s = koubai / 100
    (the same number as ``math.sin(gradient_rad(koubai_pct))`` to rounding, without the two
    transcendental calls, a tenth of the power train's step)."""
    if koubai_pct == 0.0:  # a level road (the cycles'): no division and root every step
        return 0.0
    slope = koubai_pct / 100.0
    return slope / math.sqrt(1.0 + slope * slope)


@inlined
def running_resistance_n(speed_kmh, mass_kg, mu_r, mu_a_area, theta_rad, g):
    """R = mu_r*m*g + m*g*sin(theta) + mu_a*A*V^2*g [N] (Ch.1 §6-4 (1))."""
    return mu_r * mass_kg * g + mass_kg * g * math.sin(theta_rad) + mu_a_area * speed_kmh * speed_kmh * g


@inlined
def sheet_load_n(speed_kmh, la_kgf, lb_kgf_kmh, lc_kgf_kmh2, mass_kg, sin_theta, g):
    """(la + lb*V + lc*V^2) * g + m*g*sin(theta) [N]: the Attached Sheets' load formula, for the
    gradient's sine (:func:`gradient_sine`)."""
    return (la_kgf + lb_kgf_kmh * speed_kmh + lc_kgf_kmh2 * speed_kmh * speed_kmh) * g + mass_kg * g * sin_theta
