"""The exhaust-emission commands (Ch.4): ``emission-cycle`` (§8) and
``emission-validate`` (§9-3, §11). Exit 0 when every criterion holds, 3 when one fails, 1 on a
user error (nothing written)."""
from __future__ import annotations

from pathlib import Path

from hdhils.cli.common import (CONSTANTS_OPTION, COUNT, OPERATION_CHECK_OPTION, POSITIVE, PROCEDURE_ECU_OPTION,
                               add_ecu_fmu_options, add_hil_run_options, channel_map, check_ecu, fitted_constants,
                               implausible, number)
from hdhils.cli.procedure import (finish_procedure, hil_runs, procedure_provenance, procedure_runs, released_warnings,
                                  runs_by, vehicle_inputs, vehicle_name)
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs


CYCLE_JSON_KEYS = ("initial_soc_pct", "delta_ah", "dE_over_W", "speed_violations", "w_eng_ref_kwh", "w_sys_ref_kwh",
                   "max_torque_nm", "max_power_kw", "n", "duration_s", "valid", "pass")


def cmd_emission_cycle(args) -> int:
    from hdhils import provenance
    from hdhils.csvio import check_columns_output
    from hdhils.params import load
    from hdhils.procedures.emission_cycle import emission_cycle
    from hdhils.procedures.fuel_economy import default_transmission
    from hdhils.progress import Progress
    from hdhils.report.emission_cycle import cycle_report, cycle_text

    out = Path(args.output)
    check_columns_output(out)
    check_outputs([out, args.json], reports=[args.report])
    ps = load(args.vehicle)
    check_ecu(ps, args.ecu)
    from contextlib import ExitStack

    with ExitStack() as stack:  # a HIL run's bus, held for the whole procedure
        ecu, ecu_record, model_record = procedure_runs(args, ps, stack)
        progress = Progress()
        try:
            result = emission_cycle(ps, args.transmission or default_transmission(ps.model), ecu=ecu,
                                    shift_schedule=args.shift_schedule, hold_shifts=args.hold_shifts,
                                    nominal_v=args.nominal_voltage, operation_check_file=args.operation_check,
                                    jobs=1 if hil_runs(ecu) is not None else args.jobs,  # a HILS runs one at a time
                                    verification_file=args.verification, ecu_constants=fitted_constants(args, ps),
                                    model=model_record, runs_by=runs_by(args),
                                    run_provenance=getattr(ecu, "provenance", None),
                                    progress=lambda run, f: progress.update(
                                        f"JE05: SOC search run {run + 1}", "",
                                        progress.share(f"JE05 run {run + 1}", str(run), f)))
        finally:
            progress.clear()
    result.warnings += released_warnings(result, hil_runs(ecu))
    c = result.cycle
    inputs = vehicle_inputs(args.vehicle, (args.shift_schedule, args.operation_check, args.verification,
                                           args.fitted_constants, args.ecu_fmu, args.ecu_binding, args.model_fmu,
                                           args.model_binding))
    prov = procedure_provenance(args, "emission-cycle", result, ps, inputs, result.valid, ecu_record=ecu_record,
                                model_record=model_record, hil_runs=hil_runs(ecu))
    files = provenance.columns_files(out, c.time_s, c.columns, prov)
    return finish_procedure(args, result, cycle_text(result, out), files,
                            lambda: cycle_report(result, inputs, vehicle_name(args.vehicle)), prov=prov)


def _maxima(args) -> tuple[float, float]:
    """Table 3's maximum shaft torque and output: the vehicle's full-load curve, or given."""
    from hdhils.procedures.emission_validation import full_load_maxima

    given = (args.max_torque_nm, args.max_power_kw)
    if args.vehicle is not None:
        if any(g is not None for g in given):
            raise HdhilsError("--vehicle or --max-torque-nm with --max-power-kw: give one of them")
        from hdhils.params import load

        return full_load_maxima(load(args.vehicle))
    if any(g is None for g in given):
        raise HdhilsError("Table 3 needs the engine's maximum torque and power: give --vehicle FILE (its full-load "
                          "curve) or both --max-torque-nm and --max-power-kw")
    return given


def cmd_emission_validate(args) -> int:
    from hdhils import provenance
    from hdhils.procedures import emission_validation as ev
    from hdhils.procedures import prerequisites
    from hdhils.procedures.measurement_cycle import read_cycle
    from hdhils.records import read_record
    from hdhils.report.emission_validation import validation_report, validation_text

    check_outputs([args.json], reports=[args.report])
    names = channel_map(args.channels, ev.MEASURED_NAMES)
    max_nm, max_kw = _maxima(args)
    cycle = read_cycle(args.cycle)
    bench = ev.bench_record(read_record(args.measured, time_names=(names.get("time_s", "time_s"),)), names)
    emissions = ev.read_emissions(args.emissions) if args.emissions else None
    v = ev.validate(cycle.time_s, cycle.columns, bench, max_torque_nm=max_nm, max_power_kw=max_kw,
                    time_shift_s=args.time_shift, table2=args.table2_exclusions == "on", emissions_g=emissions,
                    engine_stopped=args.engine_stopped)
    v.prerequisites = [prerequisites.cycle_prerequisite(args.cycle)]
    inputs = [Path(p) for p in (args.cycle, args.measured, args.emissions) if p]
    warnings = []
    if args.vehicle:
        from hdhils.params import load

        inputs += vehicle_inputs(args.vehicle, ())
        warnings = implausible(load(args.vehicle))
    cycle_prov, _ = provenance.read(args.cycle)
    prov = provenance.record("emission-validation", command=args.command_line,
                             model=(cycle_prov or {}).get("model"), ecu=(cycle_prov or {}).get("ecu"),
                             inputs=inputs, valid=v.passed, criteria_met=v.criteria_met,
                             reasons=prerequisites.not_met_reasons(v.criteria_met, v.prerequisites,
                                                                   "a criterion of Ch.4 §9-3 not met"),
                             upstream={"cycle": cycle_prov})
    return finish_procedure(args, v, validation_text(v, args.cycle, args.measured), {},
                            lambda: validation_report(v, inputs), warnings=warnings, prov=prov)


def _time_shift(text: str):
    """``--time-shift``: "auto" (None: searched) or a finite number of seconds, checked when the
    command line is read."""
    import argparse

    if text == "auto":
        return None
    try:
        return number()(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or a number of seconds, found {text!r}") from None


def add_commands(sub) -> None:
    p = sub.add_parser("emission-cycle", help="the exhaust-gas measurement cycle from a JE05 run (Ch.4 §8); exit 3 "
                                              "if a criterion fails")
    p.add_argument("vehicle", nargs="?", default="parallel",
                   help="'parallel', 'series' (embedded) or a parameter file; its own mass and road load are used "
                        "(default: parallel)")
    p.add_argument(*PROCEDURE_ECU_OPTION[0], **PROCEDURE_ECU_OPTION[1])
    add_hil_run_options(p)
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    p.add_argument("--transmission", choices=["MT", "AT", "AMT"],
                   help="parallel vehicles: gear positions by the ECU (AMT, default) or, for MT/AT, --shift-schedule "
                        "or hdhils's full-load strategy (Ch.1 §11)")
    p.add_argument("--shift-schedule", help="CSV of gear positions vs time (time_s, gear) for JE05")
    p.add_argument("--hold-shifts", action="store_true",
                   help="replace the gear-change periods by the data immediately before (Ch.4 §8-1-3)")
    p.add_argument("--nominal-voltage", type=POSITIVE,
                   help="V_nominal [V] for dE (default: the discharge map's open voltage at 50 %% SOC)")
    p.add_argument(*OPERATION_CHECK_OPTION[0], **OPERATION_CHECK_OPTION[1])
    p.add_argument("--verification", metavar="VERIFY.json",
                   help="the JSON of 'hdhils verify --purpose emission' for this vehicle's HILS (Ch.4 §8-1-2)")
    p.add_argument("--jobs", type=COUNT, default=2,
                   help="processes: with 2 or more the operation check runs beside the JE05 runs (default 2)")
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and a manifest")
    p.add_argument("-o", "--output", required=True, help="the cycle file: .csv (or .mf4, .parquet)")
    add_ecu_fmu_options(p)
    p.set_defaults(func=cmd_emission_cycle)

    p = sub.add_parser("emission-validate", help="validate an engine-bench run against the measurement cycle "
                                                 "(Ch.4 §9-3) and give W_sys and g/kWh (§11); exit 3 if a criterion "
                                                 "fails")
    p.add_argument("cycle", help="the cycle file 'hdhils emission-cycle' wrote")
    p.add_argument("measured", help="the bench record: .csv, .parquet or .mf4 (ASAM MDF4) with time_s, "
                                    "engine_speed_rpm, engine_torque_nm at a constant rate")
    p.add_argument("--vehicle", help="parameter set whose full-load curve gives Table 3's maximum torque and power")
    p.add_argument("--max-torque-nm", type=POSITIVE, help="the engine's maximum shaft torque (without --vehicle)")
    p.add_argument("--max-power-kw", type=POSITIVE, help="the engine's maximum shaft output (without --vehicle)")
    p.add_argument("--time-shift", type=_time_shift, default="auto",
                   help="'auto' (default: the shift within +-5 s on the record's samples that fits speed and torque "
                        "best over the seconds the shifted record covers) or seconds, positive when the record lags "
                        "the cycle (§9-3-1)")
    p.add_argument("--engine-stopped", choices=["count", "exclude"], default="count",
                   help="the seconds with the engine stopped on both sides (a series HEV's cycle is mostly such): "
                        "count them, as §9-3-3 (1) regresses every second (default), or leave them out")
    p.add_argument("--table2-exclusions", choices=["on", "off"], default="on",
                   help="leave out the points of Table 2's conditions (default on, §9-3-3 (3))")
    p.add_argument("--channels", metavar="NAME=COLUMN,...",
                   help="the record's names for time_s, engine_speed_rpm, engine_torque_nm")
    p.add_argument("--emissions", metavar="MASSES.csv",
                   help="CSV with component (CO, THC, NMHC, CH4, NOx, CO2, PM) and mass_g: their g/kWh over W_sys")
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and a manifest")
    p.set_defaults(func=cmd_emission_validate)
