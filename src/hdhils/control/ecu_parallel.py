"""Reference ECU model for SILS, parallel HEV (Kokujikan No. 281, Ch.1 §7).

The document gives no logic for the reference ECU; these rules are inferred from Attached
Sheet 3 and checked against it numerically (docs/parallel_model_notes.md):

* gear by vehicle speed, the same thresholds up and down: 20, 30, 40, 50 km/h between gears
  2|3, 3|4, 4|5, 5|6 (start in 2); during a shift the clutch opens for ``ch_time_tm_MT``;
* launch on the motor alone; the engine is started (starter on, clutch open) once the vehicle
  reaches 15 km/h under traction, runs at a throttle of 50 % while driving, and the clutch closes
  when the engine speed has reached the transmission input speed;
* traction: the motor adds what the driver demands beyond the engine, up to its assist level
  (``ASSIST_PCT``, 65 % of the maps' command, the level the sheet shows) and its limits; when engine
  (at 50 %) and motor together fall short, the throttle rises towards 100 % (not seen in the sheet,
  needed on real cycles). Its levels are commands in % of the maps' command axis, as Attached Sheet
  3's are, sent as the torque they give (:func:`motor_torque_command_nm`; Table 4's
  ``MotorTqRef_Nm``, as an ECU on the bus sends it);
* load following (not seen in the sheet, whose demand never falls below the engine's torque at
  50 % with the clutch closed; needed on real cycles): while the clutch is closed and the demand
  at the transmission input lies between the engine's friction torque and its torque at 50 %,
  the throttle is set to give just that torque (:func:`throttle_for_torque_pct`) — without it a
  50 %-or-fuel-cut engine drives the vehicle into a limit cycle around a slowly varying trace;
* closing the clutch, two readings (``matched_shifts``): Attached Sheet 3 closes it as soon as
  the engine is not slower than the input shaft and lets it slip the engine down (its engine
  torque stays near 200 Nm through the upshifts) — the reading of the SILS operation check; on
  real cycles that throws the engine's energy into the vehicle at every upshift (at 20 km/h,
  2nd to 3rd, +3 km/h), so runs of cycles close it only once the engine is within ``sync_rpm``
  of the input shaft (the default). Declutched, the engine runs at 50 % while it is slower than
  the input shaft under traction, and is otherwise held by the revolution control at the input
  shaft's speed (not below idle);
* a change back the other way is held at least ``GEAR_DWELL_S`` after a change unless the
  vehicle stops, so that the speed's ripple at a threshold does not hunt between two gears; a
  further change the same way is not held (the sheet's downshifts 4-3 and 3-2 come 1.4 s apart,
  and it changes back only after 18.5 s);
* braking: the engine stays engaged with fuel cut (its friction brakes) while the input speed
  is above the idle speed, and idles once declutched, the motor regenerates up to its regeneration
  level (``REGEN_PCT``, 78 %, as the sheet's), the mechanical brake takes the rest;
* state of charge: assist only above 20 % and regeneration only below 90 % (not from the
  sheet; ``SOC_WINDOW_PCT``); below 20 % the engine starts at once and launches the vehicle
  through the slipping clutch; below ``CHARGE_BELOW_PCT`` (40 %, under the 45-60 % of the
  sheet) the engine, clutch closed under traction, also drives the motor as a generator with
  ``CHARGE_NM_PER_PCT`` per % below it, up to ``CHARGE_MAX_NM`` — so that a run can keep its
  charge (Ch.3 §3-4) on a cycle with little braking, such as the intercity mode;
* active damping (not from the sheet; the "anti-jerk" function of production ECUs): the motor
  adds a torque against the drive shaft's twist rate (the differential's speed, from ``No_rpm``,
  minus the wheel's), ``ANTI_JERK_NMS`` at the wheel. The drive shaft of §10-8 (5000 Nm/rad,
  300 Nms/rad) against the vehicle is a mode of 0.6 Hz damped 11 % in 2nd gear; a driver
  following a real cycle excites it into speed swings of several km/h (docs/parallel_model_notes.md;
  JE05's city mode without it: 187 deviations from the speed band). Not in Sheet 3's reading
  (``matched_shifts`` False): the sheet's command, inverted on the maps row by row, holds its
  levels, 65 %, 0 % and 78 %, within 1.2 % through every shift and the end of the assist at 23.7 s
  (from 5.1 s to the stop's ramp at 40.6 s), where a damping term would move it;
* at rest: clutch open, the engine idling (the engine model's idle-speed control, to the lowest
  non-zero speed of ``eg_rev``, 570 r/min in Attached Sheet 1, plus ``Idl_rpm_adjust``), the brake
  holding the vehicle.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.maps import along
from hdhils.plant.engine import EngineParams, compile_engine, throttle_for_torque_pct, torque_column


# Not from Attached Sheet 3 (45 s never leave 45-60 %): on long cycles the motor assists only above
# 20 % SOC (below it the open voltage of Attached Sheet 1 falls steeply to 100 V at 0 %) and
# regenerates only below 90 %, so that a run stays inside the battery's range.
SOC_WINDOW_PCT = (20.0, 90.0)
GEAR_DWELL_S = 2.0  # not from the sheet: the least time in a gear between two changes
CHARGE_BELOW_PCT, CHARGE_NM_PER_PCT, CHARGE_MAX_NM = 40.0, 5.0, 60.0  # not from the sheet: charging in traction
ANTI_JERK_NMS = 1200.0  # not from the sheet: damping the motor adds to the drive shaft [Nm s/rad at the wheel]


class EcuParams(NamedTuple):
    shift_speeds_kmh: np.ndarray
    gears: np.ndarray
    engine_start_kmh: float
    throttle_pct: float
    assist_pct: float
    regen_pct: float
    shift_open_s: float
    sync_rpm: float
    crank_done_rpm: float
    stop_kmh: float
    hold_brake_n: float
    idle_rpm: float
    soc_min_pct: float
    soc_max_pct: float
    gear_dwell_s: float
    anti_jerk_nms: float
    charge_below_pct: float
    charge_nm_per_pct: float
    charge_max_nm: float
    matched_shifts: bool
    # the engine's torque map at 0 %, at throttle_pct and at 100 % on the engine record's speed axis
    # (:func:`hdhils.plant.engine.torque_column`): the map's reads at fixed throttles every step
    engine_at_zero_nm: np.ndarray
    engine_at_set_nm: np.ndarray
    engine_at_full_nm: np.ndarray


THROTTLE_PCT = 50.0  # Attached Sheet 3: the engine runs at 50 % while driving
# read off Attached Sheet 3 (its motor torque inverted on Sheet 1's torque and power maps at its speed):
# the motor assists at a 65.0 % command (5.3-23.7 s; the "85 Nm cap" of earlier versions is this line
# at 3000-5000 r/min) and regenerates at 77.3-78.0 % (30.6-39.8 s); issue 26 cause 1
ASSIST_PCT, REGEN_PCT = 65.0, 78.0


def ecu_params(ps, *, matched_shifts: bool = True, engine: EngineParams | None = None) -> EcuParams:
    """The ECU's constants for the compiled ``engine`` (by default the set's engine with Table 4's
    switches, :func:`hdhils.plant.engine.compile_engine`): its idle speed and torque map."""
    e = compile_engine(ps) if engine is None else engine
    return record(EcuParams,
                  np.array([20.0, 30.0, 40.0, 50.0]), np.array([2.0, 3.0, 4.0, 5.0, 6.0]), 15.0, THROTTLE_PCT,
                  ASSIST_PCT, REGEN_PCT,
                  float(ps["ch_time_tm_MT"]), 30.0, 500.0, 0.5, 3000.0,
                  e.idle_rpm,
                  SOC_WINDOW_PCT[0], SOC_WINDOW_PCT[1], GEAR_DWELL_S,
                  ANTI_JERK_NMS if matched_shifts else 0.0,  # none in Sheet 3's reading (the module's docstring)
                  CHARGE_BELOW_PCT, CHARGE_NM_PER_PCT, CHARGE_MAX_NM, matched_shifts,
                  torque_column(e, 0.0), torque_column(e, THROTTLE_PCT), torque_column(e, 100.0))


# ECU state
# (C_SHIFT_DIR: the last gear change's direction, +1 up, -1 down, 0 none yet)
C_ENGINE_ON, C_CRANKING, C_GEAR, C_SHIFT_TIMER, C_ENGAGED, C_GEAR_HELD, C_SHIFT_DIR, N_ECU_STATE = range(8)


def ecu_state(first_gear: float = 2.0) -> np.ndarray:
    c = np.zeros(N_ECU_STATE)
    c[C_GEAR] = first_gear
    return c


@inlined
def ecu_step(q, e, c, force_n, v_kmh, v_ref_kmh, ne_rpm, ne_b, ni_rpm, twist_rate_rad_s, engine_nm, motor_max_drive_nm,
             motor_max_regen_nm, assist_nm, regen_nm, rd, ratio_of_gear, eff_of_gear, motor_ratio, reduce_eff, soc_pct,
             dt):
    """Commands for one step: (throttle %, firing, starter, revolution control, its speed r/min,
    motor torque Nm, clutch %, brake N, motor level): the level is 1 where the motor's traction is
    at the assist level (``assist_nm``, the maps' torque at ``assist_pct`` at the motor's speed and
    voltage, :func:`hdhils.plant.motor.compile_motor_levels`), -1 where its regeneration is at the
    regeneration level (``regen_nm``, at ``regen_pct``), both before the active damping, 0
    otherwise (:func:`motor_torque_command_nm`).

    ``e`` is the engine's record (:func:`hdhils.plant.engine.compile_engine`): the ECU knows the
    engine's torque map; ``ne_b`` is the engine speed's interval on it (``speed_interval``).

    ``ratio_of_gear`` and ``eff_of_gear`` are the present gear's ratio (input / wheel speed) and
    efficiency, after :func:`choose_gear`; ``twist_rate_rad_s`` is the differential's speed less
    the wheel's.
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
    # demand at the transmission input; braking harder than the engine's friction needs its drag
    if force_n > 0.0:
        need_input = wheel_nm / (ratio * eff) if ratio > 0.0 else 0.0
    else:
        need_input = wheel_nm * eff / ratio if ratio > 0.0 else 0.0  # the wheel drives the input side
    hard_braking = False
    if force_n <= 0.0:
        hard_braking = need_input <= along(q.engine_at_zero_nm, ne_b)  # the friction
    # clutch
    shifting = c[C_SHIFT_TIMER] > 0.0
    if shifting:
        c[C_SHIFT_TIMER] -= dt
        if q.matched_shifts:
            c[C_ENGAGED] = 0.0
        else:  # Attached Sheet 3's reading: closed through the shift, the engine at its setting
            shifting = c[C_ENGAGED] > 0.5
    elif at_rest or not engine_on or c[C_CRANKING] > 0.5 or (ni_rpm < q.idle_rpm and (
            force_n <= 0.0 or motor_can_drive)):
        c[C_ENGAGED] = 0.0  # below the idle speed the engine is declutched unless it must launch the vehicle
    elif c[C_ENGAGED] < 0.5:
        # once the engine has caught up (after the start, a shift) or with matched_shifts once the
        # speeds match; braking hard at once (Attached Sheet 3)
        caught_up = ne_rpm >= ni_rpm - q.sync_rpm
        if q.matched_shifts:
            caught_up = caught_up and ne_rpm <= ni_rpm + q.sync_rpm
        if caught_up or hard_braking:
            c[C_ENGAGED] = 1.0
    engaged = c[C_ENGAGED] > 0.5
    clutch_pct = 100.0 if engaged else 0.0
    engine_at_input = engine_nm if engaged else 0.0
    throttle, firing, brake = 0.0, engine_on, 0.0
    motor_nm, level = 0.0, 0
    # declutched and rolling, the engine model's revolution control (§6-1) brings the engine to the
    # input speed for the clutch to close after a downshift (not below idle); at rest the engine
    # model's idle-speed control holds the idle
    rev_control = engine_on and not engaged and c[C_CRANKING] < 0.5 and not at_rest
    rev_ref_rpm = max(ni_rpm, q.idle_rpm)
    if at_rest:
        brake = q.hold_brake_n if v_ref_kmh <= q.stop_kmh else 0.0
    elif force_n > 0.0:
        assist_max = min(assist_nm, motor_max_drive_nm) if motor_can_drive else 0.0
        charge_nm = 0.0
        if engine_on and c[C_CRANKING] < 0.5 and (engaged or ne_rpm < ni_rpm):
            # 50 % as in Attached Sheet 3; more, up to 100 %, when engine and motor fall short of the demand
            throttle = q.throttle_pct
            rev_control = False
            if engaged and not shifting:  # through a shift the engine holds its setting (Attached Sheet 3)
                charge_nm = min(q.charge_nm_per_pct * max(q.charge_below_pct - soc_pct, 0.0), q.charge_max_nm,
                                motor_max_regen_nm)
                need_engine = need_input + charge_nm * motor_ratio / reduce_eff
                at_set = along(q.engine_at_set_nm, ne_b)
                shortfall = need_input - engine_at_input - assist_max * motor_ratio * reduce_eff
                if need_engine < at_set:
                    throttle = throttle_for_torque_pct(e, ne_b, need_engine)  # load following
                elif shortfall > 0.0:
                    full = along(q.engine_at_full_nm, ne_b)
                    if full > engine_at_input:
                        throttle += (100.0 - q.throttle_pct) * min(shortfall / (full - engine_at_input), 1.0)
        motor_nm = (need_input - engine_at_input) / (motor_ratio * reduce_eff)
        level = 1 if motor_can_drive and motor_nm >= assist_max else 0
        motor_nm = min(max(motor_nm, -charge_nm), assist_max)
    else:
        if engaged and not hard_braking:
            throttle = throttle_for_torque_pct(e, ne_b, need_input)  # load following: a gentle slowing
            rev_control = False
        elif engaged:
            firing = False  # fuel cut while the wheels drive the engine; declutched it keeps idling
        motor_nm = (need_input - engine_at_input) * reduce_eff / motor_ratio
        regen_max = min(regen_nm, motor_max_regen_nm)
        level = -1 if motor_nm <= -regen_max else 0
        motor_nm = max(min(motor_nm, 0.0), -regen_max)
        if soc_pct >= q.soc_max_pct:
            motor_nm, level = 0.0, 0
        by_powertrain = ratio * (engine_at_input + motor_nm * motor_ratio / reduce_eff) / eff if ratio > 0.0 else 0.0
        brake = max(by_powertrain - wheel_nm, 0.0) / rd
    if ratio > 0.0 and not at_rest:  # active damping of the drive shaft
        motor_nm -= q.anti_jerk_nms * twist_rate_rad_s / (ratio * motor_ratio)
        motor_nm = min(max(motor_nm, -motor_max_regen_nm), motor_max_drive_nm)
    starter = c[C_CRANKING] > 0.5
    return throttle, firing, starter, rev_control, rev_ref_rpm, motor_nm, clutch_pct, brake, level


@inlined
def motor_torque_command_nm(motor_nm, level, assist_nm, regen_nm, least_nm):
    """The torque command [Nm] the ECU sends for the torque ``motor_nm`` that :func:`ecu_step`
    commands with its ``level`` (Table 4's ``MotorTqRef_Nm``), the level torques at the motor's speed
    and voltage (:func:`hdhils.plant.motor.levels_at`): at a level, the torque of that level's
    command (Attached Sheet 3's 65 % of assist and 78 % of regeneration; issue 26 cause 1;
    the active damping is not added there), else the torque. A torque above minus the drive maps'
    least (their torque at 0 %, 1 Nm in Sheet 1) is at least that least: the command of 0 % drive.
    The maps give that torque at 0 % drive and none at 0 % regeneration, and a command switching
    sides around 0 Nm made the driver's correction dither between the two (Sheet 1's 0 % columns
    draw +5 kW and give -5 kW at 6000 r/min: a cruise at 80 km/h charged the battery at 16 A and
    left the SOC window)."""
    if level > 0:
        return assist_nm
    if level < 0:
        return -regen_nm
    return max(motor_nm, least_nm) if motor_nm > -least_nm else motor_nm


@inlined
def choose_gear(q, c, v_kmh, dt):
    """The gear for the vehicle speed (thresholds up and down are the same); a change opens the
    clutch for the shift time. For ``gear_dwell_s`` after a change (a stop ends the hold) a change
    back the other way is held, so that a speed about a threshold does not hunt; a further change
    the same way is not: Attached Sheet 3 shifts down 5-4-3-2 at 37.6, 39.6 and 41.0 s, each as its
    speed crosses the threshold, 1.4 s apart at the least (a dwell on every change held the 3-2 shift
    past the sheet's)."""
    n = 0
    for s in q.shift_speeds_kmh:
        if v_kmh >= s:
            n += 1
    target = q.gears[n]
    c[C_GEAR_HELD] = 0.0 if v_kmh <= q.stop_kmh else max(c[C_GEAR_HELD] - dt, 0.0)
    if target != c[C_GEAR]:
        direction = 1.0 if target > c[C_GEAR] else -1.0
        if c[C_GEAR_HELD] <= 0.0 or direction == c[C_SHIFT_DIR]:
            c[C_GEAR] = target
            c[C_SHIFT_TIMER] = q.shift_open_s
            c[C_GEAR_HELD] = q.gear_dwell_s
            c[C_SHIFT_DIR] = direction
    return c[C_GEAR]


@inlined
def scheduled_gear(q, c, target):
    """The gear of a schedule (Ch.1 §11 (1), :mod:`hdhils.procedures.gears`): a change opens the
    clutch for the shift time, as :func:`choose_gear` does."""
    if target != c[C_GEAR]:
        c[C_GEAR] = target
        c[C_SHIFT_TIMER] = q.shift_open_s
    return c[C_GEAR]


def rolling_start(q: EcuParams, c: np.ndarray, speed_kmh: float) -> None:
    """ECU state for a run that starts rolling at ``speed_kmh``: its gear, engine on, clutch closed."""
    choose_gear(q, c, speed_kmh, 0.0)
    c[C_SHIFT_TIMER] = c[C_GEAR_HELD] = 0.0
    c[C_ENGINE_ON] = c[C_ENGAGED] = 1.0
