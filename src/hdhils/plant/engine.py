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

from hdhils.maps import CLAMP, along, along2, bracket, column, common_axis, on_axis

STARTER_RISE_S = 1.5  # Attached Sheet 3: the starter torque rises to ST_TQ in 1.5 s


class EngineParams(NamedTuple):
    """The engine's tables, all on one speed axis (``eg_rev_acc``, ``eg_rev`` and ``eg_fuel_rev``
    merged, :func:`hdhils.maps.on_axis`: the tables' values unchanged) so that a step finds the
    engine speed's interval once (:func:`speed_interval`)."""
    speed_axis: np.ndarray
    cmd_axis: np.ndarray
    torque_map: np.ndarray
    max_torque: np.ndarray
    accessory: np.ndarray
    fuel_tq: np.ndarray
    fuel_map_l_h: np.ndarray
    delay_steps: int
    lag_s: float
    starter_nm: float
    rev_limit_rpm: float
    asr_p: float
    asr_i: float
    asr_d: float
    loss: np.ndarray  # friction torque eg_loss, for the EgLossTq output


E_LAG, E_STARTER, E_FUEL_L, E_POS, E_ASR_INT, E_ASR_ERR, E_THROTTLE, N_ENGINE_STATE = range(8)


def compile_engine(ps) -> EngineParams:
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    speed = common_axis(a("eg_rev_acc"), a("eg_rev"), a("eg_fuel_rev"))
    on_speed = lambda name, axis: on_axis(a(name), a(axis), speed)  # noqa: E731
    delay_s = float(ps["eg_m_SIM"][0])  # §10-9: 0.01 s (the schedule of the sheets is constant)
    return EngineParams(speed, a("eg_tq"), on_speed("eg_tq_map", "eg_rev_acc"), on_speed("eg_max_trq", "eg_rev"),
                        on_speed("accessory_loss", "eg_rev"), a("eg_fuel_tq"),
                        on_speed("fuel_consumption", "eg_fuel_rev"),
                        max(1, int(round(delay_s / ps["stepsize"]))), float(ps["eg_j_SIM"][0]), float(ps["ST_TQ"]),
                        float(ps["Rev_limit"]), float(ps["adj_EngASR_PID_P"]), float(ps["adj_EngASR_PID_I"]),
                        float(ps["adj_EngASR_PID_D"]), on_speed("eg_loss", "eg_rev"))


def engine_state(e: EngineParams) -> np.ndarray:
    return np.zeros(N_ENGINE_STATE + e.delay_steps)


@njit(cache=True, inline="always")
def speed_interval(e, speed_rpm):
    """The engine speed's interval on the tables' axis, for the look-ups of one step."""
    return bracket(e.speed_axis, speed_rpm, CLAMP)


@njit(cache=True, inline="always")
def map_torque_nm(e, sb, throttle_pct):
    """The torque map at the speed interval ``sb`` and a throttle [%]."""
    return along2(e.torque_map, sb, bracket(e.cmd_axis, throttle_pct, CLAMP))


@njit(cache=True, inline="always")
def throttle_for_torque_pct(e, sb, torque_nm):
    """The throttle [%] at which the torque map gives ``torque_nm`` at the speed interval ``sb``
    (the map rises with the throttle; a torque beyond its range gives the end of the throttle axis).

    For a fixed speed the bilinear map is piecewise linear along the throttle axis, so the
    inverse is exact between the axis points.
    """
    n = e.cmd_axis.shape[0]
    prev = column(e.torque_map, sb, 0)
    if torque_nm <= prev:
        return e.cmd_axis[0]
    for j in range(1, n):
        cur = column(e.torque_map, sb, j)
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
def engine_step(e, s, speed_rpm, sb, throttle_pct, firing, starter_on, rev_control, rev_ref_rpm, dt):
    """Torque at the crankshaft for one step at ``speed_rpm`` (its interval ``sb``,
    :func:`speed_interval`); ``firing`` False means fuel cut or ignition off. With
    ``rev_control`` the throttle comes from the revolution control to ``rev_ref_rpm``."""
    if rev_control:
        throttle_pct = revolution_control_pct(e, s, speed_rpm, rev_ref_rpm, dt)
    else:
        s[E_ASR_INT] = 0.0
        s[E_ASR_ERR] = 0.0
    fueled = firing and speed_rpm <= e.rev_limit_rpm
    cmd = throttle_pct if fueled else 0.0
    s[E_THROTTLE] = cmd
    raw = min(map_torque_nm(e, sb, cmd), along(e.max_torque, sb)) + along(e.accessory, sb)
    pos = int(s[E_POS])
    delayed = s[N_ENGINE_STATE + pos]
    s[N_ENGINE_STATE + pos] = raw
    s[E_POS] = pos + 1 if pos + 1 < e.delay_steps else 0
    s[E_LAG] += (delayed - s[E_LAG]) * dt / max(e.lag_s, dt)
    if starter_on:
        s[E_STARTER] = min(s[E_STARTER] + e.starter_nm / STARTER_RISE_S * dt, e.starter_nm)
    else:
        s[E_STARTER] = 0.0
    if fueled:
        flow = along2(e.fuel_map_l_h, sb, bracket(e.fuel_tq, s[E_LAG], CLAMP))
        s[E_FUEL_L] += max(flow, 0.0) * dt / 3600.0
    return s[E_LAG] + s[E_STARTER]


# Table 2/3 engine outputs computed from the state at a logged step (not every step)
ENGINE_OUTPUTS = ("EgLossTq", "EgMaxTq", "EgDriveTq_woLoss", "Eg_Tq_map_sirei")


@njit(cache=True, inline="always")
def engine_outputs(e, s, speed_rpm, row, k):
    """``row[k:k + 4]`` = :data:`ENGINE_OUTPUTS`: the friction torque and the maximum torque at the
    speed (``eg_loss``, ``eg_max_trq``), the generated torque without the accessory loss, and the
    torque map's command (the throttle applied, %)."""
    sb = speed_interval(e, speed_rpm)
    row[k] = along(e.loss, sb)
    row[k + 1] = along(e.max_torque, sb)
    row[k + 2] = s[E_LAG] + s[E_STARTER] - along(e.accessory, sb)
    row[k + 3] = s[E_THROTTLE]
