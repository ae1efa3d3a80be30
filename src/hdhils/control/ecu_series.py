"""Reference ECU model for SILS, series HEV (Kokujikan No. 281, Ch.1 §7).

The document gives no logic for the reference ECU; these rules are inferred from Attached
Sheet 4 (docs/series_model_notes.md has the numbers):

* traction and braking: the motor gives the driver's demand at the tyres through the reduction
  and final gears, within its limits (the closed loop tapers the drivable torque to none at ``upper_rev``,
  :func:`hdhils.plant.motor.rev_limited_nm`); braking, it regenerates up to
  its limit and the mechanical brake takes the rest (regeneration only below the SOC window's top);
* engine start when the SOC falls below ``SOC_START_PCT`` (52 %: the sheet starts at 17.4 s,
  SOC 51.99 %), stop when it reaches ``SOC_STOP_PCT`` (60 %: the sheet stops at 35.0 s, 60.00 %);
* start: the generator, in speed control (``Engine_Start_active``, torque up to ``ST_Tq``),
  follows a ``Gen_ref_rev`` ramp of ``CRANK_RAMP_RPM_S`` (1513 r/min/s at the generator, the
  sheet's 151 r/min per 0.1 s from 17.4 s); the engine fires at ``FIRE_RPM`` (500 r/min: the
  sheet fires between 480.7 and 519.0 r/min) or at ``starter_rev_limit`` if that is lower — the
  speed up to which Sheet 2 lets the starter torque act (1500 r/min there; the sheet's generator
  motors the engine only until it fires, 33-63 Nm, and generates from the next row on, so the limit
  is read as where the start ends at the latest, not as a speed the starter must reach);
* generation: the engine's revolution control holds ``GENERATION_RPM`` (1500 r/min, the sheet's
  settled speed) while the generator's torque command ramps at ``GEN_RAMP_NM_S`` (120 Nm/s, the
  sheet's 12 Nm per 0.1 s) to ``GEN_TORQUE_NM`` (120 Nm generating), sent as the power command
  ``ECU_ref Power`` = torque x generator speed;
* stop: fuel cut, the generator's torque ramps back to zero at the same rate and the engine runs
  down on its friction (the sheet: 35.0 s to 41.0 s);
* active damping of the drive shaft as in the parallel reference ECU (``ANTI_JERK_NMS`` at the
  wheel against the twist rate): Sheet 2's drive shaft (20000 Nm/rad, 40 Nms/rad) against the
  motor side is a 2.2 Hz mode damped 1.4 %, which a driver following the speed drives into
  swings of thousands of r/min at the motor without it;
* at rest the brake holds the vehicle.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.control.ecu_parallel import ANTI_JERK_NMS, SOC_WINDOW_PCT

SOC_START_PCT, SOC_STOP_PCT = 52.0, 60.0
CRANK_RAMP_RPM_S = 1513.0
FIRE_RPM = 500.0
GENERATION_RPM = 1500.0
GEN_TORQUE_NM, GEN_RAMP_NM_S = 120.0, 120.0
STOP_KMH, HOLD_BRAKE_N = 0.5, 3000.0
# the band below the motor's positive rotation limit upper_rev over which its drivable torque falls
# to 0 (an assumption: the document names only the limit; 0 gives the hard cut, which the reference
# ECU turns into a full/none limit cycle at the step's rate, docs/series_model_notes.md)
UPPER_REV_TAPER_RPM = 260.0


class SeriesEcuParams(NamedTuple):
    soc_start_pct: float
    soc_stop_pct: float
    soc_max_pct: float
    crank_ramp_rpm_s: float
    fire_rpm: float  # the lower of FIRE_RPM and starter_rev_limit
    generation_rpm: float
    gen_torque_nm: float
    gen_ramp_nm_s: float
    starter_nm: float
    upper_rev_rpm: float
    upper_rev_taper_rpm: float
    stop_kmh: float
    hold_brake_n: float
    anti_jerk_nms: float


def series_ecu_params(ps) -> SeriesEcuParams:
    return record(SeriesEcuParams,
                  SOC_START_PCT, SOC_STOP_PCT, SOC_WINDOW_PCT[1], CRANK_RAMP_RPM_S,
                  min(FIRE_RPM, float(ps["starter_rev_limit"])),
                  GENERATION_RPM, GEN_TORQUE_NM, GEN_RAMP_NM_S, float(ps["ST_TQ"]), float(ps["upper_rev"]),
                  UPPER_REV_TAPER_RPM, STOP_KMH, HOLD_BRAKE_N, ANTI_JERK_NMS)


# ECU state: engine-generator mode, the cranking speed reference, the generator torque command
OFF, CRANKING, GENERATING, STOPPING = 0.0, 1.0, 2.0, 3.0
S_MODE, S_GEN_REF, S_GEN_NM, N_SERIES_ECU_STATE = range(4)


def series_ecu_state() -> np.ndarray:
    return np.zeros(N_SERIES_ECU_STATE)


@inlined
def series_ecu_step(q, c, force_n, v_kmh, v_ref_kmh, ne_rpm, gen_rpm, twist_rate_rad_s, max_drive_nm, max_regen_nm,
                    rd, ratio, eff, motor_num, soc_pct, dt):
    """Commands for one step: (motor torque Nm per motor, brake N, firing, revolution control,
    its speed r/min, generator speed control, ``Gen_ref_rev`` r/min, ``ECU_ref Power`` kW, and
    whether the driver demands more than the motor can give — the "accelerator fully
    depressed" of Ch.3 §3-3).

    ``ratio`` and ``eff`` are the motor-to-wheel ratio and efficiency (reduction x final gear);
    ``twist_rate_rad_s`` is the differential's speed less the wheel's."""
    mode = c[S_MODE]
    if mode == OFF and soc_pct < q.soc_start_pct:
        mode = CRANKING
        c[S_GEN_REF] = 0.0
    elif mode == CRANKING and ne_rpm >= q.fire_rpm:
        mode = GENERATING
        c[S_GEN_NM] = 0.0
    elif mode == GENERATING and soc_pct >= q.soc_stop_pct:
        mode = STOPPING
    if mode == CRANKING:
        c[S_GEN_REF] += q.crank_ramp_rpm_s * dt
    elif mode == GENERATING:
        c[S_GEN_NM] = max(c[S_GEN_NM] - q.gen_ramp_nm_s * dt, -q.gen_torque_nm)
    elif mode == STOPPING:
        c[S_GEN_NM] = min(c[S_GEN_NM] + q.gen_ramp_nm_s * dt, 0.0)
        if c[S_GEN_NM] >= 0.0:
            mode = OFF
    c[S_MODE] = mode
    firing = mode == GENERATING
    gen_power_kw = c[S_GEN_NM] * gen_rpm / 60.0 * 2.0 * np.pi / 1000.0 if mode >= GENERATING else 0.0

    motor_nm, brake, full_demand = 0.0, 0.0, False
    wheel_nm = force_n * rd
    at_rest = v_kmh <= q.stop_kmh and force_n <= 0.0
    if at_rest:
        brake = q.hold_brake_n if v_ref_kmh <= q.stop_kmh else 0.0
    elif force_n > 0.0:
        demand = wheel_nm / (ratio * eff) / motor_num
        full_demand = demand >= max_drive_nm
        motor_nm = min(demand, max_drive_nm)
    else:
        regen = 0.0 if soc_pct >= q.soc_max_pct else max_regen_nm
        motor_nm = max(wheel_nm * eff / ratio / motor_num, -regen)
        brake = max(ratio * motor_nm * motor_num / eff - wheel_nm, 0.0) / rd
    if not at_rest:
        motor_nm -= q.anti_jerk_nms * twist_rate_rad_s / (ratio * motor_num)
        motor_nm = min(max(motor_nm, -max_regen_nm), max_drive_nm)
    return (motor_nm, brake, firing, firing, q.generation_rpm, mode == CRANKING, c[S_GEN_REF], gen_power_kw,
            full_demand)
