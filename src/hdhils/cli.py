"""The ``hdhils`` command line: each command is one library call.

User mistakes (bad files, bad options) print ``hdhils: error: ...`` lines and exit 1, with no
traceback and no partial output file.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from pathlib import Path

import numpy as np

from hdhils import __version__
from hdhils.errors import HdhilsError, ValidationError
from hdhils.fileio import check_outputs, note_given, write_files_atomically


def _summary(ps, name: str) -> str:
    value = ps[name]
    if not isinstance(value, np.ndarray):
        return f"{value:g}" if isinstance(value, float) else str(value)
    if value.ndim == 1 and value.size <= 6:
        return "[" + " ".join(f"{v:g}" for v in value) + "]"
    size = f"{value.size} points" if value.ndim == 1 else "x".join(map(str, value.shape))
    return f"{size}, {value.min():g} .. {value.max():g}"


def cmd_params_show(args) -> int:
    from hdhils.params import load

    ps = load(args.set, args.model)
    if args.json:
        doc = {"model": ps.model, "source": ps.source, "sha256": ps.sha256(),
               "parameters": ps.to_jsonable(),
               "units": {n: ps.spec(n).unit for n in ps},
               "groups": ps.groups()}
        print(json.dumps(doc, indent=1))
        return 0
    print(f"{ps.model} HEV model parameter set")
    print(f"source: {ps.source}")
    print(f"sha256: {ps.sha256()}")
    width = max(len(n) for n in ps)
    for group, names in ps.groups().items():
        print(f"\n[{group}]")
        for name in names:
            spec = ps.spec(name)
            axes = f" (over {' x '.join(spec.axes)})" if spec.axes else ""
            print(f"  {name:<{width}}  {_summary(ps, name):<28} {spec.unit:<14} {spec.meaning}{axes}")
    return 0


def cmd_params_validate(args) -> int:
    from hdhils.params import load

    ps = load(args.file, args.model)
    print(f"{args.file}: valid {ps.model} parameter set ({len(list(ps))} parameters, sha256 {ps.sha256()[:16]})")
    _warn(_implausible(ps))
    return 0


def _implausible(ps) -> list[str]:
    """The set's physically impossible maps (hdhils.params.plausibility)."""
    from hdhils.params.plausibility import conversion_warnings

    return conversion_warnings(ps)


def _warn(lines) -> None:
    for line in lines:
        print(f"hdhils: warning: {line}", file=sys.stderr)


def cmd_params_import_m(args) -> int:
    from hdhils.params import dumps_toml, import_m

    check_outputs([args.output])
    ps, notes = import_m(args.file, args.model)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    write_files_atomically({Path(args.output): dumps_toml(ps)})
    print(f"wrote {args.output} ({ps.model}, {len(list(ps))} parameters)")
    return 0


def cmd_params_export_m(args) -> int:
    from hdhils.params import export_m, load

    check_outputs(folders=[args.output])
    ps = load(args.set, args.model)
    for path in export_m(ps, args.output):
        print(f"wrote {path}")
    return 0


def cmd_params_diff(args) -> int:
    from hdhils.params import load

    a, b = load(args.a, args.model), load(args.b, args.model)
    lines = a.diff(b)
    for line in lines:
        print(line)
    if not lines:
        print("identical")
    return 0 if not lines else 3


def cmd_hermite(args) -> int:
    from hdhils.hermite import RECOMMENDED_GRID, hermite_table, parse_grid, read_points, table_csv

    check_outputs([args.output])
    x, y, z, rows = read_points(args.points, args.x, args.y, args.z)
    x_grid, y_grid = parse_grid(args.x_grid, "--x-grid"), parse_grid(args.y_grid, "--y-grid")
    table = hermite_table(x, y, z, x_grid, y_grid, extrapolate=args.extrapolate,
                          labels=(args.x, args.y), rows=rows)
    write_files_atomically({Path(args.output): table_csv(table, args.x, args.y)})
    print(f"wrote {args.output}: {args.z} on {x_grid.size} {args.x} x {y_grid.size} {args.y} "
          f"from {x.size} points on {np.unique(y).size} lines")
    if x_grid.size < RECOMMENDED_GRID[0] or y_grid.size < RECOMMENDED_GRID[1]:
        print("note: Ch.2 §3-5-2 (4) asks for engine torque tables of 10 or more speeds and 10 or more "
              "command values", file=sys.stderr)
    return 0


def cmd_convert(args) -> int:
    """A logged or measured record from one format to another (CSV, Parquet, MDF4): the time and
    every numeric column on it; an MDF file's channels on other rasters are named and left out."""
    from hdhils.csvio import check_columns_output, columns_file
    from hdhils.records import read_record

    out = Path(args.output)
    check_columns_output(out)
    check_outputs([out])  # the input is never the output (hdhils.fileio.note_given)
    from hdhils import provenance

    record = read_record(args.input, time_names=(args.time_column,))
    prov, why = provenance.read(args.input)
    if prov is None:
        files = {out: columns_file(out, record.time_s, record.columns, {"hdhils_converted_from": args.input})}
    else:  # the same artefact in another format: what made it stays, the conversion is added
        prov = {**prov, "converted_by": args.command_line,
                "converted_from": {"file": str(args.input), "sha256": provenance.file_sha256(args.input)}}
        files = provenance.columns_files(out, record.time_s, record.columns, prov)
    write_files_atomically(files)
    left = f"; left out, on other time rasters: {', '.join(record.elsewhere)}" if record.elsewhere else ""
    print(f"wrote {out}: {record.time_s.size} rows, {len(record.columns)} columns{left}")
    if prov is None:
        print(f"note: the output carries no provenance: {why}", file=sys.stderr)
    return 0


def cmd_signals(args) -> int:
    from hdhils.sim.signals import signals

    table = signals(args.model)
    if args.json:
        print(json.dumps([s.to_dict() for s in table], indent=1, ensure_ascii=False))
        return 0
    n_in = sum(s.direction == "input" for s in table)
    print(f"{args.model} HEV model interface (Ch.1 §9, Table {2 if args.model == 'parallel' else 3}): "
          f"{n_in} inputs, {len(table) - n_in} outputs")
    for s in table:
        print(f"  {s.block:<17} {s.direction:<6} {s.number:>2}  {s.name:<22} {s.unit or '-':<7} {s.designation}"
              + (f" ({s.remarks})" if s.remarks else ""))
    return 0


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
        from hdhils.procedures import replay

        with Progress().stage(f"running the {args.model} model on Attached Sheet "
                              f"{3 if args.model == 'parallel' else 4}'s recorded torques (replay)"):
            time_s, channels = (replay.run_parallel_replay if args.model == "parallel" else replay.run_series_replay)()
        inputs = replay.INPUT_ITEMS[args.model]
        made["ecu"] = provenance.ecu("replay")
    else:
        from hdhils.fmi.cli import ecu_fmu_side, model_fmu_side
        from hdhils.procedures import sils

        constants = _constants(args, reference(args.model))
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
        try:
            with Progress().stage(f"running the {args.model} {model} with {ecu} and the driver (SILS)"):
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
                             inputs=inputs)
    files = {}
    if args.csv:
        files[Path(args.csv)] = oc.results_csv(check)
    if args.json:
        ps = made.pop("ps", None)
        prov = provenance.record("operation-check", command=args.command_line, ps=ps,
                                 inputs=input_files(args.results, args.fitted_constants, args.ecu_fmu,
                                                    args.ecu_binding), valid=check.passed,
                                 reasons=[] if check.passed else ["a Table 1 item not met"], **made)
        files[Path(args.json)] = json.dumps(provenance.with_json(check.to_json(), prov), indent=1) + "\n"
    write_files_atomically(files)
    print(oc.table_text(check), end="")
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


def input_files(*names) -> list[Path]:
    """The files among ``names`` (None, and embedded names such as 'parallel' or 'je05', skipped)."""
    return [Path(n) for n in names if n is not None and Path(n).is_file()]


def cmd_category(args) -> int:
    from hdhils.procedures.categories import category_spec

    spec = category_spec(args.category, width_m=args.width_m, intercity_ratio_pct=args.intercity_ratio)
    doc = spec.to_json()
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"{spec.category}: {spec.vehicle_type}, {spec.gross_vehicle_weight} (Ch.3 Attached Sheet 1; Ch.1 §10-5)")
    for key, value in doc.items():
        unit, meaning = CATEGORY_UNITS.get(key, ("", ""))
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"  {key:<20} {shown:>12} {unit:<14} {meaning}".rstrip())
    return 0


CATEGORY_UNITS = {"kerb_mass_kg": ("kg", "kerb mass"), "max_load_kg": ("kg", "maximum load"),
                  "riding_capacity": ("persons", "riding capacity"), "height_m": ("m", "overall height H"),
                  "width_m": ("m", "overall width B"), "width_assumed": ("", "width not printed: a stand-in"),
                  "test_mass_kg": ("kg", "test mass W (Ch.1 §10-5)"),
                  "mu_r": ("kg/kg", "rolling resistance coefficient, 0.00513 + 17.6 / W"),
                  "mu_a_A": ("kg/(km/h)^2", "air resistance coefficient x area, 0.00299 B H - 0.000832"),
                  "intercity_ratio_pct": ("%", "intercity running ratio a (Ch.3 §3-5)")}


def cmd_fuel_calc(args) -> int:
    from hdhils.params import load
    from hdhils.procedures.fuel import fuel_from_operating_points
    from hdhils.procedures.reference_results import TIME
    from hdhils.records import read_record

    ps = load(args.vehicle)
    run = read_record(args.run, time_names=("time_s", TIME))
    names = lambda wanted, candidates: [wanted] if wanted else candidates  # noqa: E731
    speed = run.column("vehicle speed", names(args.vehicle_speed_col, ["Speed_Out", "Vehicle_Speed", "Speed Out",
                                                                       "Vehicle Speed", "speed_kmh"]),
                       "--vehicle-speed-col", required=False)
    result = fuel_from_operating_points(
        ps, run.time_s,
        run.column("engine speed", names(args.speed_col, ["Ne_rpm_Out", "Ne_out", "Ne out", "Eng_Ne", "Ne_rpm Out"]),
                   "--speed-col"),
        run.column("engine torque", names(args.torque_col, ["Eng_Tq", "EgDriveTq", "Eng Tq", "EgDrive Tq"]),
                   "--torque-col"),
        speed)
    known = speed is not None  # without a vehicle speed the distance, and so km/L, is unknown: no number
    doc = {"fuel_l": result.fuel_l, "distance_km": result.distance_km if known else None,
           "km_per_l": result.km_per_l if known else None, "duration_s": result.duration_s,
           "points": result.points, "points_outside_map": result.points_outside_map, "method": FUEL_CALC_METHOD}
    if args.json:
        print(json.dumps(doc, indent=1))
    else:
        print(f"fuel efficiency calculation (Ch.1 §2, Ch.3 §3-5) on {args.run} with the fuel map of {ps.source}")
        for key, value in doc.items():
            if value is None:
                value = "unknown: the run has no vehicle speed column (give --vehicle-speed-col)"
            if key != "method":
                print(f"  {key:<20} {value:.6g}" if isinstance(value, float) else f"  {key:<20} {value}")
        print(textwrap.fill(f"note: {FUEL_CALC_METHOD}", 100, subsequent_indent="  "))
    return 0


# what fuel-calc's figure is, beside simulate's (docs/fuel_economy.md, "Two fuel figures of one run")
FUEL_CALC_METHOD = ("the fuel efficiency calculation-assisting program (Ch.1 §2): the fuel map read at the "
                    "engine speed and torque logged every 0.1 s, the procedure's figure; hdhils simulate's "
                    "'fuel' integrates the engine model's fuel flow at every 0.5 ms step")


def _check_ecu(ps, ecu: str | None) -> None:
    """The set's ECU switch (Ch.1 §7: 0 the reference ECU model for SILS, 1 the actual ECU): the
    offline runs are made with the reference ECU model; a set that selects the actual ECU runs only
    when ``--ecu reference`` says so; the actual ECU is run against the model by ``hdhils hil``
    (Ch.1 §3-4)."""
    if ecu is None and int(ps["ECU"]) == 1:
        raise HdhilsError(f"{ps.source}: ECU = 1 selects the actual ECU (Ch.1 §7), which 'hdhils hil' runs against "
                          "the model over CAN (Ch.1 §3-4); run the reference ECU model for SILS with --ecu reference")


def channel_map(text: str | None, allowed) -> dict[str, str]:
    """``--channels engine_speed_rpm=Ne,time_s=t``: our name (one of ``allowed``) -> the record's."""
    mapping = {}
    for part in text.split(",") if text else ():
        ours, _, theirs = part.partition("=")
        ours, theirs = ours.strip(), theirs.strip()
        if ours not in allowed or not theirs:
            raise HdhilsError(f"--channels: expected NAME=COLUMN with NAME one of {', '.join(allowed)}, found "
                              f"{part.strip()!r}")
        mapping[ours] = theirs
    return mapping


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
    _check_ecu(ps, args.ecu)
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
                   ecu_constants=_constants(args, ps))
    driver = _driver_options(args)
    if driver:
        options["driver_options"] = driver
    from hdhils import provenance
    from hdhils.fmi.cli import ecu_fmu_side, model_fmu_side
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
    _warn(_implausible(ps))  # after the work: an error that stops it stays the first line of stderr
    return 0 if not reasons else 3


class SocSearchDisplay:
    """The fuel-economy display: every mode's SOC-search run, its share done and its time left; with
    the modes run one after another (:meth:`plan`, as HIL runs are) also the least time the modes
    not begun will take, one run each at this run's pace (a search's number of runs is not known
    beforehand: usually two to four)."""

    def __init__(self):
        from hdhils.progress import Progress

        self.progress = Progress()
        self.durations_s: dict[str, float] = {}
        self.begun: set[str] = set()

    def plan(self, durations_s: dict[str, float]) -> None:
        """The modes to be run one after another, in order, with their cycles' durations [s]."""
        self.durations_s = dict(durations_s)

    def __call__(self, mode: str, run: int, fraction: float) -> None:
        from hdhils.progress import duration_text

        if self.durations_s:  # one after another: the modes done leave the line
            for done in self.begun - {mode}:
                self.progress.status.pop(done, None)
        self.begun.add(mode)
        key = f"{mode}-{run}"
        text = self.progress.share(f"{mode} run {run + 1}", key, fraction)
        rest = [m for m in self.durations_s if m not in self.begun]
        whole = self.progress.whole_s(key, fraction)
        if rest and whole is not None and self.durations_s.get(mode):
            least = whole * sum(self.durations_s[m] for m in rest) / self.durations_s[mode]
            text += f"; then {', '.join(rest)}: {duration_text(least)} at least"
        self.progress.update(f"{mode} mode: SOC search run {run + 1}", mode, text)

    def clear(self) -> None:
        self.progress.clear()


def cmd_fuel_economy(args) -> int:
    from hdhils.params import load
    from hdhils.procedures.categories import category_spec
    from hdhils.procedures.fuel_economy import DEFAULT_CATEGORY, default_transmission, fuel_economy
    from hdhils.report.fuel_economy import build_report, table_text

    check_outputs([args.json], [args.report])
    ps = load(args.vehicle)
    _check_ecu(ps, args.ecu)
    transmission = args.transmission or default_transmission(ps.model)
    category = args.category or DEFAULT_CATEGORY.get(args.vehicle)
    if category is None:
        raise HdhilsError(f"{args.vehicle}: give the vehicle's fuel-economy category with --category (T1..T11, "
                          "TT1, TT2, BR1..BR5, B1..B7; Ch.3 Attached Sheet 1)")
    spec = category_spec(category, intercity_ratio_pct=args.intercity_ratio, width_m=args.width_m)
    from contextlib import ExitStack

    from hdhils.fmi.cli import procedure_runs, released_warnings

    with ExitStack() as stack:  # a HIL run's bus, held for the whole procedure
        ecu, ecu_record, model_record = procedure_runs(args, ps, stack)
        show = SocSearchDisplay()
        try:
            result = fuel_economy(ps, spec, transmission, intercity_file=args.intercity,
                                  nominal_v=args.nominal_voltage, density_kg_l=args.density,
                                  lower_heating_value_j_kg=args.lhv * 1e6, progress=show,
                                  jobs=1 if hil_runs(ecu) is not None else args.jobs,  # a HILS runs one at a time
                                  shift_schedule=args.shift_schedule, operation_check_file=args.operation_check,
                                  verification_file=args.verification, ecu_constants=_constants(args, ps), ecu=ecu,
                                  model=model_record, runs_by=runs_by(args),
                                  run_provenance=getattr(ecu, "provenance", None))
        finally:
            show.clear()
    result.warnings += released_warnings(result, hil_runs(ecu))
    inputs = (args.intercity, args.shift_schedule, args.operation_check, args.verification, args.fitted_constants,
              args.ecu_fmu, args.ecu_binding, args.model_fmu, args.model_binding)
    prov = procedure_provenance(args, "fuel-economy", result, ps, vehicle_inputs(args.vehicle, inputs),
                                result.criteria_met, ecu_record=ecu_record, model_record=model_record,
                                hil_runs=hil_runs(ecu))
    return finish_procedure(args, result, table_text(result), {},
                            lambda: build_report(result, ps, vehicle_inputs(args.vehicle, inputs),
                                                 vehicle_name(args.vehicle)), prov=prov)


def procedure_provenance(args, artefact: str, result, ps, inputs, criteria_met: bool, ecu_kind: str = "reference",
                         upstream: dict | None = None, ecu_record: dict | None = None,
                         model_record: dict | None = None, hil_runs: list | None = None) -> dict:
    """The provenance of a procedure's result: valid when it passed (``result.passed``: its criteria
    and every prerequisite), the reasons naming what did not hold; the ECU ``ecu_record`` (an ECU
    FMU's) or of ``ecu_kind``; the model ``model_record`` (a model FMU's) or hdhils's own; the HIL
    runs' records (``hil_runs``, :class:`hdhils.hil.runs.HilRuns`) if the runs were made so."""
    from hdhils import provenance

    reasons = ([] if criteria_met else ["the procedure's own criteria not met"]) + \
        [f"{p.short} {p.status}: {p.evidence}" for p in result.prerequisites if not p.passed]
    return provenance.record(artefact, command=args.command_line,
                             model=model_record or provenance.model_identity(ps.model),
                             ecu=ecu_record or provenance.ecu(ecu_kind), ps=ps, inputs=inputs, valid=result.passed,
                             reasons=reasons, upstream=upstream, criteria_met=bool(criteria_met),
                             **({"hil_runs": hil_runs} if hil_runs is not None else {}))


def runs_by(args) -> str:
    """What a procedure's runs were made with, in words (its HILS-running prerequisite's evidence)."""
    model = f"the model FMU {Path(args.model_fmu).name}" if args.model_fmu else "hdhils's model"
    if args.ecu in ("emulator", "can"):
        ecu = "the reference ECU emulator" if args.ecu == "emulator" else \
            f"the ECU on {args.can_interface} {args.channel}"
        return f"{model} against {ecu} ({'lock-step' if args.lockstep else 'real-time'} HIL runs)"
    ecu = f"the ECU FMU {Path(args.ecu_fmu).name}" if args.ecu_fmu else "its reference ECU model for SILS"
    return f"{model} with {ecu} (SILS)"


def hil_runs(ecu) -> list | None:
    """The HIL runs' records of a procedure whose runs were HIL runs (``ecu`` from
    :func:`hdhils.fmi.cli.procedure_runs`), else None."""
    return getattr(ecu, "records", None)


def vehicle_inputs(vehicle: str, files) -> list[Path]:
    """A report's inputs: the vehicle's set (the embedded set's TOML, or the file given) and the
    ``files`` given (None: an option not used)."""
    from importlib import resources

    from hdhils.params.io import MODELS

    path = Path(str(resources.files("hdhils.params.data") / f"{vehicle}.toml")) if vehicle in MODELS else Path(vehicle)
    return [path] + [Path(f) for f in files if f]


def vehicle_name(vehicle: str) -> str:
    """The short name a report's title gives a vehicle argument."""
    from hdhils.params.io import MODELS

    return f"the embedded {vehicle} vehicle" if vehicle in MODELS else Path(vehicle).name


def finish_procedure(args, result, text: str, files: dict, report=None, warnings=None, prov=None) -> int:
    """The end of every procedure command: ``files`` (path -> content), the JSON (``--json``, with
    the provenance ``prov``) and the report (``--report``, ``report()`` builds it; ``prov`` in its
    manifest) written together after the work, nothing if one fails; the text printed, the set's
    warnings on stderr; exit 0 on PASS, else 3."""
    from hdhils import provenance
    from hdhils.report.html import render

    said = list(result.warnings if warnings is None else warnings)
    if args.json:
        doc = result.to_json() if prov is None else provenance.with_json(result.to_json(), prov)
        files[Path(args.json)] = json.dumps(doc, indent=1) + "\n"
    if args.report:
        built = report()
        # what stderr warns of, on the page too (each report's own wording where it has one)
        built.notes += [f"WARNING, the figures rest on a physically impossible map: {w}" for w in said
                        if not any(w in note for note in built.notes)]
        if prov is not None:
            built.manifest["provenance"] = prov
        if prov is not None and prov.get("hil_runs"):  # the runs on the HILS loop, each with its log
            built.tables.append(("Runs on the HILS loop (Ch.3 §3-3, Ch.4 §8-1-3, Ch.5 §5-1)",
                                 ["run", "valid", "fail-release events", "frames", "log", "reasons"],
                                 [[r["run"], "yes" if r["valid"] else "INVALID", str(len(r["events"])),
                                   str(r["frames"]), r["log"] or "not kept", "; ".join(r["reasons"])]
                                  for r in prov["hil_runs"]]))
        built.outputs = [str(p) for p in files]
        for name, content in render(built).items():
            files[Path(args.report) / name] = content
    write_files_atomically(files, [args.report])
    print(text, end="")
    if prov is not None and ((prov.get("model") or {}).get("kind") == "fmu" or
                             (prov.get("ecu") or {}).get("kind") in ("fmu", "reference-frame")):
        print(f"ran: {provenance.describe_model(prov['model'])}; ECU: {prov['ecu']['description']}"
              + (f" ({Path(prov['ecu']['file']).name})" if "file" in prov["ecu"] else ""))
    _warn(said)  # the procedure's own, after the work
    return 0 if result.passed else 3


def _grid(text: str | None, option: str):
    from hdhils.hermite import parse_grid

    return None if text is None else parse_grid(text, option)


def _finish_component(result, args) -> int:
    from hdhils.components.output import finish

    for c in result.checks:
        print(f"{'pass' if c.passed else 'FAIL'}  {c.clause:<22} {c.rule} — {c.found}")
    files, notes = finish(result, args.output, args.merge, args.report)
    for note in notes:
        print(f"note: {note}")
    for path in files:
        print(f"wrote {path}")
    return 0


def _component_model(args) -> str:
    if args.merge is None:
        return args.model or "parallel"
    from hdhils.params import load

    model = load(args.merge).model
    if args.model and args.model != model:
        raise HdhilsError(f"--model {args.model} disagrees with --merge {args.merge}, a {model} set")
    return model


def cmd_components_engine(args) -> int:
    from hdhils.components import process_engine

    check_outputs([args.output], [args.report])
    result = process_engine(args.torque, args.friction, args.fuel, idle_rpm=args.idle_rpm, governor=args.governor,
                            unloaded_max_rpm=args.unloaded_max_rpm, loaded_max_rpm=args.loaded_max_rpm,
                            gear_ratio=args.gear_ratio, gear_efficiency=args.gear_efficiency,
                            command_grid=_grid(args.command_grid, "--command-grid"),
                            fuel_torque_grid=_grid(args.fuel_torque_grid, "--fuel-torque-grid"),
                            zero_speed_row=args.zero_speed_row, density_15_kg_l=args.density_15,
                            volume_coefficient=args.volume_coefficient, model=_component_model(args))
    return _finish_component(result, args)


def cmd_components_motor(args) -> int:
    from hdhils.components import process_motor

    check_outputs([args.output], [args.report])
    result = process_motor(args.inputs, max_speed_rpm=args.max_speed_rpm, min_speed_rpm=args.min_speed_rpm,
                           model=_component_model(args), kind=args.kind,
                           command_grid=_grid(args.command_grid, "--command-grid"))
    return _finish_component(result, args)


def cmd_components_battery(args) -> int:
    from hdhils.components import process_battery

    check_outputs([args.output], [args.report])
    result = process_battery(args.input, capacity_ah=args.capacity_ah, hour_rate_h=args.hour_rate,
                             chemistry=args.chemistry, v_min=args.v_min, v_max=args.v_max, units=args.units,
                             connection_ohm=args.connection_resistance_ohm, model=_component_model(args))
    return _finish_component(result, args)


def cmd_params_merge(args) -> int:
    from hdhils.params import load
    from hdhils.params.io import dumps_toml, merge, read_toml

    check_outputs([args.output])
    base = load(args.base)
    updates = {}
    for fragment in args.fragments:
        model, _, _, raw, problems = read_toml(fragment)
        if problems:
            raise ValidationError(problems)
        if model != base.model:
            raise HdhilsError(f"{fragment}: a {model} fragment cannot be merged into a {base.model} set")
        updates.update(raw)
    ps, notes = merge(base, updates, f"{base.source} + {', '.join(args.fragments)}")
    for note in notes:
        print(f"note: {note}")
    write_files_atomically({Path(args.output): dumps_toml(ps)})
    print(f"wrote {args.output}")
    return 0


def _add_component_outputs(p) -> None:
    p.add_argument("-o", "--output", required=True, help="TOML file to write (a fragment unless --merge)")
    p.add_argument("--merge", metavar="VEHICLE", help="vehicle set (.toml, .m or embedded name) to put the maps "
                                                     "into; the output is then a complete set")
    p.add_argument("--model", choices=["parallel", "series"], help="model whose layout and units to use "
                                                                  "(default: that of --merge, else parallel)")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and the rules checked")


# the reference ECU's constants not from the set (hdhils.control.ecu_constants, docs/reference_ecu.md)
CONSTANTS_OPTION = (["--fitted-constants"], dict(metavar="FILE.toml", help="the reference ECU's constants (fitted to "
                                                 "Attached Sheets 3-4 by default) and generator_inertia, as name = "
                                                 "value (docs/reference_ecu.md)"))


def _constants(args, ps) -> dict | None:
    """The constants file of ``--fitted-constants``, read and checked against ``ps``'s ECU."""
    from hdhils.control.ecu_constants import read_constants

    return read_constants(args.fitted_constants, ps) if args.fitted_constants else None


# the operation check a procedure's prerequisite takes (Ch.3 §3-1, Ch.4 §8-1-1; docs/provenance.md)
OPERATION_CHECK_OPTION = (["--operation-check"], dict(
    metavar="CHECK.json", help="an operation check ('hdhils check --json') or a run whose provenance shows the model "
                               "behind these figures with the SILS reference parameters and ECU (Ch.1 §8, "
                               "docs/provenance.md); default: hdhils's own model, checked now"))


# the ECU of the closed-loop runs (Ch.1 §7; the set's switch ECU, checked by _check_ecu)
# fuel-economy and emission-cycle: their runs on the HILS loop too (hdhils.hil.runs)
PROCEDURE_ECU_OPTION = (["--ecu"], dict(choices=["reference", "emulator", "can"], help=(
    "reference: the reference ECU model for SILS in the simulation (also when the set's switch ECU = 1 selects "
    "the actual ECU); emulator, can: every run a HIL run against the reference ECU emulator or the ECU on "
    "--can-interface/--channel, in real time or --lockstep (its logs in --report DIR/runs/, docs/hil.md)")))
ECU_OPTION = (["--ecu"], dict(choices=["reference"], help="run with the reference ECU model for SILS (Ch.1 §7), also "
                                                          "when the set's switch ECU = 1 selects the actual ECU"))


class _Parser(argparse.ArgumentParser):
    """Usage mistakes are user errors like any other: one ``hdhils: error:`` line, exit 1 (argparse's
    own is 2)."""

    def error(self, message):
        self.exit(1, f"hdhils: error: {self.prog.removeprefix('hdhils ')}: {message}\n"
                     f"(the options: {self.prog} --help)\n")


def _number(low: float | None = None, high: float | None = None, *, above: bool = False, integer: bool = False):
    """An option's converter: a finite number (whole with ``integer``) of at least ``low`` (more than
    it with ``above``) and at most ``high``, checked when the command line is read."""
    bounds = " and ".join(b for b in ((f"> {low:g}" if above else f">= {low:g}") if low is not None else "",
                                      f"<= {high:g}" if high is not None else "") if b)
    wanted = ("a whole number" if integer else "a number") + (f" {bounds}" if bounds else "")

    def convert(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}") from None
        if not math.isfinite(value) or (low is not None and (value <= low if above else value < low)) \
                or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}")
        return value

    return convert


POSITIVE, NON_NEGATIVE, PERCENT = _number(0.0, above=True), _number(0.0), _number(0.0, 100.0)
FRACTION, COUNT = _number(0.0, 1.0, above=True), _number(1, integer=True)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hdhils", description="Heavy-duty HEV HILS procedure "
                                     "(Kokujikan No. 281, 2007)")
    parser.add_argument("--version", action="version", version=f"hdhils {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    params = sub.add_parser("params", help="parameter sets: show, validate, import and export")
    psub = params.add_subparsers(dest="params_command", required=True)
    model = {"choices": ["parallel", "series"], "help": "model of a .m file (default: detected)"}

    p = psub.add_parser("show", help="show a parameter set (embedded name, .toml or .m)")
    p.add_argument("set", help="'parallel', 'series', or a parameter file")
    p.add_argument("--json", action="store_true", help="full machine-readable dump")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_show)

    p = psub.add_parser("validate", help="check a .toml or .m parameter file")
    p.add_argument("file", help="the parameter file (.toml, or the set file of the official .m pair)")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_validate)

    p = psub.add_parser("import-m", help="read the official MATLAB files (set file + map file)")
    p.add_argument("file", help="the set file, e.g. set_parame_p.m")
    p.add_argument("-o", "--output", required=True, help="TOML file to write")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_import_m)

    p = psub.add_parser("export-m", help="write a set as the official MATLAB files")
    p.add_argument("set", help="'parallel', 'series', or a parameter file")
    p.add_argument("-o", "--output", required=True, help="folder for set_parame_*.m and map_para_*.m")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_export_m)

    p = psub.add_parser("diff", help="list the parameters that differ between two sets (exit 3 if any)")
    p.add_argument("a", help="'parallel', 'series', or a parameter file")
    p.add_argument("b", help="the set to compare with: 'parallel', 'series', or a parameter file")
    p.add_argument("--model", **model)
    p.set_defaults(func=cmd_params_diff)

    p = psub.add_parser("merge", help="put fragments (e.g. from 'hdhils components') into a vehicle set")
    p.add_argument("base", help="'parallel', 'series', or a parameter file")
    p.add_argument("fragments", nargs="+", help="TOML fragments; later ones win")
    p.add_argument("-o", "--output", required=True, help="the merged vehicle set to write (.toml)")
    p.set_defaults(func=cmd_params_merge)

    comp = sub.add_parser("components", help="component test processing (Ch.2): measurements into maps")
    csub = comp.add_subparsers(dest="component", required=True)
    p = csub.add_parser("engine", help="torque characteristics, friction and fuel map (Ch.2 §3)")
    p.add_argument("--torque", required=True, help="CSV: speed_target_rpm, speed_rpm, command_pct, torque_nm")
    p.add_argument("--friction", help="CSV: speed_target_rpm, speed_rpm, torque_nm [, exhaust_brake_torque_nm]")
    p.add_argument("--fuel", help="CSV: speed_target_rpm, speed_rpm, torque_nm, duration_s, volume_l and "
                                  "temperature_c, or mass_kg")
    p.add_argument("--idle-rpm", type=POSITIVE, required=True, help="warm idle speed (Ch.2 §3-5-1 (1))")
    p.add_argument("--governor", action="store_true", help="the engine has a governor (Ch.2 §3-5-1 (2) 2)")
    p.add_argument("--unloaded-max-rpm", type=POSITIVE, help="unloaded maximum speed (with --governor)")
    p.add_argument("--loaded-max-rpm", type=POSITIVE, help="loaded maximum speed (fuel map with --governor)")
    p.add_argument("--gear-ratio", type=POSITIVE, default=1.0, help="transmission between engine and "
                                                                 "dynamometer (Ch.2 §3-5-2 (1))")
    p.add_argument("--gear-efficiency", type=FRACTION, default=1.0,
                   help="efficiency of that transmission, 0 < e <= 1 (default 1)")
    p.add_argument("--command-grid", help="command values of eg_tq (default: those measured, or 0,10,..,100)")
    p.add_argument("--fuel-torque-grid", help="torques of eg_fuel_tq (default: 0 to the largest, 11 values)")
    p.add_argument("--zero-speed-row", action="store_true", help="add a 0 r/min row of zeros (Ch.1 §10-1)")
    p.add_argument("--density-15", type=POSITIVE, help="fuel density at 15 degC [kg/L] (volume correction or mass)")
    p.add_argument("--volume-coefficient", type=POSITIVE, help="V15/Vt to use instead of the Table 54B formula")
    _add_component_outputs(p)
    p.set_defaults(func=cmd_components_engine)
    for kind in ("motor", "generator"):
        p = csub.add_parser(kind, help=f"{kind} torque and electric power maps (Ch.2 §4)")
        p.add_argument("inputs", nargs="+", help="CSV: voltage_v, mode, command_pct, speed_target_rpm, speed_rpm, "
                                                 "torque_nm, power_kw (or power_w, or current_a)")
        p.add_argument("--max-speed-rpm", type=POSITIVE, required=True, help="maximum design speed (Ch.2 §4-4-1 (2))")
        p.add_argument("--min-speed-rpm", type=NON_NEGATIVE, default=0.0,
                       help="lowest target speed if 0 r/min cannot be measured (Ch.2 §4-4-1 (2))")
        p.add_argument("--command-grid", help="command values of the maps (default: the drive levels measured)")
        _add_component_outputs(p)
        p.set_defaults(func=cmd_components_motor, kind=kind)
    p = csub.add_parser("battery", help="internal resistance and open voltage maps (Ch.2 §5)")
    p.add_argument("input", help="CSV: depth_pct, current_a (discharge > 0), voltage_v (at the 10th second)")
    p.add_argument("--capacity-ah", type=POSITIVE, required=True, help="rated capacity C_n")
    p.add_argument("--hour-rate", type=POSITIVE, required=True, help="n of C_n (3 for Ni-MH; 1 or 3 for Li-ion)")
    p.add_argument("--chemistry", choices=["nimh", "li-ion"], required=True,
                   help="nickel-metal hydride or lithium-ion: the test currents and SOC points of Ch.2 §5-1")
    p.add_argument("--v-min", type=POSITIVE, required=True, help="lower limit of the discharging voltage")
    p.add_argument("--v-max", type=POSITIVE, required=True, help="upper limit of the charging voltage")
    p.add_argument("--units", type=COUNT, default=1, help="number of unit batteries in the vehicle pack")
    p.add_argument("--connection-resistance-ohm", type=NON_NEGATIVE, default=0.0)
    _add_component_outputs(p)
    p.set_defaults(func=cmd_components_battery)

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
    p.add_argument("--include-initial-row", action="store_true",
                   help="keep the sheet's all-zero t = 0 row in the comparison")
    p.add_argument("--shifts", choices=["sheet", "matched"],
                   help="parallel --mode sils: the reference ECU's clutch after a shift as Attached Sheet 3 shows "
                        "(sheet, the default) or as in the procedures' runs (matched: the configuration behind the "
                        "fuel-economy figures)")
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    from hdhils.fmi.cli import add_ecu_fmu_options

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
    p.add_argument("--driver-preview-s", type=_number(0.0, 5.0), metavar="S",
                   help="how far the driver model looks ahead on the reference speed (default 0.2 s)")
    p.add_argument("--log-rate", type=POSITIVE, default=10.0, help="logging rate [Hz], a whole number of steps")
    from hdhils.fmi.cli import add_ecu_fmu_options

    add_ecu_fmu_options(p)
    p.add_argument("-o", "--output", required=True, help="file of the logged channels: .csv, .mf4 (ASAM MDF4), or "
                                                         ".parquet (needs pip install 'hdhils[parquet]')")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("fuel-economy", help="fuel consumption rate by simulated running of city, intercity and urban "
                                            "modes (Ch.3 §3); exit 3 if a criterion fails")
    p.add_argument("vehicle", nargs="?", default="parallel",
                   help="'parallel' (embedded, category T5), 'series' (embedded, category BR5), or a parameter file "
                        "(default: parallel)")
    p.add_argument("--category", help="fuel-economy category T1..T11, TT1, TT2, BR1..BR5, B1..B7 (Ch.3 Attached Sheet 1)")
    p.add_argument(*PROCEDURE_ECU_OPTION[0], **PROCEDURE_ECU_OPTION[1])
    from hdhils.cli_hil import add_hil_run_options

    add_hil_run_options(p)
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    p.add_argument("--transmission", choices=["MT", "AT", "AMT"],
                   help="AMT: the ECU shifts (Ch.1 §11 (2)); MT, AT: gear positions from --shift-schedule or "
                        "hdhils's full-load strategy (§11 (1); TRIAS 5-8-2006 is not public); default AMT for a "
                        "parallel vehicle, none for a series one (it has no transmission)")
    p.add_argument("--intercity", help="intercity mode CSV (time_s or distance_m, speed_kmh[, grade_pct]); default: "
                                       "a stand-in, marked provisional")
    p.add_argument("--shift-schedule", help="CSV of gear positions vs time (time_s, gear) for JE05: the city mode "
                                             "and its urban segment (the intercity mode takes the full-load strategy)")
    p.add_argument("--intercity-ratio", type=PERCENT, help="intercity running ratio [%%] instead of the category's")
    p.add_argument("--nominal-voltage", type=POSITIVE,
                   help="V_nominal of §3-4 [V] (default: open voltage at 50 %% SOC)")
    p.add_argument("--density", type=POSITIVE, default=0.835, help="fuel density [kg/L] (default 0.835, diesel)")
    p.add_argument("--lhv", type=POSITIVE, default=43.0, help="fuel lower heating value [MJ/kg] (default 43.0, diesel)")
    p.add_argument("--width-m", type=POSITIVE, help="overall width [m] for a tractor category (Table 2 prints "
                                                    "none; default 2.490, a stand-in marked provisional)")
    p.add_argument(*OPERATION_CHECK_OPTION[0], **OPERATION_CHECK_OPTION[1])
    p.add_argument("--verification", metavar="VERIFY.json",
                   help="the JSON of 'hdhils verify' for this vehicle's HILS, to show the prerequisite of Ch.3 §3-2")
    p.add_argument("--jobs", type=COUNT, help="processes for the running modes (default: the machine's cores)")
    from hdhils.fmi.cli import add_ecu_fmu_options

    add_ecu_fmu_options(p)
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and a manifest")
    p.set_defaults(func=cmd_fuel_economy)

    p = sub.add_parser("category", help="standard vehicle specification of a fuel-economy category "
                                        "(Ch.3 Attached Sheet 1, Ch.1 §10-5)")
    p.add_argument("category", help="T1..T11, TT1, TT2, BR1..BR5, B1..B7")
    p.add_argument("--json", action="store_true", help="the specification as JSON (keys with their units)")
    p.add_argument("--width-m", type=POSITIVE, help="overall width (Table 2 prints none for tractors)")
    p.add_argument("--intercity-ratio", type=PERCENT, help="intercity running ratio [%%] instead of the table's")
    p.set_defaults(func=cmd_category)

    p = sub.add_parser("fuel-calc", help="the fuel efficiency calculation program on a run's engine operating "
                                         "points (Ch.1 §2, Ch.3 §3-5)")
    p.add_argument("run", help="CSV with a time column (time_s or 'TIME sec'), engine speed and torque")
    p.add_argument("vehicle", help="parameter set whose fuel map to use ('parallel', 'series', or a file)")
    p.add_argument("--speed-col", help="engine speed column [r/min] (default: Ne_rpm_Out, Ne_out, Eng_Ne ...)")
    p.add_argument("--torque-col", help="engine torque column [Nm] (default: Eng_Tq, EgDriveTq ...)")
    p.add_argument("--vehicle-speed-col", help="vehicle speed column [km/h] for the distance")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_fuel_calc)

    p = sub.add_parser("convert", help="a run or measured record from CSV, Parquet or MDF4 into another of them")
    p.add_argument("input", help="the record: .csv, .parquet or .mf4")
    p.add_argument("-o", "--output", required=True, help="the file to write: .csv, .parquet or .mf4")
    p.add_argument("--time-column", default="time_s", help="the input's time column (CSV, Parquet; default time_s)")
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("signals", help="the models' input and output signals (Ch.1 §9, Tables 2 and 3)")
    p.add_argument("model", choices=["parallel", "series"])
    p.add_argument("--json", action="store_true", help="name, key, direction, unit, designation of each signal")
    p.set_defaults(func=cmd_signals)

    p = sub.add_parser("hermite", help="the Hermite interpolation program (Ch.1 §2, Ch.2 §3-5-2 (4))")
    p.add_argument("points", help="CSV file with a header row")
    p.add_argument("--x", required=True, help="column of the first axis (e.g. speed)")
    p.add_argument("--y", required=True, help="column that is constant along each measured line "
                                              "(e.g. command value)")
    p.add_argument("--z", required=True, help="column of the measured value (e.g. torque)")
    p.add_argument("--x-grid", required=True, help="comma-separated x values of the table")
    p.add_argument("--y-grid", required=True, help="comma-separated y values of the table")
    p.add_argument("-o", "--output", required=True, help="CSV table to write")
    p.add_argument("--extrapolate", action="store_true", help="allow grid values outside the data")
    p.set_defaults(func=cmd_hermite)

    from hdhils import cli_emission, cli_hil, cli_verify  # after this module is whole: they take its shared options
    from hdhils.fmi import cli as cli_fmi

    cli_emission.add_commands(sub)
    cli_fmi.add_commands(sub)
    cli_verify.add_commands(sub)
    cli_hil.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from hdhils import _numba_cache

    import shlex

    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    command = _command_parser(parser, args)
    if extra:  # named by the command's own parser, not the top one ("hdhils: unrecognized arguments")
        command.error(_unrecognized(command, extra))
    note_given({(a.option_strings[-1] if a.option_strings else a.dest): getattr(args, a.dest)
                for a in command._actions if a.dest in vars(args) and a.dest != "help"})
    args.command_line = "hdhils " + shlex.join(sys.argv[1:] if argv is None else argv)
    _numba_cache.announce_compiles(lambda text: print(f"hdhils: {text}", file=sys.stderr, flush=True))
    try:
        return _finished(_run(args), whole_process=argv is None)
    finally:
        note_given({})


def _command_parser(parser: argparse.ArgumentParser, args) -> argparse.ArgumentParser:
    """The parser of the (sub)command ``args`` were read for."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and getattr(args, action.dest, None) in action.choices:
            return _command_parser(action.choices[getattr(args, action.dest)], args)
    return parser


def _unrecognized(parser: argparse.ArgumentParser, extra: list[str]) -> str:
    """argparse's words for arguments a command does not take, with the option nearest the first."""
    import difflib

    message = f"unrecognized arguments: {' '.join(extra)}"
    options = [o for action in parser._actions for o in action.option_strings if o.startswith("--")]
    first = next((e.split("=")[0] for e in extra if e.startswith("--")), None)
    near = difflib.get_close_matches(first, options, n=1) if first else []
    return message + (f" (did you mean {near[0]}?)" if near else "")


def _run(args) -> int:
    try:
        return args.func(args)
    except ValidationError as e:
        for problem in e.problems:
            print(f"hdhils: error: {problem}", file=sys.stderr)
        return 1
    except HdhilsError as e:
        for line in str(e).splitlines():
            print(f"hdhils: error: {line}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into a reader that stopped early (| head)
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:  # Ctrl-C: outputs are written whole at the end or not at all
        print(f"hdhils: interrupted: {_kept_runs(args)}", file=sys.stderr)
        return 130


def _kept_runs(args) -> str:
    """What an interrupted command leaves: the finished HIL runs of a procedure (their logs in
    ``--report DIR/runs``, which ``--resume`` goes on from), else nothing."""
    report = getattr(args, "report", None)
    runs = sorted((Path(report) / "runs").glob("*.mf4")) if report and getattr(args, "ecu", None) in (
        "emulator", "can") else []
    if not runs:
        return "nothing written"
    return (f"{len(runs)} finished run(s) kept in {Path(report) / 'runs'} (give the same command with --resume to go "
            "on from them); nothing else written")


def _finished(code: int, whole_process: bool) -> int:
    """The exit code; a command run as the process (``hdhils …``, not ``main(argv)`` from Python)
    that loaded an FMU ends here, its outputs written and flushed, without the interpreter's
    teardown (hdhils.fmi.instance.LOADED says why)."""
    fmi = sys.modules.get("hdhils.fmi.instance")
    if whole_process and fmi is not None and fmi.LOADED[0]:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
