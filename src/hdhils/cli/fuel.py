"""The fuel consumption rate's commands (Ch.3): ``fuel-economy`` (the procedure, §3),
``category`` (a category's standard vehicle, Attached Sheet 1) and ``fuel-calc`` (the fuel
efficiency calculation program, Ch.1 §2)."""
from __future__ import annotations

import textwrap

from hdhils.cli.common import (CONSTANTS_OPTION, COUNT, OPERATION_CHECK_OPTION, PERCENT, POSITIVE,
                               PROCEDURE_ECU_OPTION, add_ecu_fmu_options, add_hil_run_options, add_json_option,
                               check_ecu, fitted_constants, json_file, show_json)
from hdhils.cli.procedure import (finish_procedure, hil_runs, procedure_provenance, procedure_runs, released_warnings,
                                  runs_by, vehicle_inputs, vehicle_name)
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs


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

    check_outputs([args.json], reports=[args.report])
    ps = load(args.vehicle)
    check_ecu(ps, args.ecu)
    transmission = args.transmission or default_transmission(ps.model)
    category = args.category or DEFAULT_CATEGORY.get(args.vehicle)
    if category is None:
        raise HdhilsError(f"{args.vehicle}: give the vehicle's fuel-economy category with --category (T1..T11, "
                          "TT1, TT2, BR1..BR5, B1..B7; Ch.3 Attached Sheet 1)")
    spec = category_spec(category, intercity_ratio_pct=args.intercity_ratio, width_m=args.width_m)
    from contextlib import ExitStack

    with ExitStack() as stack:  # a HIL run's bus, held for the whole procedure
        ecu, ecu_record, model_record = procedure_runs(args, ps, stack)
        show = SocSearchDisplay()
        try:
            result = fuel_economy(ps, spec, transmission, intercity_file=args.intercity,
                                  nominal_v=args.nominal_voltage, density_kg_l=args.density,
                                  lower_heating_value_j_kg=args.lhv * 1e6, progress=show,
                                  jobs=1 if hil_runs(ecu) is not None else args.jobs,  # a HILS runs one at a time
                                  shift_schedule=args.shift_schedule, operation_check_file=args.operation_check,
                                  verification_file=args.verification, ecu_constants=fitted_constants(args, ps), ecu=ecu,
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


def cmd_category(args) -> int:
    from hdhils.procedures.categories import category_spec

    check_outputs([json_file(args)])
    spec = category_spec(args.category, width_m=args.width_m, intercity_ratio_pct=args.intercity_ratio)
    doc = spec.to_json()
    if show_json(args, doc):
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

    check_outputs([json_file(args)])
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
    if not show_json(args, doc):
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


def add_commands(sub) -> None:
    p = sub.add_parser("fuel-economy", help="fuel consumption rate by simulated running of city, intercity and urban "
                                            "modes (Ch.3 §3); exit 3 if a criterion fails")
    p.add_argument("vehicle", nargs="?", default="parallel",
                   help="'parallel' (embedded, category T5), 'series' (embedded, category BR5), or a parameter file "
                        "(default: parallel)")
    p.add_argument("--category", help="fuel-economy category T1..T11, TT1, TT2, BR1..BR5, B1..B7 (Ch.3 Attached Sheet 1)")
    p.add_argument(*PROCEDURE_ECU_OPTION[0], **PROCEDURE_ECU_OPTION[1])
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
    add_ecu_fmu_options(p)
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and a manifest")
    p.set_defaults(func=cmd_fuel_economy)

    p = sub.add_parser("category", help="standard vehicle specification of a fuel-economy category "
                                        "(Ch.3 Attached Sheet 1, Ch.1 §10-5)")
    p.add_argument("category", help="T1..T11, TT1, TT2, BR1..BR5, B1..B7")
    add_json_option(p, "the specification (keys with their units)")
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
    add_json_option(p, "the figures and how they were made")
    p.set_defaults(func=cmd_fuel_calc)
