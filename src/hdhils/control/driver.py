"""Driver model (Kokujikan No. 281, Ch.1 §5): follows the reference vehicle speed by a PID-type
control. Here it demands a force at the tyres: a feed-forward of the reference acceleration and
running resistance plus a proportional-integral correction of the speed error; positive is
traction (accelerator), negative is braking. The integral's force is held within
``INTEGRAL_LIMIT_G`` x the equivalent mass x g, so that a vehicle that cannot follow the trace
for a while (the series reference vehicle above its motor's 13000 r/min, 61 km/h) does not wind
it up and then overrun the trace when it slows. The reference ECU turns the demand into engine,
motor and brake commands.
"""
from __future__ import annotations

from typing import NamedTuple


from hdhils.kernel import inlined, kernel, record

from hdhils.plant.vehicle import sheet_load_n

INTEGRAL_LIMIT_G = 0.1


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


def driver_params(ps, *, response_s: float = 0.5, preview_s: float = 0.2,
                  mass_eq_kg: float | None = None) -> DriverParams:
    """Gains for a closed-loop speed response of about ``response_s`` (proportional) and twice that
    (integral), on the mass of the vehicle and its rotating parts (``mass_eq_kg``; by default the
    larger of ``ms`` and ``j1 / rd^2``), looking ``preview_s`` ahead on the reference speed.

    The defaults, 0.5 s and 0.2 s, are the reading Attached Sheets 3 and 4 support: the driver of the
    document's runs followed its speed closely enough for Table 1's vehicle-speed item to pass in
    SILS with both reference vehicles, which it does around them (responses of 0.4-0.7 s with
    previews of 0.1-0.25 s, the scan in docs/parallel_model_notes.md, "The driver's tuning") and not
    with the 1.0 s / 0.3 s used before."""
    m_eq = max(ps["ms"], ps["j1"] / ps["rd"] ** 2) if mass_eq_kg is None else mass_eq_kg
    kp = m_eq / response_s
    return record(DriverParams,
                  m_eq, kp, kp / (2.0 * response_s), preview_s, ps["ms"], ps["la"], ps["lb"], ps["lc"], ps["g"])


@inlined
def interp_uniform(t0, step, values, t):
    """Linear interpolation in a trace sampled every ``step`` from ``t0``, held at its ends
    (the same as ``numpy.interp`` on that time base, without its search)."""
    u = (t - t0) / step
    n = values.shape[0]
    if u <= 0.0:
        return values[0]
    if u >= n - 1:
        return values[n - 1]
    i = int(u)
    return values[i] + (u - i) * (values[i + 1] - values[i])


@inlined
def held_uniform(t0, step, values, t):
    """The value of a trace sampled every ``step`` from ``t0`` at its last sample at or before ``t``
    (a gear position is held, not interpolated)."""
    i = int((t - t0) / step + 1e-9)
    return values[min(max(i, 0), values.shape[0] - 1)]


@inlined
def driver_force_n(d, integral, t, v_m_s, ref_t0, ref_step, ref_v_kmh, dt):
    """Demanded tyre force at time ``t``; ``integral`` (a 1-element array) is the PI state. The
    reference speed is sampled every ``ref_step`` seconds from ``ref_t0`` (cycles are, see
    :mod:`hdhils.cycles`)."""
    t_p = t + d.preview_s
    v_ref = interp_uniform(ref_t0, ref_step, ref_v_kmh, t_p) / 3.6
    a_ref = (interp_uniform(ref_t0, ref_step, ref_v_kmh, t_p + 0.5)
             - interp_uniform(ref_t0, ref_step, ref_v_kmh, t_p - 0.5)) / 3.6
    error = v_ref - v_m_s
    limit = INTEGRAL_LIMIT_G * d.mass_eq_kg * d.g / d.ki_n_per_m
    integral[0] = min(max(integral[0] + error * dt, -limit), limit)
    force = d.mass_eq_kg * a_ref + sheet_load_n(v_ref * 3.6, d.la, d.lb, d.lc, d.mass_kg, 0.0, d.g) * (
        1.0 if v_ref > 0.0 else 0.0) + d.kp_n_per_m_s * error + d.ki_n_per_m * integral[0]
    return force, v_ref * 3.6


@kernel
def driver_demand_n(d, integral, t, v_m_s, ref_t0, ref_step, ref_v_kmh, dt):
    """:func:`driver_force_n` called from Python once a frame (``dt`` the frame), for a model outside
    the compiled loop (:mod:`hdhils.fmi.plant`)."""
    return driver_force_n(d, integral, t, v_m_s, ref_t0, ref_step, ref_v_kmh, dt)
