"""What must hold before a procedure's figures count for approval, and what shows it.

Ch.3 §3-1 (and Ch.4 §8-1-1): the HEV model for approval passes the operation check of Ch.1 §8
(Table 1 against Attached Sheet 3 or 4) before the fuel consumption rate is calculated.
Ch.3 §3-2 (Ch.4 §8-1-2): the HILS system is verified against the actual vehicle by Chapter 5.

A verdict says PASS only where these hold besides the procedure's own criteria
(:class:`hdhils.procedures.fuel_economy.FuelEconomyResult`). The evidence is either a results
file of the user's own HILS that ``hdhils check --results`` accepts, or, without one, the
operation check of hdhils's own model run on the spot. No Chapter 5 verification is in this
version, so that prerequisite is "not shown" until one is.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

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


def operation_check(model: str, results_file: Path | str | None = None, clause: str = "Ch.3 §3-1") -> Prerequisite:
    """Ch.3 §3-1 (Ch.4 §8-1-1 for the emission cycle: ``clause``) by ``results_file`` (the user's
    HILS run with the SILS reference ECU model and parameters), or by hdhils's own model run now in
    the configuration behind the figures (:func:`own_model_checks`)."""
    name, clause = "operation check of the HEV model for approval", f"{clause}, Ch.1 §8 Table 1"
    name = (name, "operation check")
    if results_file is not None:
        check = oc.check_results(model, *oc.read_results(results_file, model))
        return Prerequisite(*name, clause, PASS if check.passed else FAIL,
                            f"results of the user's HILS in {results_file}: {_items(check)}")
    checks = own_model_checks(model)
    used = checks["figures"]
    if "sheet" in checks:
        evidence = (f"hdhils's own parallel model with its reference ECU as behind these figures ('hdhils check "
                    f"parallel --mode sils --shifts matched'): {_items(used)}; with the clutch closing as Attached "
                    f"Sheet 3 shows ('--shifts sheet', the default): {_items(checks['sheet'])}")
    else:
        evidence = f"hdhils's own {model} model ('hdhils check {model} --mode sils'): {_items(used)}"
    return Prerequisite(*name, clause, PASS if used.passed else FAIL,
                        evidence + "; give --operation-check RESULTS to show a HILS of your own")


@functools.lru_cache(maxsize=None)
def own_model_checks(model: str) -> dict:
    """The operation check of hdhils's model: ``figures`` in the reference ECU's configuration of
    the procedures' runs; for the parallel model also ``sheet``, the configuration that follows
    Attached Sheet 3's clutch timing (:mod:`hdhils.procedures.sils`)."""
    from hdhils.procedures import sils

    if model == "series":
        return {"figures": oc.check_results(model, *sils.run_series_sils())}
    return {"figures": oc.check_results(model, *sils.run_parallel_sils(matched_shifts=True)),
            "sheet": oc.check_results(model, *sils.run_parallel_sils(matched_shifts=False))}


def hils_verification(clause: str = "Ch.3 §3-2") -> Prerequisite:
    """Ch.3 §3-2 (Ch.4 §8-1-2): no Chapter 5 verification in this version."""
    return Prerequisite("verification of the HILS system against the actual vehicle", "HILS verification",
                        f"{clause}, Ch.5", NOT_SHOWN,
                        "Chapter 5 (one-heap and overall verification) is not in this version of hdhils")


def verdict(criteria_met: bool, prerequisites, met: str) -> str:
    """PASS only with the procedure's criteria (``met``: their clauses) and every prerequisite; else
    FAIL, or what holds and what does not."""
    if criteria_met and all(p.passed for p in prerequisites):
        return "PASS"
    if not criteria_met:
        return "FAIL"
    missing = [f"{p.short} {p.status}" for p in prerequisites if not p.passed]
    return f"NOT VALID FOR APPROVAL ({met} met; not met: {', '.join(missing)})"
