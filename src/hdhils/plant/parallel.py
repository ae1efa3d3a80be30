"""Parallel HEV model for approval: the power train and the electric storage, stepped at a fixed
``stepsize`` (Kokujikan No. 281, Ch.1 §6; parameters of Attached Sheet 1).

The plant is driven by the engine and motor output torques, the gear position, the clutch stroke
and the mechanical brake force, and computes the speeds, the running resistance and the storage;
the engine and motor command models (:mod:`hdhils.plant.engine`, :mod:`hdhils.plant.motor_control`),
the reference ECU and the driver close the loop in :mod:`hdhils.sim.parallel_sils`.

Power train (§6-4 (2), (3)): the four bodies of :mod:`hdhils.plant.driveline` with these
parallel-model inertias:

* A, the engine: ``j5``, drag ``cf5``;
* B, the transmission input side: ``j4 + jt`` and, turning with the motor (x ``tm_gear_ratio *
  mo_gear_ratio``), the motor ``motor_j`` and the speed-up gear ``reduce_j``; the motor torque
  reaches B through the speed-up gear with ``reduce_efficiency``. (``reduce_j`` at the motor's
  speed is the reading Attached Sheet 3 supports: on the motor alone in 2nd gear the sheet
  accelerates as this inertia predicts, 4 % slower than with ``reduce_j`` at the input speed x
  ``tm_gear_ratio``; docs/parallel_model_notes.md);
* D, the gearbox output and differential, at wheel speed: ``j2`` and ``gear_j`` x ``nf^2``;
* W, the wheels and vehicle body: ``j1``.

The clutch capacity is ``CL_q_1 / 100 * cl_TQ_MAX``, the gear ratios ``gear_rate`` with
``tm_efficiency * diff_efficiency``, synchronising with ``Sync_yoryo``; the drive shaft ``k1``,
``c1``, the propeller shaft ``k2``, ``c2`` and the clutch torsion spring ``k4``, ``c4``
(:func:`compile_driveline`); the fluid coupling and the motor clutch on request.

Electric (§6-2, §6-3): the motor's command is found from its torque on the torque map at the
present speed and voltage, the electric power read from the power map there, and the battery
current is the one that gives that power at the terminals (P = (Vo - Ri I) I), with SOC by
coulomb count. The voltage used for the maps is the previous step's terminal voltage.
"""
from __future__ import annotations

import math

import numpy as np

from typing import NamedTuple

from hdhils.errors import HdhilsError
from hdhils.kernel import check_log_room, inlined, kernel, ramp, record
from hdhils.plant.driveline import (ACC_WHEEL, AH_OUT, CLUTCH_LOCKED, CLUTCH_NM, DISTANCE_M,  # noqa: F401
                                   GEAR_INDEX, GEAR_LOCKED, GEAR_PREV, MOTOR_CLUTCH_LOCKED, N_STATE, NO_COUPLING,
                                   PROPELLER_SHAFT, RESIST_N, RPM, SOC, STATE_COMPONENTS, STORAGE_LIMITED_S,
                                   TWIST_CLUTCH, TWIST_DRIVE_SHAFT, TWIST_PROPELLER, V_TERMINAL, W_DIFF, W_ENGINE,
                                   W_GEAR_OUT, W_INPUT, W_MOTOR, W_WHEEL, DrivelineParams, StorageParams,
                                   compile_storage, gear_index, gear_of, mechanics_step, motor_at_input,
                                   overall_ratios, propeller_shaft_fields, roll, state_status, status_error,
                                   storage_step, through_gear)
from hdhils.plant.driveline import initial_state as at_rest
from hdhils.plant.motor import MotorMaps, at_command, compile_motor_maps, motor_power_w



class ParallelPlant(NamedTuple):
    drive: DrivelineParams
    storage: StorageParams
    motor: MotorMaps


def compile_parallel(ps, *, ress: str = "battery", capacitor_soc: str = "voltage", fluid_coupling: bool = False,
                     clutch_spring: bool = True, propeller_shaft: bool = PROPELLER_SHAFT,
                     motor_clutch_nm: float | None = None) -> ParallelPlant:
    """The kernel-ready records of a parallel parameter set (Attached Sheet 1 layout), with the
    battery or the capacitor (``RESS_change``, :func:`hdhils.plant.driveline.compile_storage`), with
    or without the fluid coupling (``F_coup_ON``, :mod:`hdhils.plant.fluid_coupling`) and the clutch
    torsion spring (see :func:`compile_driveline`) and the propeller shaft (``k2``, ``c2``), and
    with a motor clutch of ``motor_clutch_nm`` (see :func:`compile_driveline`) or none."""
    if ps.model != "parallel":
        raise ValueError("compile_parallel needs a parallel parameter set")
    return record(ParallelPlant,
                  compile_driveline(ps, fluid_coupling, clutch_spring, propeller_shaft, motor_clutch_nm),
                  compile_storage(ps, ress, capacitor_soc),
                  compile_motor_maps(ps, 1.0))  # power maps in W


def compile_driveline(ps, fluid_coupling: bool = False, clutch_spring: bool = True,
                      propeller_shaft: bool = PROPELLER_SHAFT, motor_clutch_nm: float | None = None) -> DrivelineParams:
    """The power train's record. ``clutch_spring``: the locked clutch joins engine and input shaft
    through the clutch torsion spring ``k4``, ``c4`` (with the fluid coupling, the lock-up clutch's
    ``k_Lc``, ``c_Lc``; Ch.1 §10-8), the reading the replay of Attached Sheet 3 supports (every
    item's r2 rises, docs/parallel_model_notes.md); False: rigid while locked.

    ``motor_clutch_nm``: Table 2's ``Clutch_position`` 1, a motor clutch between the speed-up gear
    and the input shaft whose capacity at the input shaft is ``motor_clutch_nm`` at a 100 %
    ``Motor_CL`` stroke; it separates the motor and the speed-up gear (``motor_j``, ``reduce_j``)
    from the input side while it slips. The sets have no parameter for it (Attached Sheet 1 has
    none; Ch.1 §10-7 asks for the design value of a clutch's capacity), so the run gives it.
    None: ``Clutch_position`` 0, the motor always on the input shaft."""
    a = lambda name: np.ascontiguousarray(ps[name], dtype=np.float64)  # noqa: E731
    motor_ratio = ps["tm_gear_ratio"] * ps["mo_gear_ratio"] * ps["mo_gear_ratio_in"]
    j_motor = (ps["reduce_j"] + ps["motor_j"]) * motor_ratio ** 2
    if motor_clutch_nm is not None and not (math.isfinite(motor_clutch_nm) and motor_clutch_nm > 0.0):
        raise HdhilsError(f"motor clutch capacity: expected a torque > 0 Nm, found {motor_clutch_nm:g}")
    if motor_clutch_nm is not None and not j_motor > 0.0:
        raise HdhilsError(f"{ps.source}: motor_j, reduce_j: a motor clutch needs the motor and speed-up gear to "
                          f"have an inertia to turn apart from the input shaft, found {ps['motor_j']:g} and "
                          f"{ps['reduce_j']:g}")
    return record(DrivelineParams,
        dt=ps["stepsize"], g=ps["g"], mass_kg=ps["ms"], rd=ps["rd"], la=ps["la"], lb=ps["lb"], lc=ps["lc"],
        static_friction_nm=ps["SEISHI_masatu_tq"], cf1=ps["cf1"], j_engine=ps["j5"], cf5=ps["cf5"],
        j_input=ps["j4"] + ps["jt"] + j_motor,
        j_wheel=ps["j1"], j_diff=ps["j2"], k_drive_shaft=ps["k1"], c_drive_shaft=ps["c1"], nf=ps["nf"],
        diff_eff=ps["diff_efficiency"],
        shift_axis=a("shift_p"), gear_rate=a("gear_rate"), ratio=overall_ratios(ps["nf"], a("gear_rate")),
        gear_j=a("gear_j"), tm_eff=a("tm_efficiency"),
        motor_ratio=motor_ratio, reduce_eff=ps["reduce_efficiency"], clutch_max_nm=ps["cl_TQ_MAX"],
        sync_nm=ps["Sync_yoryo"],
        **{**NO_COUPLING, **(dict(coupling=True, lockup_max_nm=float(ps["Lock_Up_TQ_MAX"]), coupling_e=a("tq_y_e"),
                                  coupling_capacity=a("tq_y_y"), torque_ratio_e=a("tq_t_e"), torque_ratio=a("tq_t_t"))
                             if fluid_coupling else {}),
           **(dict(k_clutch_spring=float(ps["k_Lc" if fluid_coupling else "k4"]),
                   c_clutch_spring=float(ps["c_Lc" if fluid_coupling else "c4"])) if clutch_spring else {}),
           **propeller_shaft_fields(ps, propeller_shaft),
           **(dict(motor_clutch=True, motor_clutch_max_nm=float(motor_clutch_nm), j_motor=j_motor)
              if motor_clutch_nm is not None else {})})


# ---- inputs: held or ramped over a chunk
# (IN_MOTOR_PCT, the motor's command [%, regeneration < 0], is read in place of IN_MOTOR_TQ where
# IN_MOTOR_BY_COMMAND is 1 in a chunk's first inputs: Table 2's Tq_Ref "also %", Ch.1 §6-2)
IN_ENGINE_TQ, IN_MOTOR_TQ, IN_SHIFT, IN_CLUTCH_PCT, IN_BRAKE_N, IN_SLOPE_PCT, IN_MOTOR_CLUTCH_PCT, IN_MOTOR_PCT, \
    IN_MOTOR_BY_COMMAND, N_INPUT = range(10)
# ---- logged outputs (Table 2 names where the table has them)
OUTPUTS = ("Speed_Out", "Ne_rpm_Out", "Ni_rpm", "No_rpm", "Motor_Rev", "Motor_Tq", "Eng_Tq", "RESS_Current",
           "RESS_Voltage", "RESS_SOC", "RESS_Power", "Motor_Power", "Distance", "KASOKUDO", "RL_N_Out", "shift_p",
           "BR_TQ_N", "CL_q_1", "Eg_Fuka_Nm", "Motor_CL")
N_OUTPUT = len(OUTPUTS)
# Table 2 outputs that follow from the logged ones (:func:`derived_outputs`)
DERIVED = ("Ne_out", "Nc_rpm", "Nt_rpm", "Motor_Tq_fb")


def initial_state(plant: ParallelPlant, soc_pct: float, shift_p: float, speed_kmh: float = 0.0,
                  grade_pct: float = 0.0) -> np.ndarray:
    """At rest, or (``speed_kmh`` > 0) rolling in ``shift_p`` with the clutch closed, the engine at the
    input shaft's speed and the drive shaft twisted by the running resistance at that speed."""
    p = plant.drive
    x = at_rest(plant.storage, soc_pct, shift_p)
    if speed_kmh > 0.0:
        roll(p, x, int(np.flatnonzero(p.shift_axis == shift_p)[0]), speed_kmh, grade_pct)
        x[W_ENGINE] = x[W_INPUT]
        x[CLUTCH_LOCKED] = 1.0
    return x


def derived_outputs(ps, channels: dict) -> dict:
    """The Table 2 outputs that follow from logged ones (readings of names the document does not
    define further, docs/parallel_model_notes.md):

    * ``Ne_out``, the engine model's speed output: the power train's ``Ne_rpm_Out``;
    * ``Nc_rpm``, the counter shaft: the input shaft's speed over the counter gear ``nc``;
    * ``Nt_rpm``, the turbine: this version has no fluid coupling, the turbine (``jt``) turns with
      the input shaft;
    * ``Motor_Tq_fb``, the motor's torque fed back to the power train: at the transmission input,
      through the speed-up gear (``tm_gear_ratio * mo_gear_ratio``) and its ``reduce_efficiency``.
    """
    ratio = ps["tm_gear_ratio"] * ps["mo_gear_ratio"] * ps["mo_gear_ratio_in"]
    t_m = channels["Motor_Tq"]
    eff = ps["reduce_efficiency"]
    return {"Ne_out": channels["Ne_rpm_Out"], "Nc_rpm": channels["Ni_rpm"] / ps["nc"], "Nt_rpm": channels["Ni_rpm"],
            "Motor_Tq_fb": t_m * ratio * np.where(t_m >= 0.0, eff, 1.0 / eff)}


def initial_outputs(row: np.ndarray, plant: ParallelPlant, x: np.ndarray, shift_p: float) -> None:
    """The outputs known before the first step: speeds, SOC, terminal voltage, gear."""
    p = plant.drive
    for name, value in (("Speed_Out", x[W_WHEEL] * p.rd * 3.6), ("Ne_rpm_Out", x[W_ENGINE] * RPM),
                        ("Ni_rpm", x[W_INPUT] * RPM), ("No_rpm", x[W_GEAR_OUT] * p.nf * RPM),
                        ("Motor_Rev", x[W_MOTOR] * p.motor_ratio * RPM), ("RESS_SOC", x[SOC]),
                        ("RESS_Voltage", x[V_TERMINAL]), ("shift_p", shift_p)):
        row[OUTPUTS.index(name)] = value


@inlined
def powertrain_step(p, b, mm, x, t_e, t_m, motor_on, by_command, command_power_w, shift, clutch_pct, brake_n,
                    slope_pct, motor_clutch_pct, out_row, write):
    """One fixed step of the power train (``p``), the battery (``b``) and the motor's maps (``mm``)
    for given engine and motor output torques (``motor_on`` False: the motor's mode 0) and the
    motor clutch's stroke ``motor_clutch_pct`` (read only with a motor clutch); ``by_command``: the
    motor's torque ``t_m`` is its maps' at its command and ``command_power_w`` the electric power
    [W] the maps give there, both read at the step's start (:func:`motor_by_command`), else the command
    is found from ``t_m`` and its power read at the step's end;
    ``out_row`` gets the outputs if ``write``. Returns 0, or 1 + the index of the first state that
    became NaN or Inf (the step is then void)."""
    k = gear_of(p.shift_axis, x, shift)
    if k < 0:
        raise ValueError("shift position not on the shift_p axis")
    if shift != x[GEAR_PREV]:
        x[GEAR_LOCKED] = 0.0  # a new gear is synchronised first
        x[GEAR_PREV] = shift
    x[GEAR_INDEX] = k
    status = mechanics_step(p, x, t_e, t_m, k, clutch_pct, brake_n, slope_pct, motor_clutch_pct)
    if status:
        return status

    # motor and battery
    motor_rpm = x[W_MOTOR] * p.motor_ratio * RPM
    volt = x[V_TERMINAL]
    if by_command:  # read with the torque, at the step's start (:func:`motor_by_command`)
        p_motor = command_power_w
    else:
        p_motor = motor_power_w(mm, motor_rpm, volt, t_m, motor_on)
    current = storage_step(b, x, p_motor)
    volt = x[V_TERMINAL]

    status = state_status(x, N_STATE)
    if status:
        return status
    if write:
        out_row[0] = x[W_WHEEL] * p.rd * 3.6
        out_row[1] = x[W_ENGINE] * RPM
        out_row[2] = x[W_INPUT] * RPM
        out_row[3] = x[W_GEAR_OUT] * p.nf * RPM
        out_row[4] = motor_rpm
        out_row[5] = t_m
        out_row[6] = t_e
        out_row[7] = current
        out_row[8] = volt
        out_row[9] = x[SOC]
        out_row[10] = volt * current
        out_row[11] = p_motor
        out_row[12] = x[DISTANCE_M] / 1000.0
        out_row[13] = x[ACC_WHEEL] * p.rd
        out_row[14] = x[RESIST_N]
        out_row[15] = shift
        out_row[16] = brake_n
        out_row[17] = clutch_pct
        out_row[18] = x[CLUTCH_NM]
        out_row[19] = motor_clutch_pct
    return 0


@inlined
def motor_by_command(mm, p, x, command_pct):
    """(torque, electric power) of the motor at the step's start for its command [%]
    (:func:`hdhils.plant.motor.at_command` at its speed and the terminal voltage)."""
    return at_command(mm, x[W_MOTOR] * p.motor_ratio * RPM, x[V_TERMINAL], command_pct)


@kernel
def advance(plant, x, u0, u1, n_steps, log_every, log, log_pos):
    """Advance ``n_steps`` fixed steps with the inputs ramped linearly from ``u0`` to ``u1``;
    every ``log_every`` steps one row of outputs goes to ``log[log_pos]``.

    Returns (next log row, status, steps done): status 0, or 1 + the index of the state that
    became NaN or Inf, in which case the run stops after that step.
    """
    p, b, mm = plant.drive, plant.storage, plant.motor
    check_log_room(log, log_pos, n_steps, log_every)
    by_command = u0[IN_MOTOR_BY_COMMAND] > 0.5
    for s in range(n_steps):
        w = (s + 1) / n_steps
        shift = u0[IN_SHIFT] if s + 1 < n_steps else u1[IN_SHIFT]  # a gear position does not ramp
        write = (s + 1) % log_every == 0
        t_m, p_command = motor_by_command(mm, p, x, ramp(u0, u1, IN_MOTOR_PCT, w)) if by_command else \
            (ramp(u0, u1, IN_MOTOR_TQ, w), 0.0)
        status = powertrain_step(p, b, mm, x, ramp(u0, u1, IN_ENGINE_TQ, w), t_m, True, by_command, p_command, shift,
                                 ramp(u0, u1, IN_CLUTCH_PCT, w), ramp(u0, u1, IN_BRAKE_N, w),
                                 ramp(u0, u1, IN_SLOPE_PCT, w), ramp(u0, u1, IN_MOTOR_CLUTCH_PCT, w), log[log_pos],
                                 write)  # a row is read only if written
        if status:
            return log_pos, status, s + 1
        log_pos += write
    return log_pos, 0, n_steps


def check_status(status: int, time_s: float) -> None:
    """Turn a non-zero :func:`advance` status into an error naming the time and the component."""
    error = status_error(status, time_s, STATE_COMPONENTS)
    if error is not None:
        raise error
