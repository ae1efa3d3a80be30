"""Reference ECU model for SILS, parallel HEV (Kokujikan No. 281, Ch.1 §7).

The document gives no logic for the reference ECU; these rules are inferred from Attached
Sheet 3 and checked against it numerically (docs/parallel_model_notes.md):

* gear by vehicle speed, the same thresholds up and down: 20, 30, 40, 50 km/h between gears
  2|3, 3|4, 4|5, 5|6 (start in 2); during a shift the clutch opens for ``ch_time_tm_MT``;
* launch on the motor alone; the engine is started (starter on, clutch open) once the vehicle
  reaches 15 km/h under traction, runs at a throttle of 50 % while driving, and the clutch closes
  when the engine speed has reached the transmission input speed;
* traction: the motor adds what the driver demands beyond the engine, up to 85 Nm (the cap the
  sheet shows) and the motor's limits; when engine (at 50 %) and motor together fall short, the
  throttle rises towards 100 % (not seen in the sheet, needed on real cycles);
* braking: the engine stays engaged with fuel cut (its friction brakes) while the input speed
  is above the idle speed, and idles once declutched, the motor regenerates up to its limit, the mechanical brake takes the
  rest;
* state of charge: assist only above 20 % and regeneration only below 90 % (not from the
  sheet; ``SOC_WINDOW_PCT``); below 20 % the engine starts at once and launches the vehicle
  through the slipping clutch;
* at rest: clutch open, the engine idling (a proportional idle-speed control to the lowest
  non-zero speed of ``eg_rev``, 570 r/min in Attached Sheet 1), the brake holding the vehicle.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


# Not from Attached Sheet 3 (45 s never leave 45-60 %): on long cycles the motor assists only above
# 20 % SOC (below it the open voltage of Attached Sheet 1 falls steeply to 100 V at 0 %) and
# regenerates only below 90 %, so that a run stays inside the battery's range.
SOC_WINDOW_PCT = (20.0, 90.0)


class EcuParams(NamedTuple):
    shift_speeds_kmh: np.ndarray
    gears: np.ndarray
    engine_start_kmh: float
    throttle_pct: float
    assist_max_nm: float
    shift_open_s: float
    sync_rpm: float
    crank_done_rpm: float
    stop_kmh: float
    hold_brake_n: float
    idle_rpm: float
    isc_gain_pct_per_rpm: float
    isc_max_pct: float
    soc_min_pct: float
    soc_max_pct: float


def ecu_params(ps) -> EcuParams:
    return EcuParams(np.array([20.0, 30.0, 40.0, 50.0]), np.array([2.0, 3.0, 4.0, 5.0, 6.0]), 15.0, 50.0, 85.0,
                     float(ps["ch_time_tm_MT"]), 30.0, 500.0, 0.5, 3000.0, float(ps["eg_rev"][1]), 0.2, 30.0,
                     SOC_WINDOW_PCT[0], SOC_WINDOW_PCT[1])


# ECU state
C_ENGINE_ON, C_CRANKING, C_GEAR, C_SHIFT_TIMER, C_ENGAGED, C_SHIFT_DONE, N_ECU_STATE = range(7)


def ecu_state(first_gear: float = 2.0) -> np.ndarray:
    c = np.zeros(N_ECU_STATE)
    c[C_GEAR] = first_gear
    return c


@njit(cache=True, inline="always")
def ecu_step(q, c, force_n, v_kmh, v_ref_kmh, ne_rpm, ni_rpm, engine_nm, engine_full_nm, motor_max_drive_nm,
             motor_max_regen_nm, rd, ratio_of_gear, eff_of_gear, motor_ratio, reduce_eff, soc_pct, dt):
    """Commands for one step: (throttle %, firing, starter, motor torque Nm, clutch %, brake N).

    ``ratio_of_gear`` and ``eff_of_gear`` are the present gear's ratio (input / wheel speed) and
    efficiency, after :func:`choose_gear`.
    """
    at_rest = v_kmh <= q.stop_kmh and force_n <= 0.0
    wheel_nm = force_n * rd
    ratio, eff = ratio_of_gear, eff_of_gear
    motor_can_drive = soc_pct > q.soc_min_pct
    # engine start: at 15 km/h under traction, or at once when the battery cannot drive
    if c[C_ENGINE_ON] < 0.5 and force_n > 0.0 and (v_kmh >= q.engine_start_kmh or not motor_can_drive):
        c[C_ENGINE_ON] = 1.0
        c[C_CRANKING] = 1.0
    if c[C_CRANKING] > 0.5 and ne_rpm >= q.crank_done_rpm:
        c[C_CRANKING] = 0.0
    engine_on = c[C_ENGINE_ON] > 0.5
    # clutch
    if c[C_SHIFT_TIMER] > 0.0:
        c[C_SHIFT_TIMER] -= dt
        c[C_ENGAGED] = 0.0
        if c[C_SHIFT_TIMER] <= 0.0:
            c[C_SHIFT_DONE] = 1.0  # the shift is over: re-engage (the slipping clutch synchronises)
    elif at_rest or not engine_on or c[C_CRANKING] > 0.5 or (ni_rpm < q.idle_rpm and (
            force_n <= 0.0 or motor_can_drive)):
        c[C_ENGAGED] = 0.0  # below the idle speed the engine is declutched unless it must launch the vehicle
        c[C_SHIFT_DONE] = 0.0
    elif c[C_ENGAGED] < 0.5 and (ne_rpm >= ni_rpm - q.sync_rpm or force_n <= 0.0 or c[C_SHIFT_DONE] > 0.5):
        c[C_ENGAGED] = 1.0  # after the start once the engine has caught up; after a shift at once
    engaged = c[C_ENGAGED] > 0.5
    if engaged:
        c[C_SHIFT_DONE] = 0.0
    clutch_pct = 100.0 if engaged else 0.0
    engine_at_input = engine_nm if engaged else 0.0
    throttle, firing, brake = 0.0, engine_on, 0.0
    motor_nm = 0.0
    if engine_on and not engaged and c[C_CRANKING] < 0.5:  # idle-speed control while declutched
        throttle = min(max(q.isc_gain_pct_per_rpm * (q.idle_rpm - ne_rpm), 0.0), q.isc_max_pct)
    if at_rest:
        brake = q.hold_brake_n if v_ref_kmh <= q.stop_kmh else 0.0
    elif force_n > 0.0:
        need_input = wheel_nm / (ratio * eff) if ratio > 0.0 else 0.0
        assist_max = min(q.assist_max_nm, motor_max_drive_nm) if motor_can_drive else 0.0
        if engine_on and c[C_CRANKING] < 0.5:
            # 50 % as in Attached Sheet 3; more, up to 100 %, when engine and motor fall short of the demand
            throttle = q.throttle_pct
            shortfall = need_input - engine_at_input - assist_max * motor_ratio * reduce_eff
            if engaged and shortfall > 0.0 and engine_full_nm > engine_at_input:
                throttle += (100.0 - q.throttle_pct) * min(shortfall / (engine_full_nm - engine_at_input), 1.0)
        motor_nm = (need_input - engine_at_input) / (motor_ratio * reduce_eff)
        motor_nm = min(max(motor_nm, 0.0), assist_max)
    else:
        if engaged:
            firing = False  # fuel cut while the wheels drive the engine; declutched it keeps idling
        need_input = wheel_nm * eff / ratio if ratio > 0.0 else 0.0  # the wheel drives the input side
        motor_nm = (need_input - engine_at_input) * reduce_eff / motor_ratio
        motor_nm = max(min(motor_nm, 0.0), -motor_max_regen_nm)
        if soc_pct >= q.soc_max_pct:
            motor_nm = 0.0
        by_powertrain = ratio * (engine_at_input + motor_nm * motor_ratio / reduce_eff) / eff if ratio > 0.0 else 0.0
        brake = max(by_powertrain - wheel_nm, 0.0) / rd
    starter = c[C_CRANKING] > 0.5
    return throttle, firing, starter, motor_nm, clutch_pct, brake


@njit(cache=True, inline="always")
def choose_gear(q, c, v_kmh):
    """The gear for the vehicle speed (thresholds up and down are the same); a change opens the
    clutch for the shift time."""
    n = 0
    for s in q.shift_speeds_kmh:
        if v_kmh >= s:
            n += 1
    target = q.gears[n]
    if target != c[C_GEAR]:
        c[C_GEAR] = target
        c[C_SHIFT_TIMER] = q.shift_open_s
    return c[C_GEAR]
