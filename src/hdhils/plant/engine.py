"""Engine model (Kokujikan No. 281, Ch.1 §6-1, §10-9).

The generated torque is read from the torque map over speed and command (throttle %, the ACC
switch's throttle mode), limited by the maximum-torque curve, with the accessory friction added
(``accessory_loss``); fuel cut or ignition off reads the map at 0 % (the friction torque). The
torque passes the response delay block of §10-9: a dead time (0.01 s) and a first-order lag
(time constant 0.01 s). While the starter is on, the starter torque rises at ``ST_TQ`` per 1.5 s
up to ``ST_TQ`` (the rate Attached Sheet 3 shows: 13.31 Nm per 0.1 s). Fuel flow is read from
the fuel map at the engine's speed and torque and integrated.

Revolution control (§6-1, Table 2 ``Rev_control_demand``): while it is demanded, a PID on the
speed error to the demanded speed (gains ``adj_EngASR_PID_P/I/D`` in % of throttle per r/min,
per r/min·s and per r/min/s) sets the throttle in place of the command, with the integral held
while the throttle is saturated. Revolution limit: above ``Rev_limit`` the fuel is cut.

State (a float64 vector, :data:`N_ENGINE_STATE` + the dead-time buffer): lagged torque, starter
torque, fuel used [L], buffer position, revolution-control integral and last error, throttle
applied [%], buffer.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from hdhils.maps import CLAMP, interp1, interp2

STARTER_RISE_S = 1.5  # Attached Sheet 3: the starter torque rises to ST_TQ in 1.5 s


class EngineParams(NamedTuple):
    rev_acc: np.ndarray
    cmd_axis: np.ndarray
    torque_map: np.ndarray
    rev: np.ndarray
    max_torque: np.ndarray
    accessory: np.ndarray
    fuel_rev: np.ndarray
    fuel_tq: np.ndarray
    fuel_map_l_h: np.ndarray
    delay_steps: int
    lag_s: float
    starter_nm: float
    rev_limit_rpm: float
    asr_p: float
    asr_i: float
    asr_d: float
    loss: np.ndarray  # friction torque eg_loss over eg_rev, for the EgLossTq output


E_LAG, E_STARTER, E_FUEL_L, E_POS, E_ASR_INT, E_ASR_ERR, E_THROTTLE, N_ENGINE_STATE = range(8)


def compile_engine(ps) -> EngineParams:
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    delay_s = float(ps["eg_m_SIM"][0])  # §10-9: 0.01 s (the schedule of the sheets is constant)
    return EngineParams(a("eg_rev_acc"), a("eg_tq"), a("eg_tq_map"), a("eg_rev"), a("eg_max_trq"),
                        a("accessory_loss"), a("eg_fuel_rev"), a("eg_fuel_tq"), a("fuel_consumption"),
                        max(1, int(round(delay_s / ps["stepsize"]))), float(ps["eg_j_SIM"][0]), float(ps["ST_TQ"]),
                        float(ps["Rev_limit"]), float(ps["adj_EngASR_PID_P"]), float(ps["adj_EngASR_PID_I"]),
                        float(ps["adj_EngASR_PID_D"]), a("eg_loss"))


def engine_state(e: EngineParams) -> np.ndarray:
    return np.zeros(N_ENGINE_STATE + e.delay_steps)


@njit(cache=True, inline="always")
def throttle_for_torque_pct(e, speed_rpm, torque_nm):
    """The throttle [%] at which the torque map gives ``torque_nm`` at ``speed_rpm`` (the map rises
    with the throttle; a torque beyond its range gives the end of the throttle axis).

    For a fixed speed the bilinear map is piecewise linear along the throttle axis, so the
    inverse is exact between the axis points.
    """
    n = e.cmd_axis.shape[0]
    prev, _ = interp2(e.rev_acc, e.cmd_axis, e.torque_map, speed_rpm, e.cmd_axis[0], CLAMP)
    if torque_nm <= prev:
        return e.cmd_axis[0]
    for j in range(1, n):
        cur, _ = interp2(e.rev_acc, e.cmd_axis, e.torque_map, speed_rpm, e.cmd_axis[j], CLAMP)
        if cur >= torque_nm:
            w = (torque_nm - prev) / (cur - prev) if cur > prev else 1.0
            return e.cmd_axis[j - 1] + w * (e.cmd_axis[j] - e.cmd_axis[j - 1])
        prev = cur
    return e.cmd_axis[n - 1]


@njit(cache=True, inline="always")
def revolution_control_pct(e, s, speed_rpm, ref_rpm, dt):
    """Throttle [%] of the revolution control (PID on ``ref_rpm - speed_rpm``, 0-100 %)."""
    error = ref_rpm - speed_rpm
    derivative = (error - s[E_ASR_ERR]) / dt
    s[E_ASR_ERR] = error
    u = e.asr_p * error + e.asr_i * (s[E_ASR_INT] + error * dt) + e.asr_d * derivative
    if 0.0 < u < 100.0:
        s[E_ASR_INT] += error * dt  # anti-windup: integrate only while unsaturated
    return min(max(u, 0.0), 100.0)


@njit(cache=True, inline="always")
def engine_step(e, s, speed_rpm, throttle_pct, firing, starter_on, rev_control, rev_ref_rpm, dt):
    """Torque at the crankshaft for one step; ``firing`` False means fuel cut or ignition off.
    With ``rev_control`` the throttle comes from the revolution control to ``rev_ref_rpm``."""
    if rev_control:
        throttle_pct = revolution_control_pct(e, s, speed_rpm, rev_ref_rpm, dt)
    else:
        s[E_ASR_INT] = 0.0
        s[E_ASR_ERR] = 0.0
    fueled = firing and speed_rpm <= e.rev_limit_rpm
    cmd = throttle_pct if fueled else 0.0
    s[E_THROTTLE] = cmd
    raw, _ = interp2(e.rev_acc, e.cmd_axis, e.torque_map, speed_rpm, cmd, CLAMP)
    limit, _ = interp1(e.rev, e.max_torque, speed_rpm, CLAMP)
    raw = min(raw, limit)
    acc, _ = interp1(e.rev, e.accessory, speed_rpm, CLAMP)
    raw += acc
    k = N_ENGINE_STATE + int(s[E_POS])
    delayed = s[k]
    s[k] = raw
    s[E_POS] = (s[E_POS] + 1.0) % e.delay_steps
    s[E_LAG] += (delayed - s[E_LAG]) * dt / max(e.lag_s, dt)
    if starter_on:
        s[E_STARTER] = min(s[E_STARTER] + e.starter_nm / STARTER_RISE_S * dt, e.starter_nm)
    else:
        s[E_STARTER] = 0.0
    if fueled:
        flow, _ = interp2(e.fuel_rev, e.fuel_tq, e.fuel_map_l_h, speed_rpm, s[E_LAG], CLAMP)
        s[E_FUEL_L] += max(flow, 0.0) * dt / 3600.0
    return s[E_LAG] + s[E_STARTER]


# Table 2/3 engine outputs computed from the state at a logged step (not every step)
ENGINE_OUTPUTS = ("EgLossTq", "EgMaxTq", "EgDriveTq_woLoss", "Eg_Tq_map_sirei")


@njit(cache=True, inline="always")
def engine_outputs(e, s, speed_rpm, row, k):
    """``row[k:k + 4]`` = :data:`ENGINE_OUTPUTS`: the friction torque and the maximum torque at the
    speed (``eg_loss``, ``eg_max_trq``), the generated torque without the accessory loss, and the
    torque map's command (the throttle applied, %)."""
    accessory, _ = interp1(e.rev, e.accessory, speed_rpm, CLAMP)
    row[k], _ = interp1(e.rev, e.loss, speed_rpm, CLAMP)
    row[k + 1], _ = interp1(e.rev, e.max_torque, speed_rpm, CLAMP)
    row[k + 2] = s[E_LAG] + s[E_STARTER] - accessory
    row[k + 3] = s[E_THROTTLE]
