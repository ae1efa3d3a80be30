"""``hdhils verify``: the HILS verification against the actual vehicle (Ch.5). Exit 0 when every
criterion and prerequisite holds, 3 when one does not, 1 on a user error (nothing written)."""
from __future__ import annotations

from contextlib import ExitStack

from hdhils.cli.common import (POSITIVE, PROCEDURE_ECU_OPTION, add_ecu_fmu_options, add_hil_run_options, channel_map,
                               check_ecu, number)
from hdhils.cli.procedure import (finish_procedure, hil_runs, procedure_provenance, procedure_runs, runs_by,
                                  vehicle_inputs, vehicle_name)
from hdhils.fileio import check_outputs


def cmd_verify(args) -> int:
    from hdhils import provenance
    from hdhils.params import load
    from hdhils.procedures import verification as vf
    from hdhils.progress import Progress
    from hdhils.report.verification import build_report, table_text

    check_outputs([args.json], reports=[args.report])
    ps = load(args.vehicle)
    check_ecu(ps, args.ecu)
    names = channel_map(args.channels, vf.NAMES)
    one_heap = vf.read_measured(args.one_heap, ps, names)
    full = vf.read_measured(args.full, ps, names)
    hils = {key: vf.read_hils(path, ps.model) if path else None
            for key, path in (("hils_one_heap", args.hils_one_heap), ("hils_full", args.hils_full))}
    vf.check_records(one_heap, full, hils["hils_one_heap"], hils["hils_full"])  # refused before the runs
    given = {}
    for key, path in (("hils_one_heap", args.hils_one_heap), ("hils_full", args.hils_full)):
        if path:
            prov, why = provenance.read(path)
            given[key] = prov if prov is not None else why
    with ExitStack() as stack:  # a HIL run's bus, held for both conditions
        simulate, by, ecu_record, model_record = _hils_side_runs(args, ps, any(hils.values()), stack)
        progress = Progress()
        stage = f"running the HILS side of both test conditions: {by}"

        def show(condition):
            return lambda f: progress.update(stage, condition, progress.share(condition, condition, f))

        try:
            progress.update("comparing the HILS with the vehicle" if any(hils.values()) else stage)
            if hil_runs(simulate) is not None:  # HIL runs: made here, then judged as given ones
                hils = {"hils_one_heap": vf.run_one_heap(ps, one_heap, simulate, by, show("one heap")),
                        "hils_full": vf.run_full(ps, full, args.reference_speed, simulate, by, args.full_gears,
                                                 show("entire JE05"))}
                given = dict(zip(hils, simulate.provenance))
            result = vf.verify(ps, one_heap, full, **hils, reference_speed=args.reference_speed, purpose=args.purpose,
                               omit_shifts=args.omit_shifts, nominal_v=args.nominal_voltage,
                               hils_provenance=given or None, max_lag_s=args.max_lag_s, simulate=simulate, by=by,
                               full_gears=args.full_gears, progress=show)
        finally:
            progress.clear()
    inputs = vehicle_inputs(args.vehicle, (args.one_heap, args.full, args.hils_one_heap, args.hils_full,
                                           args.ecu_fmu, args.ecu_binding, args.model_fmu, args.model_binding))
    runs = {k: v for k, v in given.items() if isinstance(v, dict)}
    ecu = (runs.get("hils_full") or {}).get("ecu", {}).get("kind", "reference") if given else "reference"
    prov = procedure_provenance(args, "verification", result, ps, inputs, result.criteria_met,
                                ecu if ecu in provenance.ECU_KINDS else "reference", upstream=runs,
                                ecu_record=ecu_record, model_record=model_record,
                                hil_runs=hil_runs(simulate))
    return finish_procedure(args, result, table_text(result), {},
                            lambda: build_report(result, inputs, vehicle_name(args.vehicle)), prov=prov)


def _hils_side_runs(args, ps, given: bool, stack):
    """``--ecu-fmu`` / ``--model-fmu`` / ``--ecu emulator|can``: the HILS side run here with FMUs or
    as HIL runs (``simulate.provenance`` then holds each run's), ``(simulate, what ran, ECU record,
    model record)``; hdhils's own model and reference ECU without them."""
    from hdhils.errors import HdhilsError
    from hdhils.sim import simulator

    wrap, ecu_record, model_record = procedure_runs(args, ps, stack)
    if wrap is None:
        return None, runs_by(args), None, None
    if given:
        raise HdhilsError("--ecu-fmu, --model-fmu, --ecu emulator|can: the HILS side run here; not with "
                          "--hils-one-heap / --hils-full")
    simulate = wrap(simulator(ps.model))
    if getattr(wrap, "provenance", None) is not None:
        simulate.provenance, simulate.records = wrap.provenance, wrap.records
    return simulate, runs_by(args), ecu_record, model_record


def add_commands(sub) -> None:
    p = sub.add_parser("verify", help="verify the HILS system against the actual vehicle: one heap and entire JE05 "
                                      "(Ch.5); exit 3 if a criterion fails")
    p.add_argument("vehicle", nargs="?", default="parallel",
                   help="'parallel', 'series' (embedded) or a parameter file: the same parameters as the vehicle "
                        "test's (§5-1)")
    p.add_argument("--one-heap", required=True, metavar="MEASURED_1",
                   help="the vehicle test of JE05's 1st to 121st second (§4-2 (1)): CSV, Parquet or MDF4, every "
                        "0.2 s or faster")
    p.add_argument("--full", required=True, metavar="MEASURED_2", help="the vehicle test of the entire JE05 (§4-2 (2))")
    p.add_argument("--hils-one-heap", metavar="RESULT_1", help="your HILS's run of the one heap (hdhils simulate's "
                                                               "channel names); default: hdhils runs its model")
    p.add_argument("--hils-full", metavar="RESULT_2", help="your HILS's run of the entire JE05")
    p.add_argument("--reference-speed", choices=["measured", "je05"], default="je05",
                   help="the speed the driver model follows on the entire JE05 (§5-2 (2); default: je05, since a "
                        "measured speed carries the vehicle's own transients: docs/verification.md)")
    p.add_argument("--full-gears", choices=["record", "ecu"], default="record",
                   help="the entire JE05's gears (parallel): the record's, imposed as §5-1 asks (default; an MT's "
                        "or AT's must be), or 'ecu': an AMT's ECU shifts on its own and §5-1 judges its gears")
    p.add_argument("--purpose", choices=["fuel", "emission"], default="fuel",
                   help="the test the HILS serves: the engine torque r² is judged for 'emission' only (§6-2-4)")
    p.add_argument("--omit-shifts", action="store_true",
                   help="leave out the gear changes and 1 s before and after (§6-1, §6-2-1)")
    p.add_argument("--max-lag-s", type=number(0.0, 10.0), default=0.0, metavar="S",
                   help="search the record's lag against the HILS within +-S s (default 0: none, Ch.5 is silent; "
                        "the r² at lag 0 are shown beside)")
    p.add_argument("--channels", metavar="NAME=COLUMN,...", help="the records' names for time_s, speed_kmh, ...")
    p.add_argument("--nominal-voltage", type=POSITIVE, help="V_nominal [V] for dE (§6-2-3; default as in Ch.3)")
    p.add_argument(*PROCEDURE_ECU_OPTION[0], **PROCEDURE_ECU_OPTION[1])
    add_ecu_fmu_options(p)
    add_hil_run_options(p)
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and a manifest")
    p.set_defaults(func=cmd_verify)
