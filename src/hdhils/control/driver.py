"""Driver model (Kokujikan No. 281, Ch.1 §5): follows the reference vehicle speed by a PID-type
control. Here it demands a force at the tyres: a feed-forward of the reference acceleration and
running resistance plus a proportional-integral correction of the speed error; positive is
traction (accelerator), negative is braking. The reference ECU turns the demand into engine,
motor and brake commands.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from hdhils.plant.vehicle import sheet_load_n


class DriverParams(NamedTuple):
    mass_eq_kg: float  # vehicle mass plus rotating parts, for the feed-forward
    kp_n_per_m_s: float
    ki_n_per_m: float
    preview_s: float
    mass_kg: float
    la: float
    lb: float
    lc: float
    g: float


def driver_params(ps, *, response_s: float = 0.5, preview_s: float = 0.3) -> DriverParams:
    """Gains for a closed-loop speed response of about ``response_s`` (proportional) and twice that
    (integral), on the mass of the vehicle and its rotating parts."""
    m_eq = max(ps["ms"], ps["j1"] / ps["rd"] ** 2)
    kp = m_eq / response_s
    return DriverParams(m_eq, kp, kp / (2.0 * response_s), preview_s, ps["ms"], ps["la"], ps["lb"], ps["lc"], ps["g"])


@njit(cache=True, inline="always")
def driver_force_n(d, integral, t, v_m_s, ref_t, ref_v_kmh, dt):
    """Demanded tyre force at time ``t``; ``integral`` (a 1-element array) is the PI state."""
    t_p = t + d.preview_s
    v_ref = np.interp(t_p, ref_t, ref_v_kmh) / 3.6
    a_ref = (np.interp(t_p + 0.5, ref_t, ref_v_kmh) - np.interp(t_p - 0.5, ref_t, ref_v_kmh)) / 3.6
    error = v_ref - v_m_s
    integral[0] += error * dt
    force = d.mass_eq_kg * a_ref + sheet_load_n(v_ref * 3.6, d.la, d.lb, d.lc, d.mass_kg, 0.0, d.g) * (
        1.0 if v_ref > 0.0 else 0.0) + d.kp_n_per_m_s * error + d.ki_n_per_m * integral[0]
    return force, v_ref * 3.6
