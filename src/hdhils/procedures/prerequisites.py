"""What must hold before a procedure's figures count for approval, and what shows it.

Ch.3 §3-1 (and Ch.4 §8-1-1): the HEV model for approval passes the operation check of Ch.1 §8
(Table 1 against Attached Sheet 3 or 4) before the fuel consumption rate is calculated.
Ch.3 §3-2 (Ch.4 §8-1-2): the HILS system is verified against the actual vehicle by Chapter 5.

Ch.3 §3-3 (Ch.4 §8-1-3): the simulated running is made on the HILS system, with the actual ECU.

A verdict says PASS only where these hold besides the procedure's own criteria
(:class:`hdhils.procedures.fuel_economy.FuelEconomyResult`), each shown by an artefact whose
provenance (:mod:`hdhils.provenance`) shows that it qualifies: an operation check of the same
model with the SILS reference parameters, or, without one, the operation check of hdhils's own
model run on the spot; a verification of this vehicle's parameter set whose HILS side was valid
real-time runs with an actual ECU. Anything else is "not shown", with the reason in one line.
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
    return _items_text(len(check.items), [i.item for i in check.items if not i.passed])


def _items_text(n: int, failed: list) -> str:
    return f"{n - len(failed)} of {n} Table 1 items pass" + (f" (not: {', '.join(failed)})" if failed else "")


def operation_check(model: str, results_file: Path | str | None = None, clause: str = "Ch.3 §3-1",
                    ecu_constants: dict | None = None, model_record: dict | None = None) -> Prerequisite:
    """Ch.3 §3-1 (Ch.4 §8-1-1 for the emission cycle: ``clause``) by ``results_file``, or by
    hdhils's own model run now in the configuration behind the figures (:func:`own_model_checks`,
    with the ``ecu_constants`` of the figures' runs).

    ``results_file`` is an operation check (``hdhils check --json``) or a run (``hdhils simulate``,
    ``hil``) whose provenance shows that it qualifies (:func:`check_reasons`): the HEV model behind
    these figures, with the SILS reference parameters and the reference ECU model for SILS (Ch.1
    §8). A file without provenance (a copy of Attached Sheet 3, a hand-made table) is "not shown".
    ``model_record``: the model behind the figures when it is not hdhils's own (a model FMU's
    provenance record): only a check of that model shows it, and none is run on the spot."""
    name = ("operation check of the HEV model for approval", "operation check")
    clause = f"{clause}, Ch.1 §8 Table 1"
    if results_file is not None:
        return _shown_check(model, Path(results_file), name, clause, model_record)
    if model_record is not None:
        from hdhils import provenance

        return Prerequisite(*name, clause, NOT_SHOWN, f"no operation check of "
                                                      f"{provenance.describe_model(model_record)} "
                                                      f"given (hdhils check {model} --mode sils --model-fmu FMU --json "
                                                      "CHECK.json; then --operation-check CHECK.json)")
    checks = own_model_checks(model, _key(ecu_constants))
    used = checks["figures"]
    if "sheet" in checks:
        evidence = (f"hdhils's own parallel model with its reference ECU as behind these figures ('hdhils check "
                    f"parallel --mode sils --shifts matched'): {_items(used)}; with the reference ECU through the "
                    f"shifts as Attached Sheet 3 shows it ('--shifts sheet', the default): {_items(checks['sheet'])}")
    else:
        evidence = f"hdhils's own {model} model ('hdhils check {model} --mode sils'): {_items(used)}"
    if ecu_constants:
        evidence += f" (with the reference ECU constants given: {', '.join(sorted(ecu_constants))})"
    return Prerequisite(*name, clause, PASS if used.passed else FAIL,
                        evidence + "; give --operation-check CHECK.json to show another check")


def check_reasons(prov: dict, model: str, model_record: dict | None = None) -> list[str]:
    """Why an artefact does not show the operation check of the model behind this version's figures
    (empty: it does): Ch.1 §8 runs the HEV model for approval with the SILS reference parameters
    (Attached Sheet 1 or 2) and the reference ECU model for SILS (in the simulation, or as the
    emulator on a bus)."""
    from hdhils import provenance
    from hdhils.params import reference

    reasons = []
    if prov.get("artefact") not in ("operation-check", "run", "hil-run"):
        reasons.append(f"it is a {prov.get('artefact')} record, not an operation check or a run")
    made, behind = prov.get("model") or {}, model_record or provenance.model_identity(model)
    if not provenance.same_model(made, behind):
        reasons.append(f"its model, {provenance.describe_model(made) if made else 'unknown'}, is not the one behind "
                       f"these figures ({provenance.describe_model(behind)})")
    if prov.get("parameters_sha256") != reference(model).sha256():
        reasons.append(f"its parameters ({prov.get('parameters_source')}) are not the SILS reference parameters of "
                       f"Attached Sheet {1 if model == 'parallel' else 2}")
    if (prov.get("ecu") or {}).get("kind") not in ("reference", "reference-frame", "emulator"):
        reasons.append(f"its ECU is {(prov.get('ecu') or {}).get('description', 'unknown')}, not the reference ECU "
                       "model for SILS")
    return reasons


def _shown_check(model: str, path: Path, name, clause: str, model_record: dict | None = None) -> Prerequisite:
    import json

    from hdhils import provenance

    prov, why = provenance.read(path)
    if prov is None:
        return Prerequisite(*name, clause, NOT_SHOWN, why)
    reasons = check_reasons(prov, model, model_record)
    if reasons:
        return Prerequisite(*name, clause, NOT_SHOWN, f"{path}: {'; '.join(reasons)}")
    if prov["artefact"] == "operation-check":
        doc = json.loads(path.read_text(encoding="utf-8"))
        judged = [i for i in doc.get("items", []) if not i.get("input")]
        failed = [i["item"] for i in judged if not i.get("pass")]
        passed, found = bool(doc.get("pass")) and bool(judged), _items_text(len(judged), failed)
    else:
        check = oc.check_results(model, *oc.read_results(path, model))
        passed, found = check.passed, _items(check)
    return Prerequisite(*name, clause, PASS if passed else FAIL, f"{path} ({provenance.describe(prov)}): {found}")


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


def hils_verification(clause: str = "Ch.3 §3-2", verification_file: Path | str | None = None, ps=None,
                      purpose: str = "fuel") -> Prerequisite:
    """Ch.3 §3-2 (Ch.4 §8-1-2): the Chapter 5 verification, shown by ``verification_file``, the
    JSON ``hdhils verify --json`` wrote, if its provenance shows a verification of this vehicle's
    parameter set ``ps`` whose HILS side was valid real-time ``hil`` runs with an actual ECU
    (:func:`hils_run_reasons`); for the emission test one made with ``--purpose emission``
    (§6-2-4). Else "not shown", with the reason."""
    import json

    from hdhils import provenance

    name = ("verification of the HILS system against the actual vehicle", "HILS verification", f"{clause}, Ch.5")
    if verification_file is None:
        return Prerequisite(*name, NOT_SHOWN, "no verification given (hdhils verify --json OUT; then "
                                              "--verification OUT)")
    path = Path(verification_file)
    prov, why = provenance.read(path)
    if prov is None:
        return Prerequisite(*name, NOT_SHOWN, why)
    if prov.get("artefact") != "verification":
        return Prerequisite(*name, NOT_SHOWN, f"{path}: a {prov.get('artefact')} record, not a verification "
                                              "(hdhils verify --json)")
    doc = json.loads(path.read_text(encoding="utf-8"))
    where = f"{path} (hdhils verify of {prov.get('parameters_source')}, {doc.get('purpose')} test)"
    if ps is not None and prov.get("parameters_sha256") != ps.sha256():
        return Prerequisite(*name, NOT_SHOWN, f"{where}: a verification of another parameter set (sha256 "
                                              f"{str(prov.get('parameters_sha256'))[:12]}) than this vehicle's "
                                              f"({ps.source}, {ps.sha256()[:12]})")
    if purpose == "emission" and doc.get("purpose") != "emission":
        return Prerequisite(*name, NOT_SHOWN, f"{where}: verified for the fuel economy test, the engine torque not "
                                              "judged; the emission test needs hdhils verify --purpose emission "
                                              "(Ch.5 §6-2-4)")
    if not doc.get("criteria_met"):
        return Prerequisite(*name, FAIL, f"{where}: a criterion of Ch.5 §6-1 or §6-2 not met")
    side = [f"{key}: {'; '.join(r)}" for key in HILS_RUNS
            if (r := hils_run_reasons(prov.get("upstream", {}).get(key), ps))]
    if side:
        return Prerequisite(*name, NOT_SHOWN, f"{where}: the criteria met, but its HILS side was not the HILS system "
                                              f"(Ch.5 §5-1): {' / '.join(side)}")
    if not doc.get("pass"):
        unmet = [f"{p.get('short')} {p.get('status')}" for p in doc.get("prerequisites", []) if not p.get("pass")]
        return Prerequisite(*name, NOT_SHOWN, f"{where}: the criteria met, but not the verification's own "
                                              f"prerequisites ({', '.join(unmet) or 'not recorded'})")
    return Prerequisite(*name, PASS, f"{where}: every criterion of Ch.5 §6-1 and §6-2 met, on valid HILS runs with "
                                     "the actual ECU")


HILS_RUNS = ("hils_one_heap", "hils_full")


def hils_run_reasons(prov: dict | None, ps=None) -> list[str]:
    """Why a run is not a run of the HILS system of Ch.1 §3-4 (empty: it is): a ``hil`` run in real
    time against an actual ECU over CAN, valid (:attr:`hdhils.hil.loop.HilResult.valid`), of the
    parameter set ``ps`` (if given)."""
    if prov is None:
        return ["no provenance of the run"]
    reasons = []
    if prov.get("artefact") != "hil-run":
        reasons.append(f"made by '{prov.get('command')}', not by hdhils hil")
    kind = (prov.get("ecu") or {}).get("kind")
    if kind != "can":
        reasons.append(f"ECU: {(prov.get('ecu') or {}).get('description', 'unknown')}, not an actual ECU over CAN")
    if prov.get("artefact") == "hil-run" and prov.get("mode") != "real time":
        reasons.append(f"run in {prov.get('mode')}, not in real time")
    if not prov.get("valid"):
        reasons.append("the run was INVALID (" + "; ".join(prov.get("reasons") or ["no reason recorded"]) + ")")
    if ps is not None and prov.get("parameters_sha256") != ps.sha256():
        reasons.append(f"of another parameter set ({prov.get('parameters_source')}) than this vehicle's ({ps.source})")
    if "log" in prov and not prov["log"]:  # a run a procedure made on the HILS loop (hdhils.hil.runs)
        reasons.append("its log not kept (give --report DIR)")
    return reasons


SILS_RUNS = "hdhils's model with its reference ECU model for SILS (SILS)"  # what makes the runs by default


def hils_running(clause: str, runs_by: str | None = None, runs: list | None = None, ps=None) -> Prerequisite:
    """Ch.3 §3-3, Ch.4 §8-1-3: the simulated running is made on the HILS system (the HEV model for
    approval against the actual ECU). ``runs``: the provenance of every run the procedure made on
    the HILS loop (:class:`hdhils.hil.runs.HilRuns`): shown when each is a valid real-time run
    against an actual ECU over CAN of this vehicle's set (:func:`hils_run_reasons`) whose log was
    kept; else (SILS, FMUs, the emulator: ``runs_by`` says which) not shown."""
    name = ("simulated running on the HILS system with the actual ECU", "HILS running", f"{clause}, Ch.1 §3-4")
    if not runs:
        ran = runs_by or SILS_RUNS
        return Prerequisite(*name, NOT_SHOWN, f"the runs were made with {ran}, not on the HILS system with the actual "
                                              "ECU over CAN (--ecu can)")
    by_reasons: dict[str, list[str]] = {}  # the same reasons for many runs said once, with the runs named
    for prov in runs:
        reasons = hils_run_reasons(prov, ps)
        if reasons:
            by_reasons.setdefault("; ".join(reasons), []).append(str(prov.get("run")))
    if by_reasons:
        n = sum(len(names) for names in by_reasons.values())
        return Prerequisite(*name, NOT_SHOWN, f"{n} of {len(runs)} run(s) not a valid real-time run of the HILS system "
                                              "with the actual ECU: " + " / ".join(
                                                  f"{', '.join(names)}: {why}" for why, names in by_reasons.items()))
    return Prerequisite(*name, PASS, f"every run ({len(runs)}) a valid real-time HIL run of this parameter set against "
                                     "the actual ECU over CAN, its log kept")


def cycle_prerequisite(path: Path | str) -> Prerequisite:
    """Ch.4 §9-3: the bench run is judged against an exhaust gas measurement cycle of §8, valid for
    approval: shown by the cycle's provenance (``hdhils emission-cycle``)."""
    from hdhils import provenance

    name = ("the exhaust gas measurement cycle valid for approval (Ch.4 §8)", "cycle", "Ch.4 §8, §9-3")
    prov, why = provenance.read(path)
    if prov is None:
        return Prerequisite(*name, NOT_SHOWN, why)
    if prov.get("artefact") != "emission-cycle":
        return Prerequisite(*name, NOT_SHOWN, f"{path}: a {prov.get('artefact')} record, not an emission cycle")
    where = f"{path} ({provenance.describe(prov)})"
    if not prov.get("valid"):
        status = FAIL if prov.get("criteria_met") is False else NOT_SHOWN
        return Prerequisite(*name, status, f"{where}: NOT VALID FOR APPROVAL ({'; '.join(prov.get('reasons') or [])})")
    return Prerequisite(*name, PASS, f"{where}: valid for approval")


def not_met_reasons(criteria_met: bool, prerequisites, criteria: str = "the procedure's own criteria not met") -> list[str]:
    """A result's provenance reasons: ``criteria`` if its own criteria were not met, and each
    prerequisite that did not hold with its evidence."""
    return ([] if criteria_met else [criteria]) + [f"{p.short} {p.status}: {p.evidence}" for p in prerequisites
                                                   if not p.passed]


def verdict(criteria_met: bool, prerequisites, met: str) -> str:
    """PASS only with the procedure's criteria (``met``: their clauses) and every prerequisite; else
    FAIL, or what holds and what does not."""
    if criteria_met and all(p.passed for p in prerequisites):
        return "PASS"
    if not criteria_met:
        return "FAIL"
    missing = [f"{p.short} {p.status}" for p in prerequisites if not p.passed]
    return f"NOT VALID FOR APPROVAL ({met} met; not met: {', '.join(missing)})"
