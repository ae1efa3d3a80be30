"""Why an operation check's items do not pass (``hdhils check --explain``, Ch.1 §8 Table 1): per
judged item its figures against the limits, the largest residual (the model less the sheet) with
its time and the run's phase there, and what is known to remain, from docs/*_model_notes.md and
issue 26's reading of Attached Sheets 3 and 4 (hdhils's own model only: a results file is
another model's, of which nothing is known).

The phase is the sheet's at that row: at rest; within 1 s of a gear change (parallel: Ch.5 §6-1's
window around shifts); accelerating or decelerating (more than 0.1 m/s²); steady.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.constants import TABLE1_R2_MIN, TABLE1_SLOPE
from hdhils.procedures.operation_check import ITEMS, OperationCheck
from hdhils.procedures.reference_results import reference_results

SHIFT_WINDOW_S = 1.0
ACCEL_M_S2 = 0.1

# what is known to remain of hdhils's own model, by (model, mode) and item (issue 26's causes)
REPLAY_PARALLEL_VOLTAGE = ("the motor's command: the official ECU commands a percentage (65 % assist, about -78 % "
                           "regeneration), which the torque map's inverse does not recover on its plateaus (6.9-7.3 s, "
                           "37.8-40.4 s: issue 26 cause 1)")
SERIES_STORAGE = ("the replayed vehicle runs ahead of the sheet's (its body's inertia, issue 26 cause 8), the motor's "
                  "power with it; at rest the motor is off as the sheet's (session 15, cause 7)")
REMAINS = {
    ("parallel", "replay"): {
        "vehicle speed": "a gear change's time inside a 0.1 s sample moves the slope by about 1 % "
                         "(docs/parallel_model_notes.md, session 4; issue 26 cause 4)",
        "motor speed": "after 43.3 s the input side rings on the drive shaft while the sheet reads 0 (issue 26 "
                       "cause 3)",
        "RESS voltage": REPLAY_PARALLEL_VOLTAGE, "RESS current": REPLAY_PARALLEL_VOLTAGE,
        "RESS SOC": REPLAY_PARALLEL_VOLTAGE,
        "engine speed": "the clutch closed through the shifts (session 15); the slope: the shifts' timing within "
                        "a sample",
    },
    ("series", "replay"): {
        "vehicle speed": "the body's inertia: Sheet 2's 4144 kg against the 6030-6470 kg the sheet's accelerations "
                         "imply (issue 26 cause 8; j1 = 1325.4 by --fitted-constants); the brake's rectified pulses "
                         "(cause 6) move it by < 0.0002",
        "engine speed": "the engine runs under Sheet 2's revolution controller from 19.3 to 34.9 s, replayed open "
                        "loop (issue 26 cause 5)",
        "generator speed": "as the engine speed: its revolution controller, replayed open loop (issue 26 cause 5)",
        "RESS voltage": SERIES_STORAGE, "RESS current": SERIES_STORAGE, "RESS SOC": SERIES_STORAGE,
        "motor speed": "as the vehicle speed (the motor turns with the wheels)",
    },
}
SILS = ("hdhils's reference ECU is not the official one (unpublished): its strategy, constants and timing are "
        "this tool's reading of the sheets (docs/reference_ecu.md, docs/{model}_model_notes.md)")


@dataclass(frozen=True)
class Explained:
    item: str
    slope: float
    r2: float
    fails: str  # the criteria not met ("slope, r2"), "" when it passes
    residual: float  # the largest |model - sheet|, signed
    at_s: float
    phase: str
    remains: str


def explain(check: OperationCheck, mode: str) -> list[Explained]:
    """Each judged item's explanation (see the module); ``mode`` "replay", "sils" or "results"."""
    ref = reference_results(check.model, include_initial_row=True)
    rows = np.searchsorted(ref.time_s, check.time_s)  # the check's rows among the sheet's
    out = []
    for i in check.items:
        if i.item in check.inputs:
            continue
        column = ITEMS[check.model][i.item]
        residual = check.results[column] - ref[column][rows]
        k = int(np.nanargmax(np.abs(residual)))
        fails = ", ".join(n for n, ok in (("slope", i.slope_ok), ("intercept", i.intercept_ok), ("r2", i.r2_ok))
                          if not ok)
        remains = "" if mode == "results" or i.passed else (
            SILS.format(model=check.model) if mode == "sils" else REMAINS.get((check.model, mode), {}).get(i.item, ""))
        out.append(Explained(i.item, i.regression.slope, i.regression.r2, fails, float(residual[k]),
                             float(check.time_s[k]), phase(check.model, ref, int(rows[k])), remains))
    return out


def phase(model: str, ref, row: int) -> str:
    """The sheet's phase at ``row`` (see the module)."""
    t = ref.time_s
    v = ref["Speed Out" if model == "parallel" else "Vehicle Speed"] / 3.6
    if v[row] <= 0.01:
        return "at rest"
    if model == "parallel":
        changes = t[1:][np.diff(ref["shift_p"]) != 0]
        if np.any(np.abs(changes - t[row]) <= SHIFT_WINDOW_S):
            return "gear change"
    a = np.gradient(v, t)[row]
    return "accelerating" if a > ACCEL_M_S2 else "decelerating" if a < -ACCEL_M_S2 else "steady"


def explain_text(entries: list[Explained]) -> str:
    lines = [f"why (Table 1: slope {TABLE1_SLOPE[0]}-{TABLE1_SLOPE[1]}, r2 >= {TABLE1_R2_MIN}; the largest residual "
             "is the model less the sheet):"]
    shared = {e.remains for e in entries if e.remains}
    for e in entries:
        verdict = "passes" if not e.fails else f"fails {e.fails}"
        lines.append(f"  {e.item:<16} slope {e.slope:.5f}, r2 {e.r2:.5f}: {verdict}; largest residual {e.residual:+.4g} "
                     f"at {e.at_s:.1f} s ({e.phase})")
        if e.remains and len(shared) > 1:
            lines.append(f"  {'':<16} remains: {e.remains}")
    if len(shared) == 1:  # the same for every item (a SILS run): said once
        lines.append(f"  remains, every item not passing: {shared.pop()}")
    return "\n".join(lines) + "\n"


def explain_json(entries: list[Explained]) -> list[dict]:
    return [dict(vars(e)) for e in entries]
