"""SILS mode of the operation check (Ch.1 §8): the HEV model for approval with the embedded
reference parameters, run by the reference ECU model and the driver model.

The driver needs the reference speed of the run that produced Attached Sheet 3, which the
document does not give; the sheet's own vehicle speed stands in for it (so the check shows how
well ECU, driver and plant together reproduce the sheet). Initial SOC: the sheet's 60 %. The
clutch closes after a shift as the sheet shows (``matched_shifts=False``).
"""
from __future__ import annotations

from hdhils.params import reference
from hdhils.procedures.reference_results import reference_results
from hdhils.sim.parallel_sils import simulate

SHEET_COLUMNS = {"Speed Out": "Speed_Out", "Motor Rev": "Motor_Rev", "Motor Tq": "Motor_Tq",
                 "Ne_rpm Out": "Ne_rpm_Out", "RESS Current": "RESS_Current", "RESS SOC": "RESS_SOC",
                 "RESS Voltage": "RESS_Voltage", "Eng Tq": "Eng_Tq", "shift_p": "shift_p"}


def run_parallel_sils(ps=None):
    """Run the closed loop on the sheet's speed: (time, channels under the sheet's column names)."""
    ps = ps or reference("parallel")
    ref = reference_results("parallel")
    run = simulate(ps, ref.time_s, ref["Speed Out"], soc_pct=float(ref["RESS SOC"][0]), matched_shifts=False)
    return run.time_s, {sheet: run.channels[name] for sheet, name in SHEET_COLUMNS.items()}
