"""Series HEV model for approval: engine-generator, traction motor, electric storage and vehicle,
stepped at a fixed ``stepsize`` (Kokujikan No. 281, Ch.1 §6; parameters of Attached Sheet 2).

The power train is the four-body driveline of :mod:`hdhils.plant.driveline` (shared with the
parallel model) with these series-model parts:

* A, the engine-generator, not joined to the wheels (the clutch stays open): inertia ``j5``,
  drag ``cf5``, driven by the engine torque (:mod:`hdhils.plant.engine`) and the generator's
  reaction through ``gen_gear_ratio`` with ``gen_gear_efficiency`` (losses in the direction of
  the power flow). ``generator_j`` is not added (``generator_inertia=False``): Attached Sheet 4's
  cranking (17.5-18.1 s) accelerates the engine as j5 = 1.275 kgm2 alone predicts (fitted:
  1.276), not as j5 + generator_j x 2.23^2 = 1.722 kgm2;
* B, the traction motor(s): ``motor_j`` (the sheet's formula already multiplies it by
  ``motor_num``) and ``j4``, each motor giving the motor torque;
* the gear between B and D: ``reduction_gear_ratio`` with ``reduce_efficiency``, then the final
  gear ``nf`` with ``diff_efficiency`` (motor speed / wheel speed = 6.2 x 6.1 = 37.82, as Sheet 4
  shows);
* G, the reduction gear's output at the propeller shaft's speed (x ``nf``): ``j3``, joined to D by
  the propeller shaft ``k2``, ``c2`` (600000 Nm/rad in Sheet 2, ten times §10-8's value: its
  ~1 kHz mode needs the differential's implicit step, :func:`hdhils.plant.driveline.mechanics_step`);
* D, the differential: ``j2``;
* W, the wheels and vehicle body: ``j1`` + ``tire_j`` (the same reading of ``j1`` as in the
  parallel model, where Sheet 1 defines it as (ms + 150) rd^2). Attached Sheet 4 accelerates
  as an equivalent mass of about 6400 kg would, where Sheet 2 gives 4144 kg this way (16145 kg if
  ``ms`` were added): docs/series_model_notes.md has the numbers.

Electric (§6-2, §6-3): motor power from its maps (kW in Sheet 2) at the torque's command, the
generator's from :mod:`hdhils.plant.generator`, the accessories, into the battery.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hdhils.plant.driveline import (ACC_WHEEL, AH_OUT, DISTANCE_M, N_STATE, RESIST_N, RPM, SOC,  # noqa: F401
                                    STORAGE_LIMITED_S, STATE_COMPONENTS, V_TERMINAL, W_DIFF, W_ENGINE, W_INPUT, W_WHEEL,
                                    NO_COUPLING, PROPELLER_SHAFT, DrivelineParams, StorageParams, compile_storage,
                                    initial_state, mechanics_step, overall_ratios, propeller_shaft_fields, roll,
                                    state_status, status_error, storage_step, through_gear)
from hdhils.plant.generator import KW, GeneratorParams, compile_generator, generator_power_w
from hdhils.kernel import check_log_room, inlined, kernel, ramp, record
from hdhils.plant.engine import engine_step, speed_interval
from hdhils.plant.motor import MotorMaps, compile_motor_maps, motor_power_w

SERIES_STATE_COMPONENTS = tuple(c.replace("transmission input speed", "motor speed")
                                .replace("engine speed", "engine-generator speed") for c in STATE_COMPONENTS)


class SeriesPlant(NamedTuple):
    drive: DrivelineParams
    storage: StorageParams
    motor: MotorMaps
    gen: GeneratorParams
    motor_num: float


def compile_series(ps, *, generator_inertia: bool = False, ress: str = "battery",
                   capacitor_soc: str = "voltage", propeller_shaft: bool = PROPELLER_SHAFT,
                   body_inertia_kgm2: float | None = None) -> SeriesPlant:
    """The kernel-ready records of a series parameter set (Attached Sheet 2 layout), with the
    battery or the capacitor (``RESS_change``, :func:`hdhils.plant.driveline.compile_storage`) and
    the propeller shaft ``k2``, ``c2`` between the reduction gear and the differential (Ch.1 §10-8);
    ``body_inertia_kgm2`` in place of the set's ``j1`` (a fitted constant,
    :data:`hdhils.control.ecu_constants.SHEET_4_BODY_INERTIA_KGM2`)."""
    if ps.model != "series":
        raise ValueError("compile_series needs a series parameter set")
    j_engine = ps["j5"] + (ps["generator_j"] * ps["gen_gear_ratio"] ** 2 if generator_inertia else 0.0)
    one = np.ones(1)
    drive = record(DrivelineParams,
        dt=ps["stepsize"], g=ps["g"], mass_kg=ps["ms"], rd=ps["rd"], la=ps["la"], lb=ps["lb"], lc=ps["lc"],
        static_friction_nm=ps["SEISHI_masatu_tq"], cf1=ps["cf1"], j_engine=j_engine, cf5=ps["cf5"],
        j_input=ps["motor_j"] + ps["j4"], j_wheel=(ps["j1"] if body_inertia_kgm2 is None else body_inertia_kgm2)
        + ps["tire_j"], j_diff=ps["j2"],
        k_drive_shaft=ps["k1"], c_drive_shaft=ps["c1"], nf=ps["nf"], diff_eff=ps["diff_efficiency"],
        shift_axis=one, gear_rate=one / ps["reduction_gear_ratio"],
        ratio=overall_ratios(ps["nf"], one / ps["reduction_gear_ratio"]), gear_j=one * ps["j3"],
        tm_eff=one * ps["reduce_efficiency"], motor_ratio=1.0, reduce_eff=1.0, clutch_max_nm=0.0, sync_nm=0.0,
        **NO_COUPLING, **propeller_shaft_fields(ps, propeller_shaft))
    return record(SeriesPlant,
                  drive, compile_storage(ps, ress, capacitor_soc), compile_motor_maps(ps, KW), compile_generator(ps),
                  float(ps["motor_num"]))


# ---- inputs of the replay: held or ramped over a chunk
IN_ENGINE_TQ, IN_GEN_TQ, IN_MOTOR_TQ, IN_BRAKE_N, IN_SLOPE_PCT, N_INPUT = range(6)
# ---- logged outputs (Table 3 names)
OUTPUTS = ("Vehicle_Speed", "Motor_Speed", "Motor_Tq", "Motor_Current", "Motor_Power", "Road_Load", "Distance",
           "Kasokudo", "RESS_SOC", "RESS_Voltage", "RESS_Power", "RESS_Current", "Eng_Ne", "EgDriveTq", "Gen_speed",
           "Gen_Tq", "Gen_Power", "Gen_Current", "BR_TQ_In")
N_OUTPUT = len(OUTPUTS)


def series_initial_state(sp: SeriesPlant, soc_pct: float, speed_kmh: float = 0.0, grade_pct: float = 0.0):
    """At rest (or rolling at ``speed_kmh``, the drive shaft twisted by the running resistance),
    the engine stopped."""
    x = initial_state(sp.storage, soc_pct, 1.0)
    if speed_kmh > 0.0:
        roll(sp.drive, x, 0, speed_kmh, grade_pct)
    return x


def initial_outputs(row: np.ndarray, sp: SeriesPlant, x: np.ndarray) -> None:
    """The outputs known before the first step: speeds, SOC, terminal voltage."""
    p = sp.drive
    for name, value in (("Vehicle_Speed", x[W_WHEEL] * p.rd * 3.6), ("Motor_Speed", x[W_INPUT] * RPM),
                        ("Eng_Ne", x[W_ENGINE] * RPM), ("Gen_speed", x[W_ENGINE] * sp.gen.ratio * RPM),
                        ("RESS_SOC", x[SOC]), ("RESS_Voltage", x[V_TERMINAL])):
        row[OUTPUTS.index(name)] = value


@inlined
def series_step(p, b, mm, g, motor_num, x, t_engine, t_gen, t_m, motor_on, brake_n, slope_pct, out_row, write):
    """One fixed step (the records of :class:`SeriesPlant`) for the engine's crankshaft torque, the
    generator's torque (positive motoring the engine) and each motor's torque (``motor_on`` False:
    mode 0); ``out_row`` gets the outputs if ``write``. Returns 0 or the status of :func:`hdhils.plant.driveline.state_status`."""
    t_a = t_engine + through_gear(t_gen, g.ratio, g.eff)  # the generator's torque on the engine shaft
    status = mechanics_step(p, x, t_a, t_m * motor_num, 0, 0.0, brake_n, slope_pct, 0.0)
    if status:
        return status
    volt = x[V_TERMINAL]
    motor_rpm = x[W_INPUT] * RPM
    p_motor = motor_power_w(mm, motor_rpm, volt, t_m, motor_on) * motor_num
    gen_rpm = x[W_ENGINE] * g.ratio * RPM
    p_gen = generator_power_w(g, gen_rpm, t_gen, volt)
    current = storage_step(b, x, p_motor + p_gen)
    status = state_status(x, N_STATE)
    if status:
        return status
    if write:
        out_row[0] = x[W_WHEEL] * p.rd * 3.6
        out_row[1] = motor_rpm
        out_row[2] = t_m
        out_row[3] = p_motor / volt
        out_row[4] = p_motor
        out_row[5] = x[RESIST_N]
        out_row[6] = x[DISTANCE_M] / 1000.0
        out_row[7] = x[ACC_WHEEL] * p.rd
        out_row[8] = x[SOC]
        out_row[9] = x[V_TERMINAL]
        out_row[10] = x[V_TERMINAL] * current
        out_row[11] = current
        out_row[12] = x[W_ENGINE] * RPM
        out_row[13] = t_engine
        out_row[14] = gen_rpm
        out_row[15] = t_gen
        out_row[16] = p_gen / KW
        out_row[17] = p_gen / volt
        out_row[18] = brake_n
    return 0


@kernel
def advance(sp, x, u0, u1, n_steps, log_every, log, log_pos):
    """Advance ``n_steps`` with the replay inputs ramped linearly from ``u0`` to ``u1``; every
    ``log_every`` steps one row of outputs goes to ``log[log_pos]``. Returns (next log row,
    status, steps done)."""
    check_log_room(log, log_pos, n_steps, log_every)
    for s in range(n_steps):
        w = (s + 1) / n_steps
        write = (s + 1) % log_every == 0
        status = _replay_step(sp, x, ramp(u0, u1, IN_ENGINE_TQ, w), u0, u1, w, log[log_pos], write)
        if status:
            return log_pos, status, s + 1
        log_pos += write
    return log_pos, 0, n_steps


@kernel
def advance_governed(sp, e, es, x, u0, u1, rev_ref_rpm, n_steps, log_every, log, log_pos):
    """:func:`advance` with the engine under its revolution control to ``rev_ref_rpm`` (the engine
    model's, :func:`hdhils.plant.engine.engine_step`, its state ``es``) in place of the inputs'
    engine torque: the replay's engine over the rows where Attached Sheet 4's throttle is that
    controller's output (issue 26 cause 5)."""
    check_log_room(log, log_pos, n_steps, log_every)
    for s in range(n_steps):
        ne = x[W_ENGINE] * RPM
        t_engine = engine_step(e, es, ne, speed_interval(e, ne), 0.0, True, False, True, rev_ref_rpm, sp.drive.dt)
        write = (s + 1) % log_every == 0
        status = _replay_step(sp, x, t_engine, u0, u1, (s + 1) / n_steps, log[log_pos], write)
        if status:
            return log_pos, status, s + 1
        log_pos += write
    return log_pos, 0, n_steps


@inlined
def _replay_step(sp, x, t_engine, u0, u1, w, row, write):
    """One step of the replay with the engine torque ``t_engine`` and the other inputs ramped to
    ``w`` of the way from ``u0`` to ``u1``; ``row`` gets the outputs if ``write``. The
    motor is off where the sheet commands it no torque: Attached Sheet 4's only such rows are at rest
    (0-3 s, 55.8-56 s), where its current is the accessories' 3.00 A without the map's 1 kW at 0 r/min."""
    t_m = ramp(u0, u1, IN_MOTOR_TQ, w)
    return series_step(sp.drive, sp.storage, sp.motor, sp.gen, sp.motor_num, x, t_engine, ramp(u0, u1, IN_GEN_TQ, w),
                       t_m, t_m != 0.0, ramp(u0, u1, IN_BRAKE_N, w), ramp(u0, u1, IN_SLOPE_PCT, w), row, write)


def check_status(status: int, time_s: float) -> None:
    """Turn a non-zero step status into an error naming the time and the component."""
    error = status_error(status, time_s, SERIES_STATE_COMPONENTS)
    if error is not None:
        raise error
