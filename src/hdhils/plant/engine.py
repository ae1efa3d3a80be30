"""Engine model (Kokujikan No. 281, Ch.1 §6-1, §10-9; inputs and outputs of Tables 2 and 3).

The generated torque is read from the torque map over speed and command (throttle %, the ACC
switch's throttle mode; :func:`command_throttle_pct` turns a torque [Nm] or injection [mm3/st]
command into the throttle that gives it), limited by the maximum-torque curve and, when the torque
limit function is used and demanded (``Tq_limit_switch``, ``Tq_limit_demand``), by the torque-limit
map at the demanded rate (``eg_tq_limit_map`` over ``eg_rev`` x ``eg_tq_lim_rate``), with the
accessory friction added (``accessory_loss``). With the exhaust brake (``EXHB_In``) the map is
``eg_tq_exbr_map``. Fuel cut or ignition off reads the map at 0 % (the friction torque). The
torque passes the response delay block of §10-9: a dead time (0.01 s) and a first-order lag
(time constant 0.01 s). While the starter is on, the starter torque rises at ``ST_TQ`` per 1.5 s
up to ``ST_TQ`` (the rate Attached Sheet 3 shows: 13.31 Nm per 0.1 s). Fuel flow is read from
the fuel map at the engine's speed and torque and integrated.

Speed governors, all by the PID constants ``adj_EngASR_PID_P/I/D`` (% of throttle per r/min,
per r/min·s and per r/min/s, the integral held while the output is saturated or not in control):

* revolution control (``Rev_control_demand``): the throttle follows the PID on the error to the
  demanded speed in place of the command;
* idle-speed control (§6-1 "the idle revolution speed can be adjusted by the input for
  adjustment"): while firing and not cranking or under revolution control, the throttle is at
  least the PID's on the error to the idle speed (the lowest non-zero ``eg_rev`` plus
  ``Idl_rpm_adjust``). Where one hands over to the other at the idle speed (a vehicle coming to
  rest declutched, or moving off), the integral goes on (bumpless);
* revolution limit (``Rev_limit_demand``): the throttle is at most the PID's on the error to
  ``Rev_limit``. Above ``Rev_limit`` the fuel is cut in any case.

The switches that the reference ECUs hold fixed for a run (Table 4's sample: exhaust brake off,
torque limit function used but not demanded, no revolution limit demand, no idle adjustment) are
fields of the compiled record (:func:`compile_engine`), not inputs of a step.

State (a float64 vector, :data:`N_ENGINE_STATE` + the dead-time buffer): lagged torque, starter
torque, fuel used [L], buffer position, the three governors' integrals and last errors, the
throttle applied [%], the command before the governors [%], the idle-speed control's throttle
[%], buffer.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.errors import HdhilsError
from hdhils.maps import CLAMP, along, along2, bracket, common_axis, inverse_along, on_axis

STARTER_RISE_S = 1.5  # Attached Sheet 3: the starter torque rises to ST_TQ in 1.5 s
# Sireikaido's units (Table 2: "Torque command value Nm, also %, mm3/st, etc."), for command_throttle_pct
COMMAND_PCT, COMMAND_NM, COMMAND_MM3_ST = 0, 1, 2


class EngineParams(NamedTuple):
    """The engine's tables, all on one speed axis (``eg_rev_acc``, ``eg_rev`` and ``eg_fuel_rev``
    merged, :func:`hdhils.maps.on_axis`: the tables' values unchanged) so that a step finds the
    engine speed's interval once (:func:`speed_interval`)."""
    speed_axis: np.ndarray
    cmd_axis: np.ndarray
    torque_map: np.ndarray  # eg_tq_map, or eg_tq_exbr_map with the exhaust brake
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
    exhaust_brake: bool
    torque_limited: bool  # Tq_limit_switch used and Tq_limit_demand on
    torque_limit: np.ndarray  # eg_tq_limit_map at the demanded rate, on the speed axis
    idle_rpm: float  # the idle-speed control's target: the lowest non-zero eg_rev + Idl_rpm_adjust
    rev_limited: bool  # Rev_limit_demand
    reference_nm: float  # the largest eg_max_trq, the "rate" outputs' reference
    isc_axis: np.ndarray  # isc
    # acc_rev_map, idle_rev_map [mm3/st] over eg_idle_ref x isc, read at the idle speed (fixed for a run)
    demand_injection: np.ndarray
    idle_injection: np.ndarray
    strokes_per_rev: float  # cylinder / 2 (four-stroke), 0 when the set has no cylinder count


(E_LAG, E_STARTER, E_FUEL_L, E_POS, E_ASR_INT, E_ASR_ERR, E_ASR_REF, E_ISC_INT, E_ISC_ERR, E_LIM_INT, E_LIM_ERR,
 E_THROTTLE, E_COMMAND, E_ISC, N_ENGINE_STATE) = range(15)


def idle_speed_rpm(ps, idle_adjust_rpm: float = 0.0) -> float:
    """The idle speed: the lowest non-zero ``eg_rev`` (570 r/min in Attached Sheets 1 and 2, the
    speed Sheet 3's engine idles at) plus the idle-speed adjustment input ``Idl_rpm_adjust``."""
    eg_rev = np.asarray(ps["eg_rev"], dtype=np.float64)
    return float(eg_rev[eg_rev > 0.0][0]) + float(idle_adjust_rpm)


def compile_engine(ps, *, exhaust_brake: bool = False, torque_limit_switch: bool = True,
                   torque_limit_demand: bool = False, torque_limit_rate_pct: float = 100.0,
                   rev_limit_demand: bool = False, idle_adjust_rpm: float = 0.0) -> EngineParams:
    """The engine's record, with the Table 2/3 switches a run holds fixed (defaults: Table 4's
    sample). ``torque_limit_rate_pct`` is ``Tq_limit_rate`` in % (Table 4's unit) of the map's
    0-1 rate axis; ``torque_limit_demand`` True means the limit is demanded (Table 2's ON; Table 4
    writes the signal's coding as "0: Yes 1: No")."""
    if not 0.0 <= torque_limit_rate_pct <= 100.0:
        raise HdhilsError(f"Tq_limit_rate: expected 0-100 %, found {torque_limit_rate_pct:g}")
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    speed = common_axis(a("eg_rev_acc"), a("eg_rev"), a("eg_fuel_rev"))
    on_speed = lambda name, axis: on_axis(a(name), a(axis), speed)  # noqa: E731
    delay_s = float(ps["eg_m_SIM"][0])  # §10-9: 0.01 s (the schedule of the sheets is constant)
    limit = on_speed("eg_tq_limit_map", "eg_rev")
    rate = torque_limit_rate_pct / 100.0
    limit_curve = np.array([np.interp(rate, a("eg_tq_lim_rate"), row) for row in limit])
    idle_rpm = idle_speed_rpm(ps, idle_adjust_rpm)
    at_idle = lambda name: np.array([np.interp(idle_rpm, a("eg_idle_ref"), col) for col in a(name).T])  # noqa: E731
    return record(EngineParams,
                  speed, a("eg_tq"), on_speed("eg_tq_exbr_map" if exhaust_brake else "eg_tq_map", "eg_rev_acc"),
                  on_speed("eg_max_trq", "eg_rev"), on_speed("accessory_loss", "eg_rev"), a("eg_fuel_tq"),
                  on_speed("fuel_consumption", "eg_fuel_rev"),
                  max(1, int(round(delay_s / ps["stepsize"]))), float(ps["eg_j_SIM"][0]), float(ps["ST_TQ"]),
                  float(ps["Rev_limit"]), float(ps["adj_EngASR_PID_P"]), float(ps["adj_EngASR_PID_I"]),
                  float(ps["adj_EngASR_PID_D"]), on_speed("eg_loss", "eg_rev"), bool(exhaust_brake),
                  bool(torque_limit_switch and torque_limit_demand), limit_curve,
                  idle_rpm, bool(rev_limit_demand),
                  float(np.max(a("eg_max_trq"))), a("isc"), at_idle("acc_rev_map"), at_idle("idle_rev_map"),
                  float(ps["cylinder"]) / 2.0 if "cylinder" in ps else 0.0)


def engine_state(e: EngineParams) -> np.ndarray:
    return np.zeros(N_ENGINE_STATE + e.delay_steps)


@inlined
def speed_interval(e, speed_rpm):
    """The engine speed's interval on the tables' axis, for the look-ups of one step."""
    return bracket(e.speed_axis, speed_rpm, CLAMP)


@inlined
def map_torque_nm(e, sb, throttle_pct):
    """The torque map at the speed interval ``sb`` and a throttle [%]."""
    return along2(e.torque_map, sb, bracket(e.cmd_axis, throttle_pct, CLAMP))


def torque_column(e: EngineParams, throttle_pct: float) -> np.ndarray:
    """The torque map at a fixed throttle along the speed axis: ``along(column, sb)`` is
    :func:`map_torque_nm` at that throttle to the bit (the same operations, the throttle's interval
    found once), for a controller that reads the map at fixed throttles every step. The interval is
    :func:`hdhils.maps.bracket`'s, found here without calling compiled code (loading it from the
    cache would cost a run ~0.5 s)."""
    axis = e.cmd_axis
    j0 = int(min(max(np.searchsorted(axis, throttle_pct, side="right") - 1, 0), max(axis.size - 2, 0)))
    j1 = min(j0 + 1, axis.size - 1)
    u = 0.0 if j1 == j0 else min(max((throttle_pct - axis[j0]) / (axis[j1] - axis[j0]), 0.0), 1.0)
    v = e.torque_map
    return np.ascontiguousarray(v[:, j0] + u * (v[:, j1] - v[:, j0]))


@inlined
def throttle_for_torque_pct(e, sb, torque_nm):
    """The throttle [%] at which the torque map gives ``torque_nm`` at the speed interval ``sb``
    (the map rises with the throttle; a torque beyond its range gives the end of the throttle axis;
    exact between the axis points, :func:`hdhils.maps.inverse_along`)."""
    return inverse_along(e.torque_map, sb, e.cmd_axis, torque_nm)


@inlined
def command_throttle_pct(e, sb, speed_rpm, command, unit):
    """The throttle [%] for a command in ``unit`` (Table 2 ``Sireikaido`` with the ``ACC switch``):
    ``COMMAND_PCT`` a throttle, ``COMMAND_NM`` an engine torque (the throttle at which the torque
    map gives it), ``COMMAND_MM3_ST`` an injection amount per stroke (the fuel flow
    ``command * speed / 60 * cylinder / 2 * 3600 / 10^6`` L/h, the torque at which the fuel map gives
    that flow at the speed, then its throttle; the fuel map's note in Attached Sheet 1 reads
    10^6/360 where the dimensions give 10^6/3600). A torque or flow beyond a map's range gives the
    end of its axis. The series set (Attached Sheet 2) has no ``cylinder``: no injection command."""
    if unit == COMMAND_PCT:
        return min(max(command, 0.0), 100.0)
    if unit == COMMAND_NM:
        return throttle_for_torque_pct(e, sb, command)
    if e.strokes_per_rev <= 0.0:
        raise ValueError("an injection command needs the parameter set's cylinder count (cylinder)")
    flow_l_h = command * speed_rpm / 60.0 * e.strokes_per_rev * 3600.0 / 1e6
    return throttle_for_torque_pct(e, sb, inverse_along(e.fuel_map_l_h, sb, e.fuel_tq, flow_l_h))


@inlined
def governor_pct(e, s, k, speed_rpm, ref_rpm, floor_pct, ceiling_pct, dt):
    """Throttle [%] of a speed governor: the PID (``adj_EngASR_PID_*``) on ``ref_rpm - speed_rpm``,
    its integral and last error in ``s[k]``, ``s[k + 1]``, within ``floor_pct``-``ceiling_pct``
    (anti-windup: the integral moves only while the PID is inside them, i.e. in control)."""
    error = ref_rpm - speed_rpm
    derivative = (error - s[k + 1]) / dt
    s[k + 1] = error
    u = e.asr_p * error + e.asr_i * (s[k] + error * dt) + e.asr_d * derivative
    if floor_pct < u < ceiling_pct:
        s[k] += error * dt
    return min(max(u, floor_pct), ceiling_pct)


@inlined
def engine_step(e, s, speed_rpm, sb, throttle_pct, firing, starter_on, rev_control, rev_ref_rpm, dt):
    """Torque at the crankshaft for one step at ``speed_rpm`` (its interval ``sb``,
    :func:`speed_interval`); ``firing`` False means fuel cut or ignition off. With
    ``rev_control`` the throttle comes from the revolution control to ``rev_ref_rpm``; otherwise
    the idle-speed control keeps it from falling below what holds the idle speed."""
    s[E_COMMAND] = throttle_pct
    isc = 0.0
    if rev_control:
        if s[E_ASR_REF] == 0.0 and rev_ref_rpm == e.idle_rpm:  # from the idle-speed control, bumpless
            s[E_ASR_INT], s[E_ASR_ERR] = s[E_ISC_INT], s[E_ISC_ERR]
        throttle_pct = governor_pct(e, s, E_ASR_INT, speed_rpm, rev_ref_rpm, 0.0, 100.0, dt)
        s[E_ASR_REF] = rev_ref_rpm
    else:
        if s[E_ASR_REF] != 0.0:  # the revolution control has just ended
            if s[E_ASR_REF] == e.idle_rpm:  # at the idle speed: the idle-speed control goes on bumpless
                s[E_ISC_INT], s[E_ISC_ERR] = s[E_ASR_INT], s[E_ASR_ERR]
            else:
                s[E_ISC_INT] = s[E_ISC_ERR] = 0.0
            s[E_ASR_INT] = s[E_ASR_ERR] = s[E_ASR_REF] = 0.0
        if firing and not starter_on:
            throttle_pct = min(max(throttle_pct, 0.0), 100.0)
            isc = governor_pct(e, s, E_ISC_INT, speed_rpm, e.idle_rpm, throttle_pct, 100.0, dt)
            if isc > throttle_pct:
                throttle_pct = isc
            else:
                isc = 0.0
        else:
            s[E_ISC_INT] = s[E_ISC_ERR] = 0.0
    if e.rev_limited:
        throttle_pct = governor_pct(e, s, E_LIM_INT, speed_rpm, e.rev_limit_rpm, 0.0, throttle_pct, dt)
    s[E_ISC] = isc
    fueled = firing and speed_rpm <= e.rev_limit_rpm
    cmd = throttle_pct if fueled else 0.0
    s[E_THROTTLE] = cmd
    generated = min(map_torque_nm(e, sb, cmd), along(e.max_torque, sb))
    if e.torque_limited:
        generated = min(generated, along(e.torque_limit, sb))
    raw = generated + along(e.accessory, sb)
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
ENGINE_OUTPUTS = ("EgLossTq", "EgMaxTq", "EgDriveTq_woLoss", "Eg_Tq_map_sirei", "Eng_Tq_rate", "Eng_Tq_rate2",
                  "Loss_Tq_rate", "Loss_Tq_rate2", "Driver_demand_rate", "DRV_demand_Inj", "ISC")


@inlined
def _share(torque_nm, of_nm):
    return torque_nm / of_nm if of_nm > 0.0 else 0.0


@inlined
def engine_outputs(e, s, speed_rpm, row, k):
    """``row[k:k + 11]`` = :data:`ENGINE_OUTPUTS` (readings of names the document does not define
    further, docs/engine_model_notes.md):

    * the friction torque and the maximum torque at the speed (``eg_loss``, ``eg_max_trq``), the
      generated torque without the accessory loss, the torque map's command (the throttle applied, %);
    * the rates (fractions): the engine's own torque (the lagged map torque, without the starter)
      and the friction torque (as a positive amount) over the maximum torque at the present speed
      (``Eng_Tq_rate``, ``Loss_Tq_rate``) and over the reference torque, the largest
      ``eg_max_trq`` (``..._rate2``); the driver demand torque rate, the torque map at the command
      before the governors over the maximum torque at the speed, within 0-1 (Table 4's range);
    * the injection amounts [mm3/st] of the maps as Attached Sheets 1 and 2 describe them, over
      ``eg_idle_ref`` (the idle-speed command, here the idle-speed control's target) and ``isc``
      (a throttle): ``acc_rev_map`` at the command (``DRV_demand_Inj``), ``idle_rev_map`` at the
      idle-speed control's throttle (``ISC``; 0 while it is not in control).
    """
    sb = speed_interval(e, speed_rpm)
    max_nm = along(e.max_torque, sb)
    friction = -along(e.loss, sb)
    row[k] = -friction
    row[k + 1] = max_nm
    row[k + 2] = s[E_LAG] + s[E_STARTER] - along(e.accessory, sb)
    row[k + 3] = s[E_THROTTLE]
    row[k + 4] = _share(s[E_LAG], max_nm)
    row[k + 5] = _share(s[E_LAG], e.reference_nm)
    row[k + 6] = _share(friction, max_nm)
    row[k + 7] = _share(friction, e.reference_nm)
    demand = min(map_torque_nm(e, sb, min(max(s[E_COMMAND], 0.0), 100.0)), max_nm)
    row[k + 8] = min(max(_share(demand, max_nm), 0.0), 1.0)
    row[k + 9] = along(e.demand_injection, bracket(e.isc_axis, s[E_COMMAND], CLAMP))
    row[k + 10] = along(e.idle_injection, bracket(e.isc_axis, s[E_ISC], CLAMP))
