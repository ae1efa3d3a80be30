"""SILS mode of the operation check (Ch.1 §8): the HEV model for approval with the embedded
reference parameters, run by the reference ECU model and the driver model (parallel: Attached
Sheet 3; series: Attached Sheet 4, the same way).

The driver needs the reference speed of the run that produced Attached Sheet 3, which the
document does not give; the sheet's own vehicle speed stands in for it (so the check shows how
well ECU, driver and plant together reproduce the sheet). Initial SOC: the sheet's 60 %. The
reference ECU runs through the shifts as the sheet shows (``matched_shifts=False``: the clutch
closed, the engine at its setting, no active damping; :mod:`hdhils.control.ecu_parallel`).
"""
from __future__ import annotations

from hdhils.params import reference
from hdhils.procedures.operation_check import HDHILS_NAMES
from hdhils.procedures.reference_results import reference_results
from hdhils.sim import parallel_sils, series_sils

SHEET_COLUMNS, SERIES_SHEET_COLUMNS = HDHILS_NAMES["parallel"], HDHILS_NAMES["series"]


def run_parallel_sils(ps=None, matched_shifts: bool = False, ecu_constants: dict | None = None, **options):
    """Run the closed loop on the sheet's speed: (time, channels under the sheet's column names).
    ``matched_shifts`` False (the default): the reference ECU through the shifts as the sheet shows;
    True: as in the procedures' runs (:mod:`hdhils.control.ecu_parallel`). ``ecu_constants``: the
    reference ECU's constants in place of its defaults (:mod:`hdhils.control.ecu_constants`).
    ``options`` as for the model's ``simulate`` (``external_ecu``, ``frame_s``: an ECU outside it;
    ``simulate``: another model's, :class:`hdhils.fmi.plant.PlantFmuSimulate`)."""
    ps = ps or reference("parallel")
    ref = reference_results("parallel")
    simulate = options.pop("simulate", parallel_sils.simulate)
    run = simulate(ps, ref.time_s, ref["Speed Out"], soc_pct=float(ref["RESS SOC"][0]), matched_shifts=matched_shifts,
                   ecu_constants=ecu_constants, **options)
    return run.time_s, {sheet: run.channels[name] for sheet, name in SHEET_COLUMNS.items()}


def run_series_sils(ps=None, ecu_constants: dict | None = None, **options):
    """Run the series closed loop on Attached Sheet 4's speed from its 60 % SOC: (time, channels
    under the sheet's column names); ``options`` as for :func:`run_parallel_sils`."""
    ps = ps or reference("series")
    ref = reference_results("series")
    simulate = options.pop("simulate", series_sils.simulate)
    run = simulate(ps, ref.time_s, ref["Vehicle Speed"], soc_pct=float(ref["RESS SOC"][0]), ecu_constants=ecu_constants,
                   **options)
    return run.time_s, {sheet: run.channels[name] for sheet, name in SERIES_SHEET_COLUMNS.items()}
