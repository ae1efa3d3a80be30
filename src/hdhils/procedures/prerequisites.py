"""What must hold before a procedure's figures count for approval, and what shows it.

Ch.3 §3-1 (and Ch.4 §8-1-1): the HEV model for approval passes the operation check of Ch.1 §8
(Table 1 against Attached Sheet 3 or 4) before the fuel consumption rate is calculated.
Ch.3 §3-2 (Ch.4 §8-1-2): the HILS system is verified against the actual vehicle by Chapter 5.

A verdict says PASS only where these hold besides the procedure's own criteria
(:class:`hdhils.procedures.fuel_economy.FuelEconomyResult`). The evidence is either a results
file of the user's own HILS that ``hdhils check --results`` accepts, or, without one, the
operation check of hdhils's own model run on the spot. The Chapter 5 verification is shown by the
JSON of ``hdhils verify``, or "not shown".
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.procedures import operation_check as oc

PASS, FAIL, NOT_SHOWN = "pass", "FAIL", "not shown"


@dataclass(frozen=True)
class Prerequisite:
    name: str
    short: str  # the name in a verdict line
    clause: str
    status: str  # PASS, FAIL or NOT_SHOWN
    evidence: str

    @property
    def passed(self) -> bool:
        return self.status == PASS

    def to_json(self) -> dict:
        return {"name": self.name, "short": self.short, "clause": self.clause, "status": self.status,
                "evidence": self.evidence, "pass": self.passed}


def _items(check) -> str:
    failed = [i.item for i in check.items if not i.passed]
    return (f"{len(check.items) - len(failed)} of {len(check.items)} Table 1 items pass"
            + (f" (not: {', '.join(failed)})" if failed else ""))


def operation_check(model: str, results_file: Path | str | None = None, clause: str = "Ch.3 §3-1",
                    ecu_constants: dict | None = None) -> Prerequisite:
    """Ch.3 §3-1 (Ch.4 §8-1-1 for the emission cycle: ``clause``) by ``results_file`` (the user's
    HILS run with the SILS reference ECU model and parameters), or by hdhils's own model run now in
    the configuration behind the figures (:func:`own_model_checks`, with the ``ecu_constants`` of the
    figures' runs)."""
    name, clause = "operation check of the HEV model for approval", f"{clause}, Ch.1 §8 Table 1"
    name = (name, "operation check")
    if results_file is not None:
        check = oc.check_results(model, *oc.read_results(results_file, model))
        return Prerequisite(*name, clause, PASS if check.passed else FAIL,
                            f"results of the user's HILS in {results_file}: {_items(check)}")
    checks = own_model_checks(model, _key(ecu_constants))
    used = checks["figures"]
    if "sheet" in checks:
        evidence = (f"hdhils's own parallel model with its reference ECU as behind these figures ('hdhils check "
                    f"parallel --mode sils --shifts matched'): {_items(used)}; with the clutch closing as Attached "
                    f"Sheet 3 shows ('--shifts sheet', the default): {_items(checks['sheet'])}")
    else:
        evidence = f"hdhils's own {model} model ('hdhils check {model} --mode sils'): {_items(used)}"
    if ecu_constants:
        evidence += f" (with the reference ECU constants given: {', '.join(sorted(ecu_constants))})"
    return Prerequisite(*name, clause, PASS if used.passed else FAIL,
                        evidence + "; give --operation-check RESULTS to show a HILS of your own")


def _key(ecu_constants: dict | None) -> tuple:
    """The constants as a hashable key (arrays as tuples)."""
    return tuple(sorted((k, tuple(v.tolist()) if hasattr(v, "tolist") else v) for k, v in (ecu_constants or {}).items()))


@functools.lru_cache(maxsize=None)
def own_model_checks(model: str, constants: tuple = ()) -> dict:
    """The operation check of hdhils's model: ``figures`` in the reference ECU's configuration of
    the procedures' runs (``constants``: :func:`_key` of the constants given); for the parallel
    model also ``sheet``, the configuration that follows Attached Sheet 3's clutch timing
    (:mod:`hdhils.procedures.sils`)."""
    from hdhils.procedures import sils

    given = {k: (np.array(v, dtype=float) if isinstance(v, tuple) else v) for k, v in constants}
    if model == "series":
        return {"figures": oc.check_results(model, *sils.run_series_sils(ecu_constants=given))}
    return {"figures": oc.check_results(model, *sils.run_parallel_sils(matched_shifts=True, ecu_constants=given)),
            "sheet": oc.check_results(model, *sils.run_parallel_sils(matched_shifts=False, ecu_constants=given))}


def hils_verification(clause: str = "Ch.3 §3-2", verification_file: Path | str | None = None, model: str = "",
                      purpose: str = "fuel") -> Prerequisite:
    """Ch.3 §3-2 (Ch.4 §8-1-2): the Chapter 5 verification, shown by ``verification_file``, the
    JSON ``hdhils verify --json`` wrote for this ``model`` (for the emission test with
    ``--purpose emission``, §6-2-4); without one "not shown"."""
    name = ("verification of the HILS system against the actual vehicle", "HILS verification", f"{clause}, Ch.5")
    if verification_file is None:
        return Prerequisite(*name, NOT_SHOWN, "no verification given (hdhils verify --json OUT; then "
                                              "--verification OUT)")
    import json

    from hdhils.errors import HdhilsError
    from hdhils.fileio import read_text

    try:
        doc = json.loads(read_text(verification_file, "JSON"))
        keys = {"pass", "criteria_met", "purpose", "model", "one_heap", "full", "vehicle"}
        if not isinstance(doc, dict) or not keys <= set(doc):
            raise ValueError("keys missing")
    except ValueError:
        raise HdhilsError(f"{verification_file}: expected the JSON that 'hdhils verify --json' writes") from None
    if model and doc["model"] != model:
        raise HdhilsError(f"{verification_file}: a verification of a {doc['model']} vehicle; expected a {model} one")
    where = f"{verification_file} (hdhils verify of {doc['vehicle']}, {doc['purpose']} test)"
    if purpose == "emission" and doc["purpose"] != "emission":
        return Prerequisite(*name, NOT_SHOWN, f"{where}: verified for the fuel economy test, the engine torque not "
                                              "judged; the emission test needs hdhils verify --purpose emission "
                                              "(Ch.5 §6-2-4)")
    if doc["pass"]:
        return Prerequisite(*name, PASS, f"{where}: every criterion of Ch.5 §6-1 and §6-2 met")
    if not doc["criteria_met"]:
        return Prerequisite(*name, FAIL, f"{where}: a criterion of Ch.5 §6-1 or §6-2 not met")
    return Prerequisite(*name, NOT_SHOWN, f"{where}: the criteria met, but on HILS runs made by hdhils's own model, "
                                          "not by the HILS system (hdhils verify --hils-one-heap --hils-full)")


def verdict(criteria_met: bool, prerequisites, met: str) -> str:
    """PASS only with the procedure's criteria (``met``: their clauses) and every prerequisite; else
    FAIL, or what holds and what does not."""
    if criteria_met and all(p.passed for p in prerequisites):
        return "PASS"
    if not criteria_met:
        return "FAIL"
    missing = [f"{p.short} {p.status}" for p in prerequisites if not p.passed]
    return f"NOT VALID FOR APPROVAL ({met} met; not met: {', '.join(missing)})"
