"""``hdhils components`` and ``hdhils hermite``: component test processing (Ch.2), measurements
into maps, and the Hermite interpolation program (Ch.1 §2, Ch.2 §3-5-2 (4))."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hdhils.cli.common import COUNT, FRACTION, NON_NEGATIVE, POSITIVE
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs, write_files_atomically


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

    check_outputs([args.output], reports=[args.report])
    result = process_engine(args.torque, args.friction, args.fuel, idle_rpm=args.idle_rpm, governor=args.governor,
                            unloaded_max_rpm=args.unloaded_max_rpm, loaded_max_rpm=args.loaded_max_rpm,
                            gear_ratio=args.gear_ratio, gear_efficiency=args.gear_efficiency,
                            command_grid=_grid(args.command_grid, "--command-grid"),
                            fuel_torque_grid=_grid(args.fuel_torque_grid, "--fuel-torque-grid"),
                            zero_speed_row=args.zero_speed_row, density_15_kg_l=args.density_15,
                            volume_coefficient=args.volume_coefficient, model=_component_model(args),
                            motored_fuel=args.motored_fuel)
    return _finish_component(result, args)


def cmd_components_motor(args) -> int:
    from hdhils.components import process_motor

    check_outputs([args.output], reports=[args.report])
    result = process_motor(args.inputs, max_speed_rpm=args.max_speed_rpm, min_speed_rpm=args.min_speed_rpm,
                           model=_component_model(args), kind=args.kind,
                           command_grid=_grid(args.command_grid, "--command-grid"))
    return _finish_component(result, args)


def cmd_components_battery(args) -> int:
    from hdhils.components import process_battery

    check_outputs([args.output], reports=[args.report])
    result = process_battery(args.input, capacity_ah=args.capacity_ah, hour_rate_h=args.hour_rate,
                             chemistry=args.chemistry, v_min=args.v_min, v_max=args.v_max, units=args.units,
                             connection_ohm=args.connection_resistance_ohm, model=_component_model(args))
    return _finish_component(result, args)


def _add_component_outputs(p) -> None:
    p.add_argument("-o", "--output", required=True, help="TOML file to write (a fragment unless --merge)")
    p.add_argument("--merge", metavar="VEHICLE", help="vehicle set (.toml, .m or embedded name) to put the maps "
                                                     "into; the output is then a complete set")
    p.add_argument("--model", choices=["parallel", "series"], help="model whose layout and units to use "
                                                                  "(default: that of --merge, else parallel)")
    p.add_argument("--report", metavar="DIR", help="write an HTML report with plots and the rules checked")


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


def add_commands(sub) -> None:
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
    p.add_argument("--motored-fuel", choices=["cut", "hold"], default="cut",
                   help="the fuel map below 0 Nm: cut (a column of zeros below the friction curve, as Attached "
                        "Sheet 1's map; the default) or hold (the 0 Nm flow)")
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
