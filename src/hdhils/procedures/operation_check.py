"""Operation check of the HEV model for approval (Kokujikan No. 281, Ch.1 §8, Table 1).

The model's results, run with the SILS reference parameters and the reference ECU, are held
against the SILS reference calculation results (Attached Sheet 3 for the parallel model, 4 for
the series model): for each verification item, the regression of the result on the reference
must have a slope of 0.9995-1.0005, an intercept within +-0.05 % of the item's maximum value and
a determination coefficient of 0.995 or more.

Results are compared at the sheet's 0.1 s times. A results table on another time base is
linearly interpolated onto them (it must cover them); the sheet's all-zero t = 0 row is left
out unless asked for (see ``data/ERRATA.md``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.csvio import columns_csv
from hdhils.errors import HdhilsError
from hdhils.procedures.reference_results import TIME, reference_results
from hdhils.procedures.stats import ItemCheck, table1_check
from hdhils.records import read_record

# Table 1 verification items -> the reference sheet's column. The series check adds the
# generator's speed and torque, which Attached Sheet 4 records as well.
# a results record whose vehicle speed correlates less with the sheet's is not a run of the sheet's
# trace (the first 45 s of a JE05 run: r² 0.011; hdhils's own runs of the sheets: above 0.99):
# refused with that reason, not judged item by item
FOLLOWS_TRACE_R2 = 0.9
ITEMS = {
    "parallel": {
        "vehicle speed": "Speed Out", "motor speed": "Motor Rev", "motor torque": "Motor Tq",
        "RESS voltage": "RESS Voltage", "RESS current": "RESS Current", "RESS SOC": "RESS SOC",
        "engine speed": "Ne_rpm Out", "engine torque": "Eng Tq",
    },
    "series": {
        "vehicle speed": "Vehicle Speed", "motor speed": "Motor Speed", "motor torque": "Motor Tq",
        "RESS voltage": "RESS Voltage", "RESS current": "RESS Current", "RESS SOC": "RESS SOC",
        "engine speed": "Eng_Ne", "engine torque": "EgDrive Tq",
        "generator speed": "Gen speed", "generator torque": "Gen_Tq Nm",
    },
}

# the sheets' columns under the names the models log them by (Tables 2 and 3, ``hdhils simulate``)
PARALLEL_NAMES = {"Speed Out": "Speed_Out", "Motor Rev": "Motor_Rev", "Motor Tq": "Motor_Tq",
                  "Ne_rpm Out": "Ne_rpm_Out", "RESS Current": "RESS_Current", "RESS SOC": "RESS_SOC",
                  "RESS Voltage": "RESS_Voltage", "Eng Tq": "Eng_Tq", "shift_p": "shift_p"}
SERIES_NAMES = {"Vehicle Speed": "Vehicle_Speed", "Motor Speed": "Motor_Speed", "Motor Tq": "Motor_Tq",
                "RESS Current": "RESS_Current", "RESS SOC": "RESS_SOC", "RESS Voltage": "RESS_Voltage",
                "Eng_Ne": "Eng_Ne", "EgDrive Tq": "EgDriveTq", "Gen speed": "Gen_speed", "Gen_Tq Nm": "Gen_Tq"}
HDHILS_NAMES = {"parallel": PARALLEL_NAMES, "series": SERIES_NAMES}


@dataclass(frozen=True)
class OperationCheck:
    model: str
    items: list[ItemCheck]
    time_s: np.ndarray
    results: dict[str, np.ndarray]  # the checked channels at the sheet's times, by sheet column
    inputs: tuple[str, ...] = ()  # items fed to the model from the sheet (replay): shown, not judged

    @property
    def passed(self) -> bool:
        return all(i.passed for i in self.items if i.item not in self.inputs)

    def to_json(self) -> dict:
        return {"model": self.model, "clause": "Kokujikan No. 281, Ch.1 §8, Table 1", "pass": self.passed,
                "compared": window_text(self),
                "items": [{"item": i.item, "slope": i.regression.slope, "intercept": i.regression.intercept,
                           "intercept_limit": i.intercept_limit, "r2": i.regression.r2, "n": i.regression.n,
                           "slope_ok": i.slope_ok, "intercept_ok": i.intercept_ok, "r2_ok": i.r2_ok,
                           "input": i.item in self.inputs, "pass": None if i.item in self.inputs else i.passed}
                          for i in self.items]}


def check_results(model: str, time_s, channels: dict[str, np.ndarray], *,
                  include_initial_row: bool = False, inputs: tuple[str, ...] = (),
                  source: str = "results") -> OperationCheck:
    """Table 1 on every verification item; ``channels`` are keyed by the sheet's column names.
    ``inputs``: items the model was fed from the sheet (a replay), shown but not judged; ``source``
    the results' name in an error (their file)."""
    ref = reference_results(model, include_initial_row=include_initial_row)
    time_s = np.asarray(time_s, dtype=float)
    if time_s.ndim != 1 or time_s.size < 2 or np.any(np.diff(time_s) <= 0):
        raise HdhilsError(f"{source}: the time column must increase strictly")
    tol = 1e-9
    if time_s[0] > ref.time_s[0] + tol or time_s[-1] < ref.time_s[-1] - tol:
        raise HdhilsError(f"{source}: time {time_s[0]:g} .. {time_s[-1]:g} s does not cover the reference "
                          f"{ref.time_s[0]:g} .. {ref.time_s[-1]:g} s")
    missing = [col for col in ITEMS[model].values() if col not in channels]
    if missing:
        raise HdhilsError(f"{source}: missing column(s) {', '.join(missing)}; the check needs "
                          f"{', '.join(ITEMS[model].values())}")
    at_ref = {col: np.interp(ref.time_s, time_s, np.asarray(channels[col], dtype=float))
              for col in ITEMS[model].values()}
    speed = ITEMS[model]["vehicle speed"]
    followed = table1_check("vehicle speed", ref[speed], at_ref[speed]).regression.r2
    if not followed >= FOLLOWS_TRACE_R2:  # NaN too: a run at rest
        raise HdhilsError(f"{source}: the vehicle speed does not follow the sheet's trace over its {ref.time_s[0]:g} .. "
                          f"{ref.time_s[-1]:g} s (r² {followed:.3f}, below {FOLLOWS_TRACE_R2:g}): the check "
                          f"compares a run of Attached Sheet {3 if model == 'parallel' else 4}'s own speed pattern "
                          f"(hdhils check {model} --mode sils runs it), not of another cycle")
    items = [table1_check(item, ref[col], at_ref[col]) for item, col in ITEMS[model].items()]
    return OperationCheck(model, items, ref.time_s, at_ref, tuple(inputs))


def read_results(path: Path | str, model: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A results record (CSV, Parquet or MDF4, :func:`hdhils.records.read_record`) with a ``TIME sec`` or
    ``time_s`` column and the sheet's column names or the models' own (``Speed Out`` or
    ``Speed_Out``: a run of ``hdhils simulate`` is checked as it is); keyed by the sheet's names."""
    record = read_record(path, time_names=(TIME, "time_s"))
    channels = dict(record.columns)
    for sheet, name in HDHILS_NAMES[model].items():
        if sheet not in channels and name in channels:
            channels[sheet] = channels[name]
    return record.time_s, channels


def results_csv(check: OperationCheck) -> str:
    """The checked channels at the sheet's times, under the sheet's column names."""
    return columns_csv(TIME, check.time_s, check.results, ".1f")


def window_text(check: OperationCheck) -> str:
    """Where the results were compared: the sheet's rows (a longer run is read there only)."""
    sheet = 3 if check.model == "parallel" else 4
    return f"Attached Sheet {sheet}'s {check.time_s.size} rows, {check.time_s[0]:g} to {check.time_s[-1]:g} s"


def table_text(check: OperationCheck) -> str:
    head = f"{'item':<18}{'slope':>10}{'intercept':>12}{'limit':>10}{'r2':>9}  result"
    lines = [f"Operation check, {check.model} model (Ch.1 §8, Table 1: slope 0.9995-1.0005, "
             f"|intercept| <= 0.05 % of max, r2 >= 0.995)", f"compared at {window_text(check)}", head]
    for i in check.items:
        r = i.regression
        flags = "" if i.passed else " (" + ", ".join(n for n, ok in (("slope", i.slope_ok), ("intercept",
                                                     i.intercept_ok), ("r2", i.r2_ok)) if not ok) + ")"
        verdict = "input (fed from the sheet: not a verdict)" if i.item in check.inputs else \
            f"{'pass' if i.passed else 'FAIL'}{flags}"
        lines.append(f"{i.item:<18}{r.slope:>10.5f}{r.intercept:>12.4f}{i.intercept_limit:>10.4f}{r.r2:>9.5f}  "
                     f"{verdict}")
    lines.append(f"overall: {'PASS' if check.passed else 'FAIL'}")
    return "\n".join(lines) + "\n"

