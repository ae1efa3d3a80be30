"""The parallel HEV model run in closed loop: driver model (Ch.1 §5), reference ECU (Ch.1 §7),
engine and motor models (§6-1, §6-2) and the power train and battery of
:mod:`hdhils.plant.parallel`, all stepped at ``stepsize`` inside one compiled loop.

:func:`simulate` follows a speed trace (a cycle, or the speed of Attached Sheet 3 for the SILS
operation check) and returns the logged channels.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from hdhils.control.driver import driver_force_n, driver_params, interp_uniform
from hdhils.control.ecu_parallel import C_GEAR, choose_gear, ecu_params, ecu_state, ecu_step, rolling_start
from hdhils.errors import HdhilsError
from hdhils.maps import CLAMP, interp3
from hdhils.plant import parallel as P
from hdhils.plant.engine import E_FUEL_L, E_LAG, E_THROTTLE, compile_engine, engine_state, engine_step
from hdhils.plant.motor import torque_limit

EXTRA = ("Fuel_Consumption", "driver_force_N", "throttle_pct", "v_ref_kmh", "Motor_Tq_ref")
CHANNELS = P.OUTPUTS + EXTRA


class MotorLimits(NamedTuple):
    speed_axis: np.ndarray
    voltage_axis: np.ndarray
    drive_nm: np.ndarray
    regen_nm: np.ndarray
    tau_s: float


def compile_motor_limits(ps) -> MotorLimits:
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    return MotorLimits(a("motor_speed_max"), a("motor_vol"), a("motor_max_mtr_tq_lim"), a("motor_max_reg_tq"),
                       float(ps["tcm1"]))


@njit(cache=True)
def run_closed_loop(p, e, m, q, d, x, es, cs, aux, ref_t0, ref_step, ref_v, ref_grade, t0, n_steps, log_every, log,
                    pos):
    """Advance the closed loop ``n_steps`` from time ``t0``; returns (next log row, status, steps).

    ``aux`` holds the driver's integral and the motor torque behind its time constant."""
    row = np.zeros(log.shape[1])
    integral = aux[0:1]
    motor_tq = aux[1]
    for s in range(n_steps):
        t = t0 + (s + 1) * p.dt
        v_kmh = x[P.W_WHEEL] * p.rd * 3.6
        force, v_ref = driver_force_n(d, integral, t, x[P.W_WHEEL] * p.rd, ref_t0, ref_step, ref_v, p.dt)
        gear = choose_gear(q, cs, v_kmh, p.dt)
        k = P._gear_index(p.shift_axis, gear)
        rate = p.gear_rate[k]
        ratio = p.nf / rate if rate > 0.0 else 0.0
        eff = p.tm_eff[k] * p.diff_eff
        ne = x[P.W_ENGINE] * P.RPM
        ni = x[P.W_INPUT] * P.RPM
        motor_rpm = ni * p.motor_ratio
        volt = x[P.V_TERMINAL]
        map_drive, _ = interp3(p.m_speed, p.m_ref, p.m_vol, p.m_tq_drive, motor_rpm, 100.0, volt, CLAMP)
        map_regen, _ = interp3(p.m_speed, p.m_ref, p.m_vol, p.m_tq_regen, motor_rpm, 100.0, volt, CLAMP)
        max_drive = min(torque_limit(m.speed_axis, m.voltage_axis, m.drive_nm, motor_rpm, volt), abs(map_drive))
        max_regen = min(torque_limit(m.speed_axis, m.voltage_axis, m.regen_nm, motor_rpm, volt), abs(map_regen))
        engine_now = es[E_LAG]
        throttle, firing, starter, rev_control, rev_ref, motor_cmd, clutch_pct, brake = ecu_step(
            q, e, cs, force, v_kmh, v_ref, ne, ni, x[P.W_DIFF] - x[P.W_WHEEL], engine_now, max_drive, max_regen, p.rd, ratio, eff,
            p.motor_ratio, p.reduce_eff, x[P.SOC], p.dt)
        t_e = engine_step(e, es, ne, throttle, firing, starter, rev_control, rev_ref, p.dt)
        motor_tq += (motor_cmd - motor_tq) * p.dt / max(m.tau_s, p.dt)  # §6-2: time constant tcm1
        aux[1] = motor_tq
        write = (s + 1) % log_every == 0
        grade = interp_uniform(ref_t0, ref_step, ref_grade, t)
        status = P.powertrain_step(p, x, t_e, motor_tq, gear, clutch_pct, brake, grade, row, write)
        if status:
            return pos, status, s + 1
        if write:
            n = P.N_OUTPUT
            row[n] = es[E_FUEL_L]
            row[n + 1] = force
            row[n + 2] = es[E_THROTTLE]
            row[n + 3] = v_ref
            row[n + 4] = motor_cmd
            log[pos, :] = row
            pos += 1
    return pos, 0, n_steps


@dataclass(frozen=True)
class Run:
    """Logged channels (:data:`CHANNELS`) at ``time_s``; ``fuel_l`` and ``delta_ah`` over the run."""

    time_s: np.ndarray
    channels: dict[str, np.ndarray]
    fuel_l: float
    delta_ah: float


def simulate(ps, ref_time_s, ref_speed_kmh, *, grade_pct=None, soc_pct: float | None = None,
             log_rate_hz: float = 10.0, chunk_s: float = 10.0, matched_shifts: bool = True, progress=None) -> Run:
    """Follow the speed trace (and the road's ``grade_pct``, the ``koubai`` input, on the same time
    base) with the reference ECU and the driver model (``matched_shifts``: see
    :mod:`hdhils.control.ecu_parallel`). A trace that starts above 0 km/h starts rolling at that
    speed, engine running, clutch closed. ``progress(fraction)`` is called after every chunk."""
    p = P.compile_parallel(ps)
    steps_per_log = int(round(1.0 / (log_rate_hz * p.dt)))
    if steps_per_log < 1 or abs(steps_per_log * p.dt * log_rate_hz - 1.0) > 1e-9:
        raise HdhilsError(f"log rate {log_rate_hz:g} Hz is not a whole number of {p.dt:g} s steps")
    ref_t = np.ascontiguousarray(ref_time_s, dtype=float)
    ref_v = np.ascontiguousarray(ref_speed_kmh, dtype=float)
    steps = np.diff(ref_t)
    if ref_t.size < 2 or np.any(np.abs(steps - steps[0]) > 1e-9 * max(1.0, steps[0])) or steps[0] <= 0:
        raise HdhilsError("the reference speed must be sampled at equal time steps (load it with hdhils.cycles)")
    grade = np.zeros(ref_t.size) if grade_pct is None else np.ascontiguousarray(grade_pct, dtype=float)
    if grade.shape != ref_t.shape or not np.all(np.isfinite(grade)):
        raise HdhilsError("the gradient must be finite and sampled with the reference speed")
    e, m, d = compile_engine(ps), compile_motor_limits(ps), driver_params(ps)
    q = ecu_params(ps, matched_shifts=matched_shifts)
    soc = ps["initial_batt_capacity"] if soc_pct is None else soc_pct
    es, cs, aux = engine_state(e), ecu_state(2.0), np.zeros(2)
    if ref_v[0] > 0.0:
        rolling_start(q, cs, ref_v[0])
    x = P.initial_state(p, soc, cs[C_GEAR], ref_v[0], grade[0])
    duration = ref_t[-1] - ref_t[0]
    n_total = int(round(duration / p.dt))
    n_total -= n_total % steps_per_log
    log = np.zeros((n_total // steps_per_log + 1, len(CHANNELS)))
    P.initial_outputs(log[0], p, x, cs[C_GEAR])
    pos, done = 1, 0
    chunk = max(steps_per_log, int(round(chunk_s / p.dt)) // steps_per_log * steps_per_log)
    while done < n_total:
        n = min(chunk, n_total - done)
        pos, status, did = run_closed_loop(p, e, m, q, d, x, es, cs, aux, ref_t[0], steps[0], ref_v, grade,
                                           ref_t[0] + done * p.dt, n, steps_per_log, log, pos)
        P.check_status(status, ref_t[0] + (done + did) * p.dt)
        done += n
        if progress is not None:
            progress(done / n_total)
    time_s = ref_t[0] + np.arange(pos) * steps_per_log * p.dt
    channels = {name: log[:pos, j] for j, name in enumerate(CHANNELS)}
    return Run(time_s, channels, float(es[E_FUEL_L]), float(x[P.AH_OUT]))
