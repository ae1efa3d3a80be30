"""Parallel HEV model for approval: the power train and the electric storage, stepped at a fixed
``stepsize`` (Kokujikan No. 281, Ch.1 §6; parameters of Attached Sheet 1).

This first version of the plant is the part the operation check in *replay* needs: it is driven
by the engine and motor output torques, the gear position, the clutch stroke and the mechanical
brake force, and computes the speeds, the running resistance and the battery. The engine and
motor command models (§6-1, §6-2 dynamics), the torsional shafts, the fluid coupling and the
reference ECU come next (see the open issue); their inputs are already named here.

Power train (§6-4 (2), (3)), four bodies:

* A, the engine: inertia ``j5``, drag ``cf5``;
* B, the transmission input side: ``j4 + jt`` and, turning with the motor (x ``tm_gear_ratio *
  mo_gear_ratio``), the motor ``motor_j`` and the speed-up gear ``reduce_j``; the motor torque
  reaches B through the speed-up gear with ``reduce_efficiency``. (``reduce_j`` at the motor's
  speed is the reading Attached Sheet 3 supports: on the motor alone in 2nd gear the sheet
  accelerates as this inertia predicts, 4 % slower than with ``reduce_j`` at the input speed x
  ``tm_gear_ratio``; docs/parallel_model_notes.md);
* D, the gearbox output and differential, at wheel speed: ``j2`` and ``gear_j`` x ``nf^2``;
* W, the wheels and vehicle body: ``j1``.

The clutch joins A and B with a capacity ``CL_q_1 / 100 * cl_TQ_MAX``; the gear joins B and D
with the ratio n x nf (n = 1 / ``gear_rate``), efficiency ``tm_efficiency * diff_efficiency``
(applied to the torque the gear carries, divided when the wheel drives the engine), and
synchronises a new gear with the capacity ``Sync_yoryo``. Each friction coupling is locked or
slips (friction torque at its capacity, against the slip); a slipping coupling locks when its slip
changes sign. The drive shaft joins D and W as a spring-damper (``k1``, ``c1``, Ch.1 §10-8). At
rest the wheel is held while the shaft torque does not exceed the static friction
``SEISHI_masatu_tq`` plus the brake. Running resistance: the Attached Sheets' load formula
(la + lb V + lc V^2) g plus m g sin(theta) (§6-4 (1); :mod:`hdhils.plant.vehicle`). The
propeller shaft and the clutch torsion spring (``k2``, ``k4``) are not in this version.

Electric (§6-2, §6-3): the motor's command is found from its torque on the torque map at the
present speed and voltage, the electric power read from the power map there, and the battery
current is the one that gives that power at the terminals (P = (Vo - Ri I) I), with SOC by
coulomb count. The voltage used for the maps is the previous step's terminal voltage.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from hdhils.maps import CLAMP, interp1
from hdhils.plant.battery import current_for_power_a, soc_step_pct, terminal_voltage_v
from hdhils.plant.motor import operating_point
from hdhils.plant.shaft import shaft_torque_nm
from hdhils.plant.vehicle import gradient_rad, sheet_load_n

RPM = 60.0 / (2.0 * math.pi)  # (r/min) / (rad/s)


class ParallelParams(NamedTuple):
    dt: float
    g: float
    mass_kg: float
    rd: float
    la: float
    lb: float
    lc: float
    static_friction_nm: float
    cf1: float
    j_engine: float
    cf5: float
    j_input: float
    j_wheel: float
    j_diff: float
    k_drive_shaft: float
    c_drive_shaft: float
    nf: float
    diff_eff: float
    shift_axis: np.ndarray
    gear_rate: np.ndarray
    gear_j: np.ndarray
    tm_eff: np.ndarray
    motor_ratio: float
    reduce_eff: float
    clutch_max_nm: float
    sync_nm: float
    soc_axis: np.ndarray
    ov_dis: np.ndarray
    ov_ch: np.ndarray
    r_dis: np.ndarray
    r_ch: np.ndarray
    capacity_ah: float
    acc_v_axis: np.ndarray
    acc_current_a: np.ndarray
    m_speed: np.ndarray
    m_ref: np.ndarray
    m_vol: np.ndarray
    m_tq_drive: np.ndarray
    m_tq_regen: np.ndarray
    m_p_drive_w: np.ndarray
    m_p_regen_w: np.ndarray


def compile_parallel(ps) -> ParallelParams:
    """The kernel-ready record of a parallel parameter set (Attached Sheet 1 layout)."""
    if ps.model != "parallel":
        raise ValueError("compile_parallel needs a parallel parameter set")
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    motor_ratio = ps["tm_gear_ratio"] * ps["mo_gear_ratio"] * ps["mo_gear_ratio_in"]
    return ParallelParams(
        dt=ps["stepsize"], g=ps["g"], mass_kg=ps["ms"], rd=ps["rd"], la=ps["la"], lb=ps["lb"], lc=ps["lc"],
        static_friction_nm=ps["SEISHI_masatu_tq"], cf1=ps["cf1"], j_engine=ps["j5"], cf5=ps["cf5"],
        j_input=ps["j4"] + ps["jt"] + ps["reduce_j"] * motor_ratio ** 2 + ps["motor_j"] * motor_ratio ** 2,
        j_wheel=ps["j1"], j_diff=ps["j2"], k_drive_shaft=ps["k1"], c_drive_shaft=ps["c1"], nf=ps["nf"],
        diff_eff=ps["diff_efficiency"],
        shift_axis=a("shift_p"), gear_rate=a("gear_rate"), gear_j=a("gear_j"), tm_eff=a("tm_efficiency"),
        motor_ratio=motor_ratio, reduce_eff=ps["reduce_efficiency"], clutch_max_nm=ps["cl_TQ_MAX"],
        sync_nm=ps["Sync_yoryo"], soc_axis=a("SOC"), ov_dis=a("disch_open_voltage"), ov_ch=a("ch_open_voltage"),
        r_dis=a("disch_inside_resi"), r_ch=a("ch_inside_resi"), capacity_ah=ps["batt_capacity"],
        acc_v_axis=a("vol_accessory"), acc_current_a=a("curr_accessory1") + a("curr_accessory2"),
        m_speed=a("motor_speed"), m_ref=a("motor_ref"), m_vol=a("motor_vol"), m_tq_drive=a("motor_tq_drive"),
        m_tq_regen=a("motor_tq_reduction"), m_p_drive_w=a("motor_elepower_drive"),  # W in Attached Sheet 1
        m_p_regen_w=a("motor_elepower_reduction"))


# ---- state: one float64 vector
W_ENGINE, W_INPUT, W_WHEEL, SOC, V_TERMINAL, CLUTCH_LOCKED, GEAR_LOCKED, GEAR_PREV, DISTANCE_M, AH_OUT, \
    W_DIFF, TWIST_DRIVE_SHAFT, N_STATE = range(13)
STATE_COMPONENTS = ("engine speed", "transmission input speed", "vehicle (wheel) speed", "battery SOC",
                    "battery voltage", "clutch", "gear", "gear", "vehicle distance", "battery coulomb count",
                    "differential speed", "drive shaft twist")
# ---- inputs: held or ramped over a chunk
IN_ENGINE_TQ, IN_MOTOR_TQ, IN_SHIFT, IN_CLUTCH_PCT, IN_BRAKE_N, IN_SLOPE_PCT, N_INPUT = range(7)
# ---- logged outputs (Table 2 names where the table has them)
OUTPUTS = ("Speed_Out", "Ne_rpm_Out", "Ni_rpm", "No_rpm", "Motor_Rev", "Motor_Tq", "Eng_Tq", "RESS_Current",
           "RESS_Voltage", "RESS_SOC", "RESS_Power", "Motor_Power", "Distance", "KASOKUDO", "RL_N_Out", "shift_p",
           "BR_TQ_N", "CL_q_1")
N_OUTPUT = len(OUTPUTS)


def initial_state(p: ParallelParams, soc_pct: float, shift_p: float, speed_kmh: float = 0.0,
                  grade_pct: float = 0.0) -> np.ndarray:
    """At rest, or (``speed_kmh`` > 0) rolling in ``shift_p`` with the clutch closed, the engine at the
    input shaft's speed and the drive shaft twisted by the running resistance at that speed."""
    x = np.zeros(N_STATE)
    x[SOC] = soc_pct
    x[V_TERMINAL] = float(np.interp(soc_pct, p.soc_axis, p.ov_dis))
    x[GEAR_PREV] = shift_p
    x[GEAR_LOCKED] = 1.0
    if speed_kmh > 0.0:
        k = int(np.flatnonzero(p.shift_axis == shift_p)[0])
        w_wheel = speed_kmh / 3.6 / p.rd
        x[W_WHEEL] = x[W_DIFF] = w_wheel
        x[W_INPUT] = x[W_ENGINE] = w_wheel * p.nf / p.gear_rate[k]
        x[CLUTCH_LOCKED] = 1.0
        resist_nm = sheet_load_n(speed_kmh, p.la, p.lb, p.lc, p.mass_kg, gradient_rad(grade_pct), p.g) * p.rd \
            + p.cf1 * w_wheel
        x[TWIST_DRIVE_SHAFT] = resist_nm / p.k_drive_shaft
    return x


def initial_outputs(row: np.ndarray, p: ParallelParams, x: np.ndarray, shift_p: float) -> None:
    """The outputs known before the first step: speeds, SOC, terminal voltage, gear."""
    for name, value in (("Speed_Out", x[W_WHEEL] * p.rd * 3.6), ("Ne_rpm_Out", x[W_ENGINE] * RPM),
                        ("Ni_rpm", x[W_INPUT] * RPM), ("No_rpm", x[W_DIFF] * p.nf * RPM),
                        ("Motor_Rev", x[W_INPUT] * p.motor_ratio * RPM), ("RESS_SOC", x[SOC]),
                        ("RESS_Voltage", x[V_TERMINAL]), ("shift_p", shift_p)):
        row[OUTPUTS.index(name)] = value


@njit(cache=True, inline="always")
def through_gear(torque, ratio, eff):
    """Torque at the wheel side of a gear carrying ``torque`` on its input side."""
    return ratio * torque * (eff if torque >= 0.0 else 1.0 / eff)


@njit(cache=True, inline="always")
def motor_at_input(t_m, motor_ratio, reduce_eff):
    """Motor torque as the transmission input sees it, through the speed-up gear and its losses."""
    return t_m * motor_ratio * (reduce_eff if t_m >= 0.0 else 1.0 / reduce_eff)


@njit(cache=True, inline="always")
def _gear_index(axis, shift):
    for k in range(axis.shape[0]):
        if axis[k] == shift:
            return k
    return -1


@njit(cache=True, inline="always")  # a call would copy the parameter record's ~20 arrays every step
def _step(p, x, u, out_row, write):
    """One fixed step driven by the engine and motor output torques in ``u`` (replay)."""
    return powertrain_step(p, x, u[0], u[1], u[2], u[3], u[4], u[5], out_row, write)


@njit(cache=True, inline="always")
def powertrain_step(p, x, t_e, t_m, shift, clutch_pct, brake_n, slope_pct, out_row, write):
    """One fixed step of the power train and the battery for given engine and motor output torques;
    ``out_row`` gets the outputs if ``write``. Returns 0, or 1 + the index of the first state that
    became NaN or Inf (the step is then void)."""
    dt = p.dt
    k = _gear_index(p.shift_axis, shift)
    if k < 0:
        raise ValueError("shift position not on the shift_p axis")
    if shift != x[GEAR_PREV]:
        x[GEAR_LOCKED] = 0.0  # a new gear is synchronised first
        x[GEAR_PREV] = shift
    rate = p.gear_rate[k]
    ratio = p.nf / rate if rate > 0.0 else 0.0  # input speed / wheel speed
    eff = p.tm_eff[k] * p.diff_eff
    w_a, w_b, w_d, w_w = x[W_ENGINE], x[W_INPUT], x[W_DIFF], x[W_WHEEL]
    j_a, j_b, j_d, j_w = p.j_engine, p.j_input, p.j_diff + p.gear_j[k] * p.nf * p.nf, p.j_wheel

    # external torques on each body; the drive shaft (Ch.1 §10-8) joins the differential D and the wheel W
    ta = t_e - p.cf5 * w_a
    tb = motor_at_input(t_m, p.motor_ratio, p.reduce_eff)
    t_shaft = shaft_torque_nm(x[TWIST_DRIVE_SHAFT], w_d, w_w, p.k_drive_shaft, p.c_drive_shaft)
    v_kmh = w_w * p.rd * 3.6
    theta = gradient_rad(slope_pct)
    resist_n = sheet_load_n(v_kmh, p.la, p.lb, p.lc, p.mass_kg, theta, p.g)
    t_resist = resist_n * p.rd + p.cf1 * w_w
    t_brake = brake_n * p.rd
    cap_cl = clutch_pct / 100.0 * p.clutch_max_nm
    gear_open = ratio == 0.0

    clutch_locked = x[CLUTCH_LOCKED] > 0.5 and cap_cl > 0.0
    gear_locked = x[GEAR_LOCKED] > 0.5 and not gear_open
    # torques the friction couplings carry while slipping (against the slip)
    t_cl = cap_cl * (1.0 if w_a > w_b else -1.0 if w_a < w_b else 0.0)
    slip_g = w_b - ratio * w_d
    t_g = 0.0 if gear_open else p.sync_nm * (1.0 if slip_g > 0.0 else -1.0 if slip_g < 0.0 else 0.0)

    for _ in range(2):  # a locked clutch that cannot hold is re-solved slipping
        drive = (ta if clutch_locked else t_cl) + tb  # torque into the input side from A and the motor
        j_in = j_b + (j_a if clutch_locked else 0.0)
        if gear_locked:
            e = eff
            acc_d = (through_gear(drive, ratio, e) - t_shaft) / (j_d + ratio * ratio * e * j_in)
            if drive - j_in * ratio * acc_d < 0.0:  # the wheel drives the input side: losses act the other way
                e = 1.0 / eff
                acc_d = (through_gear(drive, ratio, e) - t_shaft) / (j_d + ratio * ratio * e * j_in)
            acc_b = ratio * acc_d
        else:
            acc_b = (drive - t_g) / j_in
            acc_d = (through_gear(t_g, ratio, eff) - t_shaft) / j_d
        acc_a = acc_b if clutch_locked else (ta - t_cl) / j_a
        if clutch_locked and abs(ta - j_a * acc_a) > cap_cl:
            clutch_locked = False
            continue
        break

    # the wheel: the shaft drives it against the running resistance and the brake; at rest it is held
    # while the shaft torque is within the static friction plus the brake
    acc_w = (t_shaft - t_resist - t_brake) / j_w
    if w_w <= 0.0 and t_shaft <= p.static_friction_nm + t_brake:
        acc_w = 0.0

    w_a_new = max(w_a + acc_a * dt, 0.0)
    w_b_new = w_b + acc_b * dt
    w_d_new = w_d + acc_d * dt
    w_w_new = max(w_w + acc_w * dt, 0.0)
    if gear_locked:
        w_b_new = ratio * w_d_new
    if clutch_locked:
        if w_b_new < 0.0:  # the engine cannot turn backwards: the clutch slips instead
            clutch_locked = False
            w_a_new = 0.0
        else:
            w_a_new = w_b_new
    # slipping couplings lock when their slip changes sign
    if not clutch_locked and cap_cl > 0.0 and (w_a - w_b) * (w_a_new - w_b_new) <= 0.0:
        if gear_locked:
            w_a_new = w_b_new
        else:
            w_a_new = w_b_new = (j_a * w_a_new + j_b * w_b_new) / (j_a + j_b)
        clutch_locked = True
    if not gear_locked and not gear_open and (w_b - ratio * w_d) * (w_b_new - ratio * w_d_new) <= 0.0:
        w_b_new = ratio * w_d_new
        if clutch_locked:
            w_a_new = w_b_new
        gear_locked = True
    for j, w_new in ((W_ENGINE, w_a_new), (W_INPUT, w_b_new), (W_DIFF, w_d_new), (W_WHEEL, w_w_new)):
        if not math.isfinite(w_new):
            return 1 + j
    x[TWIST_DRIVE_SHAFT] += (w_d_new - w_w_new) * dt
    x[W_ENGINE], x[W_INPUT], x[W_DIFF], x[W_WHEEL] = w_a_new, w_b_new, w_d_new, w_w_new
    x[CLUTCH_LOCKED] = 1.0 if clutch_locked else 0.0
    x[GEAR_LOCKED] = 1.0 if gear_locked else 0.0
    x[DISTANCE_M] += w_w_new * p.rd * dt

    # motor and battery
    motor_rpm = w_b_new * p.motor_ratio * RPM
    volt = x[V_TERMINAL]
    if t_m >= 0.0:
        cmd, p_motor, _ = operating_point(p.m_speed, p.m_ref, p.m_vol, p.m_tq_drive, p.m_p_drive_w, motor_rpm,
                                          volt, t_m)
    else:
        cmd, p_motor, _ = operating_point(p.m_speed, p.m_ref, p.m_vol, p.m_tq_regen, p.m_p_regen_w, motor_rpm,
                                          volt, t_m)
    i_acc, _ = interp1(p.acc_v_axis, p.acc_current_a, volt, CLAMP)
    p_batt = p_motor + i_acc * volt
    soc = x[SOC]
    if p_batt >= 0.0:
        vo, _ = interp1(p.soc_axis, p.ov_dis, soc, CLAMP)
        ri, _ = interp1(p.soc_axis, p.r_dis, soc, CLAMP)
    else:
        vo, _ = interp1(p.soc_axis, p.ov_ch, soc, CLAMP)
        ri, _ = interp1(p.soc_axis, p.r_ch, soc, CLAMP)
    current, _ = current_for_power_a(p_batt, vo, ri)
    volt = terminal_voltage_v(vo, ri, current)
    x[V_TERMINAL] = volt
    x[SOC] = soc_step_pct(soc, current, dt, p.capacity_ah)
    x[AH_OUT] += current * dt / 3600.0

    if write:
        out_row[0] = w_w_new * p.rd * 3.6
        out_row[1] = w_a_new * RPM
        out_row[2] = w_b_new * RPM
        out_row[3] = w_d_new * p.nf * RPM
        out_row[4] = motor_rpm
        out_row[5] = t_m
        out_row[6] = t_e
        out_row[7] = current
        out_row[8] = volt
        out_row[9] = x[SOC]
        out_row[10] = volt * current
        out_row[11] = p_motor
        out_row[12] = x[DISTANCE_M] / 1000.0
        out_row[13] = acc_w * p.rd
        out_row[14] = resist_n
        out_row[15] = shift
        out_row[16] = brake_n
        out_row[17] = clutch_pct
    for j in range(N_STATE):
        if not math.isfinite(x[j]):
            return j + 1
    if x[SOC] < 0.0 or x[SOC] > 100.0:
        return 1 + N_STATE  # the battery left its range: a run beyond 0-100 % SOC means nothing
    return 0


@njit(cache=True)
def advance(p, x, u0, u1, n_steps, log_every, log, log_pos):
    """Advance ``n_steps`` fixed steps with the inputs ramped linearly from ``u0`` to ``u1``;
    every ``log_every`` steps one row of outputs goes to ``log[log_pos]``.

    Returns (next log row, status, steps done): status 0, or 1 + the index of the state that
    became NaN or Inf, in which case the run stops after that step.
    """
    u = np.empty(N_INPUT)
    row = np.empty(N_OUTPUT)
    for s in range(n_steps):
        w = (s + 1) / n_steps
        for j in range(N_INPUT):
            u[j] = u0[j] + w * (u1[j] - u0[j])
        u[IN_SHIFT] = u0[IN_SHIFT] if s + 1 < n_steps else u1[IN_SHIFT]  # a gear position does not ramp
        write = (s + 1) % log_every == 0
        status = _step(p, x, u, row, write)
        if status:
            return log_pos, status, s + 1
        if write:
            log[log_pos, :] = row
            log_pos += 1
    return log_pos, 0, n_steps


def check_status(status: int, time_s: float) -> None:
    """Turn a non-zero :func:`advance` status into an error naming the time and the component."""
    if not status:
        return
    from hdhils.errors import HdhilsError

    if status == 1 + N_STATE:
        raise HdhilsError(f"simulation stopped at t = {time_s:.4f} s: the battery SOC left 0-100 %")
    raise HdhilsError(f"simulation stopped at t = {time_s:.4f} s: the {STATE_COMPONENTS[status - 1]} state "
                      f"became NaN or Inf")
