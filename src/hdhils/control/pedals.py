"""Dot-sequential driver commands in place of the driver model (Kokujikan No. 281, Ch.1 §5: "the
driver model may be replaced by dot-sequential data of accelerator, brake and shift signals").

A commands file is a CSV sampled at equal steps from ``time_s`` >= 0 with the columns
``accelerator_pct`` and ``brake_pct`` (0-100 %) and, for the parallel model, optionally
``shift_p`` (a gear position of the set's ``shift_p``, held from its row, in place of the reference
ECU's choice) and ``clutch_pct`` (the clutch stroke, 0 % open to 100 % engaged, in place of the
ECU's clutch command) and ``motor_clutch_pct`` (the motor clutch's stroke, ``Motor_CL``, for a run
with a motor clutch; engaged without the column), and ``grade_pct`` (the road's gradient). Values
between rows are interpolated linearly (the gear is held).

The reference ECU takes the driver's demand as a force at the tyres (:mod:`hdhils.control.driver`),
so the pedals are read as fractions of full-scale forces (decisions, the document being silent):

* accelerator 100 % = the largest tractive force the power train can give: the engine's largest
  maximum torque (parallel) and the motors' largest drive torque through the speed-up gear, in the
  lowest gear of the ECU's schedule (the series model's one reduction), with the gears' efficiency,
  at the tyre radius. Like the torque-based pedal maps of production ECUs, a pedal fraction asks for
  that fraction of the vehicle's peak tractive force; the ECU gives what the speed allows;
* brake 100 % = the vehicle's weight, ``ms x g`` (a 1 g stop, about the tyres' limit).

Pressing both pedals subtracts the brake's force from the accelerator's.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hdhils.kernel import inlined, record

from hdhils.control.driver import driver_force_n, interp_uniform
from hdhils.csvio import parse_csv, read_text
from hdhils.cycles.cycle import check_time_base
from hdhils.errors import HdhilsError

PARALLEL_ONLY = ("shift_p", "clutch_pct", "motor_clutch_pct")


@dataclass(frozen=True)
class DriverCommands:
    time_s: np.ndarray
    accelerator_pct: np.ndarray
    brake_pct: np.ndarray
    grade_pct: np.ndarray
    shift_p: np.ndarray | None  # None: the ECU chooses the gear
    clutch_pct: np.ndarray | None  # None: the ECU works the clutch
    source: str
    motor_clutch_pct: np.ndarray | None = None  # None: the motor clutch (if any) stays engaged


def load_driver_commands(path: Path | str, model: str, shift_axis=None) -> DriverCommands:
    """The commands of a CSV file, checked: equal time steps from 0 s or later, pedals and clutch
    within 0-100 %, gear positions on ``shift_axis``; a series model takes no gear or clutch."""
    where = str(path)
    if not Path(path).is_file():
        raise HdhilsError(f"{where}: no such file")
    table = parse_csv(read_text(path, "CSV text"), where, numeric=["time_s", "accelerator_pct", "brake_pct"],
                      optional=["grade_pct", *PARALLEL_ONLY])
    c = table.columns
    if model != "parallel":
        for name in PARALLEL_ONLY:
            if name in c:
                raise HdhilsError(f"{where}:1: column {name!r}: the {model} model has no gears or clutch to command")
    time = c["time_s"]
    if time.size < 2:
        raise HdhilsError(f"{where}: a commands file needs two or more rows")
    check_time_base(table, time)
    for name in ("accelerator_pct", "brake_pct", "clutch_pct", "motor_clutch_pct"):
        if name in c:
            for k in np.flatnonzero((c[name] < 0.0) | (c[name] > 100.0))[:1]:
                raise HdhilsError(f"{table.where(k)}: column {name!r}: expected 0-100 %, found {c[name][k]:g}")
    if "shift_p" in c and shift_axis is not None:
        axis = np.asarray(shift_axis, dtype=float)
        for k in np.flatnonzero(~np.isin(c["shift_p"], axis))[:1]:
            raise HdhilsError(f"{table.where(k)}: column 'shift_p': gear position {c['shift_p'][k]:g} is not on the "
                              f"set's shift_p axis ({', '.join(f'{g:g}' for g in axis)})")
    return DriverCommands(time, c["accelerator_pct"], c["brake_pct"], c.get("grade_pct", np.zeros(time.size)),
                          c.get("shift_p"), c.get("clutch_pct"), where, c.get("motor_clutch_pct"))


def full_drive_force_n(ps, ratio: float, eff: float, motor_ratio: float, reduce_eff: float,
                       motor_num: float = 1.0) -> float:
    """The accelerator's full scale [N]: the engine's (parallel sets) and the motors' largest torques
    at the transmission input, through ``ratio`` (input speed / wheel speed) with ``eff``, at ``rd``."""
    engine_nm = float(np.max(ps["eg_max_trq"])) if ps.model == "parallel" else 0.0
    motor_nm = float(np.max(ps["motor_max_mtr_tq_lim"])) * motor_num * motor_ratio * reduce_eff
    return (engine_nm + motor_nm) * ratio * eff / ps["rd"]


@inlined
def pedal_force_n(accelerator_pct, brake_pct, full_drive_n, full_brake_n):
    """The driver's demand at the tyres for the pedals' positions (traction positive)."""
    return accelerator_pct / 100.0 * full_drive_n - brake_pct / 100.0 * full_brake_n


@inlined
def demand_n(pd, d, integral, t, v_m_s, ref_t0, ref_step, ref_v_kmh, dt):
    """(demand at the tyres [N], reference speed [km/h]) at ``t``: the pedals of ``pd`` (a reference
    speed of 0) or, without them, the driver model ``d`` following ``ref_v_kmh``
    (:func:`hdhils.control.driver.driver_force_n`)."""
    if pd.accelerator_pct.shape[0]:
        return pedal_force_n(interp_uniform(ref_t0, ref_step, pd.accelerator_pct, t),
                             interp_uniform(ref_t0, ref_step, pd.brake_pct, t), pd.full_drive_n, pd.full_brake_n), 0.0
    return driver_force_n(d, integral, t, v_m_s, ref_t0, ref_step, ref_v_kmh, dt)


class PedalInputs(NamedTuple):
    """The commands on the closed loop's time base, for the kernel: empty arrays where the driver
    model drives (no accelerator), the ECU works the clutch (no clutch) or the motor clutch stays
    engaged."""
    accelerator_pct: np.ndarray
    brake_pct: np.ndarray
    clutch_pct: np.ndarray
    full_drive_n: float
    full_brake_n: float
    motor_clutch_pct: np.ndarray


def pedal_inputs(commands: DriverCommands | None, full_drive_n: float, full_brake_n: float) -> PedalInputs:
    none = np.zeros(0)
    if commands is None:
        return record(PedalInputs, none, none, none, 0.0, 0.0, none)

    def optional(values):
        return none if values is None else np.ascontiguousarray(values, dtype=float)

    return record(PedalInputs,
                  np.ascontiguousarray(commands.accelerator_pct, dtype=float),
                  np.ascontiguousarray(commands.brake_pct, dtype=float), optional(commands.clutch_pct),
                  float(full_drive_n), float(full_brake_n), optional(commands.motor_clutch_pct))
