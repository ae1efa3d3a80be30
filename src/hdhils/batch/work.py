"""One variant's run on a batch worker: the procedure on the variant's set, its figures as one row
and its whole result as JSON, or the error that stopped it (the other variants go on).

Procedures: ``fuel-economy`` (Ch.3 §3: per mode km/L, SOC0, dAh, dE/C, speed deviations; the
combined km/L; criteria and prerequisites), ``emission-cycle`` (Ch.4 §8: W_eng_ref, W_sys_ref,
dE/W_eng_ref, the speed trace) and ``simulate`` (a run over a trace: the engine model's fuel, the
distance, dAh). Each runs as its command does with one process (the batch's parallelism is the
variants'); the results are those of the command on the same set, to the digit.
"""
from __future__ import annotations

import math

from hdhils.errors import HdhilsError

PROCEDURES = ("fuel-economy", "emission-cycle", "simulate")


def run_variant(variant, procedure: str, options: dict, command: str) -> dict:
    """The record of ``variant``'s run (:class:`hdhils.batch.variants.Variant`): its name, inputs,
    input hash, figures (a flat dict of the result's numbers and flags), verdict (``pass``: None
    for simulate, which has none), warnings, the whole result and its provenance, or ``error``."""
    record = {"variant": variant.name, "input_sha256": variant.input_sha256(procedure, options),
              "settings": variant.settings, "category": variant.category or options.get("category"),
              "parameters_sha256": variant.ps.sha256(),
              "figures": {}, "pass": None, "warnings": [], "error": None, "result": None, "provenance": None}
    try:
        result, passed, warnings, reasons = _run(variant, procedure, options)
    except HdhilsError as e:
        return {**record, "error": str(e)}
    from hdhils import provenance

    doc = result if isinstance(result, dict) else result.to_json()
    record.update(figures=flat_figures(doc), result=doc, warnings=warnings, **{"pass": passed})
    record["provenance"] = provenance.record(
        "run" if procedure == "simulate" else procedure, command=command, model=provenance.model_identity(variant.ps.model), ecu=provenance.ecu("reference"),
        ps=variant.ps, inputs=[], valid=bool(passed), reasons=reasons, variant=variant.name,
        input_sha256=record["input_sha256"])
    return record


def _run(variant, procedure: str, options: dict):
    """(result, passed, warnings, reasons not valid) of the procedure on the variant's set."""
    ps = variant.ps
    if procedure == "simulate":
        from hdhils.cycles import load_cycle
        from hdhils.sim import simulator

        cycle = load_cycle(options.get("cycle") or "je05")
        run = simulator(ps.model)(ps, cycle.time_s, cycle.speed_kmh, soc_pct=options.get("soc"))
        doc = {"cycle": cycle.name, "duration_s": float(run.time_s[-1] - run.time_s[0]), "fuel_l": run.fuel_l,
               "distance_km": float(run.channels["Distance"][-1]), "delta_ah": run.delta_ah,
               "storage_limited_s": run.storage_limited_s}
        return doc, None, [], ["a simulation run, no procedure's verdict"]
    from hdhils.procedures.fuel_economy import default_transmission

    transmission = options.get("transmission") or default_transmission(ps.model)
    if procedure == "emission-cycle":
        from hdhils.procedures.emission_cycle import emission_cycle

        result = emission_cycle(ps, transmission, operation_check_file=options.get("operation_check"),
                                verification_file=options.get("verification"), jobs=1)
        criteria_met = result.valid
    else:
        from hdhils.procedures.categories import category_spec
        from hdhils.procedures.fuel_economy import fuel_economy

        category = variant.category or options.get("category")
        if category is None:
            raise HdhilsError(f"variant {variant.name}: no category (a 'category' column, or --category)")
        result = fuel_economy(ps, category_spec(category), transmission, intercity_file=options.get("intercity"),
                              operation_check_file=options.get("operation_check"),
                              verification_file=options.get("verification"), jobs=1)
        criteria_met = result.criteria_met
    from hdhils.procedures.prerequisites import not_met_reasons

    return result, bool(result.passed), list(result.warnings), not_met_reasons(criteria_met, result.prerequisites)


def flat_figures(doc: dict, prefix: str = "") -> dict:
    """A result's numbers, flags and words as one row: nested tables joined by ``_``
    (``modes_city_km_per_l``), lists left out but for the prerequisites not met."""
    out = {}
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flat_figures(value, f"{name}_"))
        elif key == "prerequisites" and isinstance(value, list):
            out["prerequisites_not_met"] = "; ".join(p.get("short", "") for p in value if not p.get("pass"))
        elif isinstance(value, (bool, int, str)) or value is None:
            out[name] = value
        elif isinstance(value, float):
            out[name] = value if math.isfinite(value) else None
        elif key == "speed_violations" and isinstance(value, list):
            out[name] = len(value)
    return out
