"""The exhaust-gas measurement cycle as a file (Kokujikan No. 281, Ch.4 §8-1-3): what
``hdhils emission-cycle`` writes and ``hdhils emission-validate`` reads.

One row per second (1 Hz, §8-1-3): ``time_s``, the test engine speed and torque, the flags that
§9-3-3 Table 2 needs (0 or 1) and the hybrid system's cumulative positive work (§11), whose last
value is W_sys_ref. CSV, Parquet or MDF4 (:func:`hdhils.records.read_record`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.procedures.emission_validation import w_eng_ref_kwh

RECORD_HZ = 1.0  # §8-1-3
TABLE2_FLAGS = ("full_load", "closed_throttle", "idle", "generation_fixed_point")  # Ch.4 §9-3-3 Table 2's conditions
OTHER_FLAGS = ("gear_change", "motoring")  # §8-1-3's gear-change periods, §8-2's friction replacement
FLAGS = (*OTHER_FLAGS, *TABLE2_FLAGS)
CYCLE_COLUMNS = ("engine_speed_rpm", "engine_torque_nm", *FLAGS, "system_work_kwh")


@dataclass(frozen=True)
class MeasurementCycle:
    """The exhaust-gas measurement cycle at 1 Hz: test engine speed and torque, Table 2's flags,
    and the hybrid system's cumulative positive work."""

    time_s: np.ndarray
    columns: dict[str, np.ndarray]  # CYCLE_COLUMNS

    @property
    def w_eng_ref_kwh(self) -> float:
        return w_eng_ref_kwh(self.columns["engine_speed_rpm"], self.columns["engine_torque_nm"])

    @property
    def w_sys_ref_kwh(self) -> float:
        return float(self.columns["system_work_kwh"][-1])


def read_cycle(path) -> MeasurementCycle:
    """A cycle file ``hdhils emission-cycle`` wrote (CSV, Parquet or MDF4): its columns, a 1 Hz time
    base, 0/1 flags and a cumulative work that does not fall; anything else is refused by name."""
    from hdhils.records import read_record

    record = read_record(path)
    missing = [c for c in CYCLE_COLUMNS if c not in record.columns]
    if missing:
        raise HdhilsError(f"{path}: not a cycle that 'hdhils emission-cycle' wrote: no column "
                          f"{', '.join(repr(c) for c in missing)}")
    t = record.time_s
    steps = np.diff(t)
    off = np.flatnonzero(np.abs(steps - 1.0 / RECORD_HZ) > 1e-6)
    if t.size < 3 or off.size:
        where = f"{record.where(off[0] + 1)}: time step {steps[off[0]]:g} s" if off.size else f"{path}: {t.size} rows"
        raise HdhilsError(f"{where}; expected the cycle at {RECORD_HZ:g} Hz (Ch.4 §8-1-3)")
    for name in FLAGS:
        bad = np.flatnonzero((record.columns[name] != 0.0) & (record.columns[name] != 1.0))
        if bad.size:
            raise HdhilsError(f"{record.where(bad[0])}: column {name!r}: expected 0 or 1, found "
                              f"{record.columns[name][bad[0]]:g}")
    fall = np.flatnonzero(np.diff(record.columns["system_work_kwh"]) < 0.0)
    if fall.size:
        raise HdhilsError(f"{record.where(fall[0] + 1)}: column 'system_work_kwh' falls; expected the cumulative "
                          "positive work of the hybrid system")
    return MeasurementCycle(t, {c: record.columns[c] for c in CYCLE_COLUMNS})
