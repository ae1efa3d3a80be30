"""``hdhils hil``: the HEV model for approval against an ECU over CAN (Ch.1 §1, §3-4, §9). This
version runs in lock-step against the reference ECU emulator over python-can's virtual bus
(``--lockstep --with-emulator``): the demo and the test of the interface without hardware. Exit 0
for a valid run, 3 when fail release acted (the run is invalid), 1 on a user error."""
from __future__ import annotations

import json
from pathlib import Path

from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs, write_files_atomically


def cmd_hil(args) -> int:
    from hdhils.hil.defaults import default_dbc, default_toml

    if args.print_default_interface:
        print(default_toml(args.print_default_interface), end="")
        return 0
    if args.write_default_dbc:
        model, out = args.write_default_dbc
        if model not in ("parallel", "series"):
            raise HdhilsError(f"--write-default-dbc: expected the model parallel or series, found {model!r}")
        check_outputs([out])
        write_files_atomically({Path(out): default_dbc(model)})
        return 0
    return _run(args)


def _run(args) -> int:
    from hdhils.csvio import check_columns_output, columns_file
    from hdhils.cycles import load_cycle
    from hdhils.hil.interface import default_interface, load_interface
    from hdhils.hil.lockstep import run_lockstep
    from hdhils.params import load
    from hdhils.progress import Progress
    from hdhils.sim.signals import channel_units

    if not (args.lockstep and args.with_emulator):
        raise HdhilsError("hil: this version runs in lock-step against the reference ECU emulator only: give "
                          "--lockstep --with-emulator (the wall-clock loop and a bus of your own are not in it yet)")
    if args.output is None or args.cycle is None:
        raise HdhilsError("hil: give --cycle and -o OUT.mf4 (or --print-default-interface MODEL)")
    out = Path(args.output)
    check_columns_output(out)
    check_outputs([out, args.json])
    ps = load(args.vehicle)
    if ps.model != "parallel":
        raise HdhilsError(f"{args.vehicle}: a {ps.model} vehicle; this version links the parallel model only")
    interface = load_interface(args.interface) if args.interface else default_interface(ps.model)
    if interface.model != ps.model:
        raise HdhilsError(f"{args.interface}: an interface of the {interface.model} model; the vehicle is {ps.model}")
    cycle = load_cycle(args.cycle)
    keep = cycle.time_s <= cycle.time_s[0] + (args.duration if args.duration is not None else cycle.duration_s)
    with Progress().stage(f"{cycle.name}: lock-step against the reference ECU emulator over a virtual CAN bus"):
        result = run_lockstep(ps, cycle.time_s[keep], cycle.speed_kmh[keep], interface=interface,
                              frame_s=args.frame_ms / 1000.0)
    run, state = result.run, result.state
    summary = {"vehicle": ps.source, "cycle": cycle.source, "interface": interface.source, "frames": result.frames,
               "frame_ms": args.frame_ms, "mode": "lockstep, reference ECU emulator, virtual bus",
               "duration_s": float(run.time_s[-1] - run.time_s[0]), "fuel_l": run.fuel_l,
               "distance_km": float(run.channels["Distance"][-1]), "events": [e.to_json() for e in state.events],
               "valid": state.valid}
    files = {out: columns_file(out, run.time_s, run.channels, {"hdhils_hil": summary["mode"],
                                                               "hdhils_vehicle": ps.source},
                               channel_units(ps.model))}
    if args.json:
        files[Path(args.json)] = json.dumps(summary, indent=1) + "\n"
    write_files_atomically(files)
    print(f"{cycle.name}: {summary['duration_s']:.1f} s, {result.frames} frames of {args.frame_ms:g} ms in lock-step, "
          f"{summary['distance_km']:.3f} km, fuel {run.fuel_l:.4f} L; fail release: "
          f"{len(state.events)} event(s); run {'valid' if state.valid else 'INVALID'}; wrote {out}")
    for e in state.events:
        print(f"  {e.time_s:.2f} s  {e.port} ({e.signal}): {e.cause}")
    return 0 if state.valid else 3


def add_commands(sub) -> None:
    from hdhils.cli import POSITIVE

    p = sub.add_parser("hil", help="the model against an ECU over CAN (Ch.1 §1, §9); this version: lock-step "
                                   "against the reference ECU emulator on a virtual bus")
    p.add_argument("vehicle", nargs="?", default="parallel", help="'parallel' (embedded) or a parameter file")
    p.add_argument("--cycle", help="je05, whvc, hd-udds, urban, or a CSV with time_s, speed_kmh")
    p.add_argument("--interface", metavar="IFACE.toml", help="the interface conversion model (default: hdhils's, "
                                                             "hdhils hil --print-default-interface parallel)")
    p.add_argument("--frame-ms", type=POSITIVE, default=10.0, help="the frame [ms], a whole number of 0.5 ms steps")
    p.add_argument("--duration", type=POSITIVE, metavar="S", help="run only the cycle's first S seconds")
    p.add_argument("--lockstep", action="store_true", help="frame by frame as fast as the ECU answers")
    p.add_argument("--with-emulator", action="store_true", help="the reference ECU model as the ECU, on a virtual "
                                                               "bus in this process")
    p.add_argument("--print-default-interface", choices=["parallel", "series"], metavar="MODEL",
                   help="print the default interface TOML of a model and stop")
    p.add_argument("--write-default-dbc", nargs=2, metavar=("MODEL", "OUT.dbc"),
                   help="write the default DBC of a model and stop")
    p.add_argument("-o", "--output", help="the log: .mf4 (ASAM MDF4), .csv or .parquet")
    p.add_argument("--json", metavar="OUT.json", help="the run's summary: frames, fail-release events, valid")
    p.set_defaults(func=cmd_hil)
