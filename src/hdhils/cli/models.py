"""The models' commands: ``simulate`` (a model over a trace with the reference ECU and the driver,
Ch.1 §5-§7), ``check`` (the operation check, Ch.1 §8), ``signals`` (Tables 2 and 3) and
``convert`` (a run's record between CSV, Parquet and MDF4)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from hdhils.cli.common import (CONSTANTS_OPTION, ECU_OPTION, PERCENT, POSITIVE, add_ecu_fmu_options, add_json_option,
                               check_ecu, fitted_constants, implausible, input_files, json_file, log_rate, number,
                               show_json, warn)
from hdhils.cli.procedure import ecu_fmu_side, model_fmu_side
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs, write_files_atomically


def cmd_simulate(args) -> int:
    from hdhils.cycles import load_cycle
    from hdhils.params import load
    from hdhils.csvio import check_columns_output
    from hdhils.progress import Progress
    from hdhils.sim import simulator
    from hdhils.sim.signals import channel_units

    out = Path(args.output)
    check_columns_output(out)
    check_outputs([out])
    simulate = simulator(args.model)
    ps = load(args.vehicle or args.model, args.model)
    check_ecu(ps, args.ecu)
    category = None
    if args.category:  # the vehicle as Ch.3 runs it: a fuel-economy mode's run, to the bit at its SOC
        from hdhils.procedures.categories import category_spec
        from hdhils.procedures.fuel_economy import apply_category, default_transmission

        spec = category_spec(args.category)
        ps, _ = apply_category(ps, spec, default_transmission(ps.model))
        category = f"as Ch.3 §3-2 runs it: category {spec.category}, test mass {spec.test_mass_kg:g} kg and its " \
                   "road load"
    options = {"fluid_coupling": True} if args.fluid_coupling else {}
    if args.fluid_coupling and args.model != "parallel":
        raise HdhilsError("--fluid-coupling: the series model has no clutch or coupling between engine and wheels")
    if args.motor_clutch_nm is not None:
        if args.model != "parallel":
            raise HdhilsError("--motor-clutch-nm: the series model has no motor clutch")
        options["motor_clutch_nm"] = args.motor_clutch_nm
    options.update(soc_pct=args.soc, log_rate_hz=args.log_rate, ress=args.ress, capacitor_soc=args.capacitor_soc,
                   ecu_constants=fitted_constants(args, ps))
    driver = _driver_options(args)
    if driver:
        options["driver_options"] = driver
    from hdhils import provenance
    from hdhils.fmi.plant import PlantFmuFailed

    plant = model_fmu_side(args, ps)  # before the work: a bad FMU or binding is refused at once
    fmu = ecu_fmu_side(args, ps)
    ecu = provenance.ecu("driver-file" if args.driver_file else "reference")
    failed = None
    if plant is not None:
        simulate = plant.simulate
        ecu = plant.ecu
    try:
        if fmu is not None:
            options.update(external_ecu=fmu.side, frame_s=fmu.side.frame_s)
            ecu = fmu.ecu
        if args.driver_file:
            from hdhils.control.pedals import load_driver_commands
            from hdhils.sim import drive

            commands = load_driver_commands(args.driver_file, args.model,
                                            ps["shift_p"] if args.model == "parallel" else None)
            name, source = Path(args.driver_file).stem, commands.source
            run = drive(args.model, ps, commands, simulate if plant is not None else None, **options)
        else:
            cycle = load_cycle(args.cycle)
            name, source = cycle.name, cycle.source
            progress = Progress()
            stage = f"simulating {cycle.name} ({cycle.duration_s:g} s) with the " + (
                f"model FMU {Path(args.model_fmu).name}" if plant is not None else f"{args.model} model") + (
                f" and the ECU FMU {Path(args.ecu_fmu).name}" if fmu is not None else "")
            try:
                run = simulate(ps, cycle.time_s, cycle.speed_kmh, **options,
                               progress=lambda f: progress.update(stage, "", f"{cycle.name}: {f * 100:3.0f} %"))
            except PlantFmuFailed as e:  # the log kept to the failure, marked invalid
                if not e.run.time_s.size:
                    raise
                run, failed = e.run, str(e)
            finally:
                progress.clear()
    finally:
        if fmu is not None:
            fmu.side.close()
    reasons = ([] if fmu is None else fmu.reasons()) + ([failed] if failed else [])
    prov = provenance.record("run", command=args.command_line,
                             model=plant.model if plant else provenance.model_identity(args.model),
                             ecu=ecu, ps=ps, valid=not reasons, reasons=reasons,
                             inputs=input_files(args.vehicle, args.cycle, args.driver_file, args.fitted_constants,
                                                args.ecu_fmu, args.ecu_binding, args.model_fmu, args.model_binding),
                             trace=source)
    write_files_atomically(provenance.columns_files(out, run.time_s, run.channels, prov, channel_units(args.model)))
    distance = f"{run.channels['Distance'][-1]:.3f} km" if "Distance" in run.channels else "no Distance output"
    limited = f" ({run.storage_limited_s:.1f} s at its limit)" if run.storage_limited_s > 0.0 else ""
    fuel = f"fuel {run.fuel_l:.4f} L (the engine model's flow; the procedure's figure: hdhils fuel-calc)" \
        if math.isfinite(run.fuel_l) else "fuel: the model FMU gives no Fuel_Consumption (hdhils fuel-calc)"
    print(f"{name}: {run.time_s[-1] - run.time_s[0]:.1f} s, {distance}, {fuel}, "
          f"{'RESS' if plant else args.ress} {run.delta_ah:+.4f} Ah{limited}; wrote {out} ({len(run.time_s)} rows at "
          f"{args.log_rate:g} Hz)")
    if category:
        print(f"the vehicle {category}")
    if fmu is not None:
        fmu.report()
    if failed:
        print(f"error: {failed}; the run to that point written, marked invalid", file=sys.stderr)
        return 1
    warn(implausible(ps))  # after the work: an error that stops it stays the first line of stderr
    return 0 if not reasons else 3


def _driver_options(args) -> dict:
    """The driver model's tuning from ``--driver-response-s`` / ``--driver-preview-s`` (their ranges
    checked when the command line is read)."""
    driver = {}
    if args.driver_response_s is not None:
        driver["response_s"] = args.driver_response_s
    if args.driver_preview_s is not None:
        driver["preview_s"] = args.driver_preview_s
    if driver and args.driver_file:
        raise HdhilsError("--driver-response-s, --driver-preview-s: the driver file replaces the driver model")
    return driver


def cmd_check(args) -> int:
    from hdhils.procedures import operation_check as oc
    from hdhils.progress import Progress

    from hdhils import provenance
    from hdhils.params import reference

    check_outputs([args.csv, args.json])
    if args.mode != "sils" or args.results is not None:
        for option, value in (("--ecu-fmu", args.ecu_fmu), ("--ecu-binding", args.ecu_binding),
                              ("--frame-ms", args.frame_ms), ("--model-fmu", args.model_fmu),
                              ("--model-binding", args.model_binding)):
            if value is not None:
                raise HdhilsError(f"{option}: goes with --mode sils (the check of a model run by that ECU)")
    inputs = ()
    made = dict(model=provenance.model_identity(args.model), ecu=provenance.ecu("reference"), ps=reference(args.model))
    if args.results is not None:
        time_s, channels = oc.read_results(args.results, args.model)
        made = _results_provenance(args.results)
    elif args.mode == "replay":
        from hdhils.control.ecu_constants import PLANT_OPTIONS
        from hdhils.procedures import replay

        constants = fitted_constants(args, reference(args.model)) or {}
        ecu_only = [name for name in constants if name not in PLANT_OPTIONS[args.model]]
        if ecu_only:
            options = ", ".join(PLANT_OPTIONS[args.model]) or "none for this model"
            raise HdhilsError(f"{args.fitted_constants}: {ecu_only[0]}: a reference ECU constant, and the replay runs "
                              f"no ECU; only the plant's options apply there ({options})")
        with Progress().stage(f"running the {args.model} model on Attached Sheet "
                              f"{3 if args.model == 'parallel' else 4}'s recorded torques (replay)"):
            time_s, channels = (replay.run_parallel_replay() if args.model == "parallel" else
                                replay.run_series_replay(constants=constants))
        inputs = replay.INPUT_ITEMS[args.model]
        made["ecu"] = provenance.ecu("replay")
    else:
        from hdhils.procedures import sils

        constants = fitted_constants(args, reference(args.model))
        plant = model_fmu_side(args, reference(args.model))
        fmu = ecu_fmu_side(args, reference(args.model))
        options = {}
        if plant is not None:
            options["simulate"] = plant.simulate
            made.update(model=plant.model, ecu=plant.ecu)
        if fmu is not None:
            if args.shifts is not None:
                raise HdhilsError("--shifts: the reference ECU model's configuration; --ecu-fmu replaces that ECU")
            options.update(external_ecu=fmu.side, frame_s=fmu.side.frame_s)
            made["ecu"] = fmu.ecu
        ecu = "the ECU FMU" if fmu is not None else "its reference ECU"
        model = f"model FMU {Path(args.model_fmu).name}" if plant is not None else "model"
        progress = Progress()
        stage = f"running the {args.model} {model} with {ecu} and the driver (SILS)"
        options["progress"] = lambda f: progress.update(stage, "run", progress.share("the sheet's run", "run", f))
        try:
            with progress.stage(stage):
                time_s, channels = (sils.run_parallel_sils(matched_shifts=args.shifts == "matched",
                                                           ecu_constants=constants, **options)
                                    if args.model == "parallel" else
                                    sils.run_series_sils(ecu_constants=constants, **options))
        finally:
            if fmu is not None:
                fmu.side.close()
        if fmu is not None and fmu.reasons():
            fmu.report()
            raise HdhilsError(f"--ecu-fmu {args.ecu_fmu}: the FMU's commands were released ({fmu.reasons()[0]}); "
                              "the check is not made on a run with fail release")
    check = oc.check_results(args.model, time_s, channels, include_initial_row=args.include_initial_row,
                             inputs=inputs, source=args.results or "the run")
    explained = None
    if args.explain:
        from hdhils.procedures import check_explain

        explained = check_explain.explain(check, "results" if args.results is not None else args.mode)
    files = {}
    if args.csv:
        files[Path(args.csv)] = oc.results_csv(check)
    if args.json:
        ps = made.pop("ps", None)
        prov = provenance.record("operation-check", command=args.command_line, ps=ps,
                                 inputs=input_files(args.results, args.fitted_constants, args.ecu_fmu,
                                                    args.ecu_binding), valid=check.passed,
                                 reasons=[] if check.passed else ["a Table 1 item not met"], **made)
        doc = check.to_json() | ({"explain": check_explain.explain_json(explained)} if explained else {})
        files[Path(args.json)] = json.dumps(provenance.with_json(doc, prov), indent=1) + "\n"
    write_files_atomically(files)
    print(oc.table_text(check), end="")
    if explained:
        print(check_explain.explain_text(explained), end="")
    return 0 if check.passed else 3


def _results_provenance(path) -> dict:
    """What made a results file, from its provenance (an unknown model and ECU without one), for
    the check's own record."""
    from hdhils import provenance

    prov, why = provenance.read(path)
    if prov is None:
        return {"model": None, "ecu": None, "upstream": {"results": None}, "results_provenance": why}
    return {"model": prov.get("model"), "ecu": prov.get("ecu"), "upstream": {"results": prov},
            "parameters_sha256": prov.get("parameters_sha256"), "parameters_source": prov.get("parameters_source")}


def cmd_signals(args) -> int:
    from hdhils.sim.signals import signals

    check_outputs([json_file(args)])
    table = signals(args.model)
    if show_json(args, [s.to_dict() for s in table]):
        return 0
    n_in = sum(s.direction == "input" for s in table)
    print(f"{args.model} HEV model interface (Ch.1 §9, Table {2 if args.model == 'parallel' else 3}): "
          f"{n_in} inputs, {len(table) - n_in} outputs")
    for s in table:
        print(f"  {s.block:<17} {s.direction:<6} {s.number:>2}  {s.name:<22} {s.unit or '-':<7} {s.designation}"
              + (f" ({s.remarks})" if s.remarks else ""))
    return 0


def cmd_convert(args) -> int:
    """A logged or measured record from one format to another (CSV, Parquet, MDF4): the time and
    every numeric column on it; an MDF file's channels on other rasters are named and left out; a
    HIL log's fail-release events and CAN frames go beside the output as CSV (OUT.events.csv,
    OUT.frames.csv)."""
    from hdhils.csvio import check_columns_output, columns_file
    from hdhils.records import read_record

    out = Path(args.output)
    check_columns_output(out)
    beside = {kind: out.with_name(f"{out.stem}.{kind}.csv") for kind in ("events", "frames")}
    hil_log = Path(args.input).suffix.lower() in (".mf4", ".mdf")
    check_outputs([out, *(beside.values() if hil_log else ())])  # the input is never an output (fileio.note_given)
    from hdhils import provenance

    record = read_record(args.input, time_names=(args.time_column,))
    prov, why = provenance.read(args.input)
    if prov is None:
        files = {out: columns_file(out, record.time_s, record.columns, {"hdhils_converted_from": args.input})}
    else:  # the same artefact in another format: what made it stays, the conversion is added
        prov = {**prov, "converted_by": args.command_line,
                "converted_from": {"file": str(args.input), "sha256": provenance.file_sha256(args.input)}}
        files = provenance.columns_files(out, record.time_s, record.columns, prov)
    tables = None
    if hil_log:
        from hdhils.hil.log import frame_dtype, log_beside_tables

        tables = log_beside_tables(args.input)
    for kind, (text, _) in (tables or {}).items():
        files[beside[kind]] = text
    write_files_atomically(files)
    written = set(frame_dtype().names) if tables else set()  # the frames' fields: in OUT.frames.csv
    elsewhere = [n for n in record.elsewhere if n not in written]
    left = f"; left out, on other time rasters: {', '.join(elsewhere)}" if elsewhere else ""
    print(f"wrote {out}: {record.time_s.size} rows, {len(record.columns)} columns{left}")
    for kind, (_, rows) in (tables or {}).items():
        print(f"wrote {beside[kind]}: the log's {'fail-release events' if kind == 'events' else 'CAN frames'} "
              f"({rows})")
    if prov is None:
        print(f"note: the output carries no provenance: {why}", file=sys.stderr)
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("check", help="operation check against Attached Sheet 3 / 4 (Ch.1 §8, Table 1); "
                                     "exit 3 if an item fails")
    p.add_argument("model", choices=["parallel", "series"])
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--mode", choices=["sils", "replay"],
                        help="sils: the hdhils model with its reference ECU and driver; replay: the plant driven by "
                             "the torques (and gears) recorded in the sheet")
    source.add_argument("--results", help="CSV of a model's results: 'TIME sec' (or time_s) and the sheet's "
                                          "column names, e.g. from the official Simulink model")
    p.add_argument("--csv", help="write the checked channels at the sheet's 0.1 s times")
    p.add_argument("--json", help="write slope, intercept, r2 and verdicts per item")
    p.add_argument("--explain", action="store_true",
                   help="per item: its figures, the largest residual's time and the run's phase there, and what is "
                        "known to remain of hdhils's model (also in --json)")
    p.add_argument("--include-initial-row", action="store_true",
                   help="keep the sheet's all-zero t = 0 row in the comparison")
    p.add_argument("--shifts", choices=["sheet", "matched"],
                   help="parallel --mode sils: the reference ECU through the shifts as Attached Sheet 3 shows it "
                        "(sheet, the default: the clutch closed, the engine at its setting, no active damping) or as "
                        "in the procedures' runs (matched: the configuration behind the fuel-economy figures)")
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    add_ecu_fmu_options(p)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("simulate", help="run a model over a speed trace with the reference ECU and the driver "
                                        "model (Ch.1 §5-§7)")
    p.add_argument("model", choices=["parallel", "series"])
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--cycle", help="je05, whvc, hd-udds, urban, or a CSV with time_s, speed_kmh")
    source.add_argument("--driver-file", help="dot-sequential driver commands in place of the driver model (Ch.1 §5): "
                                              "a CSV with time_s, accelerator_pct, brake_pct and, for the parallel "
                                              "model, optionally shift_p, clutch_pct, motor_clutch_pct; grade_pct")
    p.add_argument("--vehicle", help="parameter set (default: the embedded reference set)")
    p.add_argument(*ECU_OPTION[0], **ECU_OPTION[1])
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    p.add_argument("--soc", type=PERCENT, help="initial SOC [%%] (default: initial_batt_capacity, or "
                                             "initial_capa_capacity with --ress capacitor); a fuel-economy mode's "
                                             "SOC0 with --category gives that mode's run")
    p.add_argument("--category", metavar="T5", help="run the vehicle as the fuel-economy procedure does: the "
                                                    "category's test mass, road load and driveline (Ch.3 §3-2, "
                                                    "Ch.1 §10); its figure then from hdhils fuel-calc")
    p.add_argument("--ress", choices=["battery", "capacitor"], default="battery",
                   help="electric storage device, the switch RESS_change of Table 4 (default: battery)")
    p.add_argument("--capacitor-soc", choices=["voltage", "energy"], default="voltage",
                   help="the capacitor's SOC: open voltage / cap_max_vol (default), or its square (stored energy)")
    p.add_argument("--fluid-coupling", action="store_true",
                   help="parallel model: drive through the set's fluid coupling / torque converter (switch F_coup_ON; "
                        "the ECU's clutch command works the lock-up clutch)")
    p.add_argument("--motor-clutch-nm", type=POSITIVE, metavar="NM",
                   help="parallel model: a motor clutch between the motor's speed-up gear and the input shaft "
                        "(Clutch_position 1) of this capacity at the input shaft (the design value; the sets have "
                        "none); engaged, or worked by the driver file's motor_clutch_pct")
    p.add_argument("--driver-response-s", type=POSITIVE, metavar="S",
                   help="the driver model's speed response (default 0.5 s; hdhils.control.driver.driver_params)")
    p.add_argument("--driver-preview-s", type=number(0.0, 5.0), metavar="S",
                   help="how far the driver model looks ahead on the reference speed (default 0.2 s)")
    p.add_argument("--log-rate", type=log_rate, default=10.0, help="logging rate [Hz]: its interval a whole number of "
                                                                   "0.5 ms steps (default 10)")
    add_ecu_fmu_options(p)
    p.add_argument("-o", "--output", required=True, help="file of the logged channels: .csv, .mf4 (ASAM MDF4), or "
                                                         ".parquet (needs pip install 'hdhils[parquet]')")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("convert", help="a run or measured record from CSV, Parquet or MDF4 into another of them")
    p.add_argument("input", help="the record: .csv, .parquet or .mf4")
    p.add_argument("-o", "--output", required=True, help="the file to write: .csv, .parquet or .mf4")
    p.add_argument("--time-column", default="time_s", help="the input's time column (CSV, Parquet; default time_s)")
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("signals", help="the models' input and output signals (Ch.1 §9, Tables 2 and 3)")
    p.add_argument("model", choices=["parallel", "series"])
    add_json_option(p, "name, key, direction, unit, designation of each signal")
    p.set_defaults(func=cmd_signals)
