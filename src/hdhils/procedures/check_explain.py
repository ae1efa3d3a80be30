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
REPLAY_PARALLEL_SHIFTS = ("the shifts: the replayed vehicle gains 0.05-0.15 km/h over each gear change and holds it "
                          "between (6th gear, 17-30 s: +0.30 to +0.32 km/h steady), the synchroniser's and the "
                          "clutch spring's work within a shift that the 0.1 s rows do not resolve (issue 26 cause 4: "
                          "the changes are taken at their thresholds' crossings)")
REPLAY_PARALLEL_STORAGE = ("the motor's power at the replay's own motor speed, which follows the vehicle's (+0.6 % "
                           "in 6th gear) and the shifts' transients; at the sheet's own speed and voltage the maps "
                           "give the current slope 1.0026, r2 0.9998 at the reconstructed command (issue 26 cause 1: "
                           "the sheet's %, held on the maps' plateaus)")
SERIES_STORAGE = ("the replayed vehicle runs ahead of the sheet's (its body's inertia, issue 26 cause 8), the motor's "
                  "power with it; at rest the motor is off as the sheet's (session 15, cause 7)")
REMAINS = {
    ("parallel", "replay"): {
        "vehicle speed": REPLAY_PARALLEL_SHIFTS,
        "motor speed": "as the vehicle speed (+23 r/min in 6th gear), and the shifts' transients: the largest "
                       "residuals fall within 0.3 s of a gear change; at rest it stops with the wheel (cause 3)",
        "motor torque": "the maps' torque at the reconstructed command and the replay's own motor speed: where that "
                        "speed leaves the sheet's (the input side's swing after the clutch opens at 42.2 s, the "
                        "shifts)",
        "RESS voltage": REPLAY_PARALLEL_STORAGE, "RESS current": REPLAY_PARALLEL_STORAGE,
        "RESS SOC": REPLAY_PARALLEL_STORAGE,
        "engine speed": "the shifts' transients (the clutch closed through them, its spring swinging the engine); "
                        "the clutch closes and opens within its interval (cause 4)",
    },
    ("series", "replay"): {
        "vehicle speed": "the body's inertia: Sheet 2's 4144 kg against the 6030-6470 kg the sheet's accelerations "
                         "imply (issue 26 cause 8: --fitted-constants with body_inertia_kgm2 = 1325.4 gives slope "
                         "1.0051); the brake's rectified pulses (cause 6) move it by < 0.0002",
        "engine speed": "the start and the firing within their 0.1 s intervals (taken at the reference ECU's SOC and "
                        "firing speed, cause 4); from 19.3 to 34.9 s the engine runs under its revolution control "
                        "(cause 5)",
        "generator speed": "as the engine speed (the generator turns with it)",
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
