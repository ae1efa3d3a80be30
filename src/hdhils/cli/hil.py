"""``hdhils hil`` and ``hdhils ecu-emulator``: the HEV model for approval against an ECU over CAN
(Ch.1 §1, §3-4, §9), in real time or in lock-step, on any python-can bus; the reference ECU model as
an ECU of its own on a bus. ``hil`` exits 0 for a valid run, 3 for an invalid one (fail release
acted, or more overruns than the limit), 1 on a user error."""
from __future__ import annotations

import json
import sys
from contextlib import ExitStack
from pathlib import Path

from hdhils.cli.common import (CONSTANTS_OPTION, INTERFACE_HELP, NON_NEGATIVE, PERCENT, POSITIVE, add_bus_options,
                               fitted_constants, frame_seconds, input_files, number)
from hdhils.errors import HdhilsError
from hdhils.fileio import check_outputs, write_files_atomically
from hdhils.hil.bus import can_options, need_hil_extra
from hdhils.hil.emulator_process import WAIT_FOR_ECU_S, WAIT_FOR_EMULATOR_S, emulator_ended, emulator_process


def cmd_hil(args) -> int:
    from hdhils.hil.defaults import default_dbc, default_toml

    need_hil_extra()
    if args.print_default_interface:
        print(default_toml(args.print_default_interface, j1939=args.j1939), end="")
        return 0
    if args.write_default_dbc:
        model, out = args.write_default_dbc
        if model not in ("parallel", "series"):
            raise HdhilsError(f"--write-default-dbc: expected the model parallel or series, found {model!r}")
        check_outputs([out])
        write_files_atomically({Path(out): default_dbc(model, args.j1939)})
        return 0
    return _run(args)


def _vehicle_and_interface(vehicle: str, interface_file: str | None):
    from hdhils.hil.interface import interface_for
    from hdhils.params import load

    ps = load(vehicle)
    return ps, interface_for(ps.model, interface_file)


def _trace(args, ps):
    """(name, source, time, speed, options) of ``--cycle`` or ``--driver-file``, cut to ``--duration``."""
    import numpy as np

    if args.driver_file:
        from hdhils.control.pedals import load_driver_commands

        commands = load_driver_commands(args.driver_file, ps.model, ps["shift_p"] if ps.model == "parallel" else None)
        if args.duration is not None:
            raise HdhilsError("--duration: with --driver-file the file's time base is the run's; cut the file")
        t = commands.time_s
        return Path(args.driver_file).stem, commands.source, t, np.zeros_like(t), \
            {"driver_commands": commands, "grade_pct": commands.grade_pct}
    from hdhils.cycles import load_cycle

    cycle = load_cycle(args.cycle)
    keep = cycle.time_s <= cycle.time_s[0] + (args.duration if args.duration is not None else cycle.duration_s)
    return cycle.name, cycle.source, cycle.time_s[keep], cycle.speed_kmh[keep], {}


def _run(args) -> int:
    from hdhils import provenance
    from hdhils.hil.bus import open_bus
    from hdhils.hil.log import PieceLog
    from hdhils.hil.loop import run_hil
    from hdhils.progress import Progress
    from hdhils.sim.signals import channel_units

    if args.output is None or (args.cycle is None and args.driver_file is None):
        raise HdhilsError("hil: give --cycle or --driver-file, and -o OUT.mf4 (or --print-default-interface MODEL)")
    if sum((args.with_emulator, args.can_interface is not None, args.ecu_fmu is not None)) != 1:
        raise HdhilsError("hil: give the ECU's bus (--can-interface NAME --channel CH), --with-emulator or --ecu-fmu, "
                          "one of them")
    if args.ecu_fmu is not None and not args.lockstep:
        raise HdhilsError("--ecu-fmu: an ECU FMU steps in lock-step with the model; add --lockstep")
    if args.ecu_binding is not None and args.ecu_fmu is None:
        raise HdhilsError("--ecu-binding: goes with --ecu-fmu")
    if args.ecu_fmu is not None and args.interface is not None:
        raise HdhilsError("--interface: the CAN interface; an ECU FMU is bound by --ecu-binding")
    if args.can_config is not None and args.can_interface is None:
        raise HdhilsError("--can-config: goes with --can-interface (the bus of an ECU on CAN)")
    if args.can_interface is not None and args.channel is None:
        raise HdhilsError("--can-interface: give the bus's --channel too (python-can's channel of that interface)")
    out = Path(args.output)
    if out.suffix.lower() != ".mf4":
        raise HdhilsError(f"{out}: hil logs to ASAM MDF4 (.mf4); `hdhils convert` makes CSV or Parquet of it")
    check_outputs([out, args.json])
    ps, interface = _vehicle_and_interface(args.vehicle, args.interface)
    constants = fitted_constants(args, ps)
    name, source, t, v, options = _trace(args, ps)
    if args.soc is not None:
        options["soc_pct"] = args.soc
    frame_s = frame_seconds(args.frame_ms)
    _warm_up(ps)
    progress = Progress()
    mode = "lock-step" if args.lockstep else "real time"
    with ExitStack() as stack:
        fmu = None
        if args.ecu_fmu is not None:
            from hdhils.cli.procedure import ecu_fmu_side

            fmu = ecu_fmu_side(args, ps)
            stack.callback(fmu.side.close)
            interface, bus, child, child_errors, wait = fmu.side.interface, None, None, None, None
            ecu = f"the ECU FMU {Path(args.ecu_fmu).name}"
        elif args.with_emulator:
            bus, ecu, child, child_errors = stack.enter_context(emulator_process(
                args.vehicle, args.interface, args.frame_ms, args.fitted_constants))
            wait = args.wait_for_ecu if args.wait_for_ecu is not None else WAIT_FOR_EMULATOR_S
        else:
            bus = stack.enter_context(open_bus(args.can_interface, args.channel, args.bitrate,
                                               can_options(args.can_option), args.can_config))
            ecu, child, child_errors = f"the ECU on {args.can_interface} {args.channel}", None, None
            wait = args.wait_for_ecu if args.wait_for_ecu is not None else WAIT_FOR_ECU_S
        prov = provenance.record(
            "hil-run", command=args.command_line, model=provenance.model_identity(ps.model),
            ecu=fmu.ecu if fmu is not None else provenance.ecu("emulator" if args.with_emulator else "can", bus=ecu,
                                                               interface=interface.source,
                                                               interface_sha256=interface.sha256()),
            ps=ps, inputs=input_files(args.vehicle, args.cycle, args.driver_file, args.interface,
                                      args.fitted_constants, args.ecu_fmu, args.ecu_binding),
            valid=False, reasons=["the run had not ended when this log was saved"], mode=mode,
            frame_ms=args.frame_ms, trace=source)
        log = PieceLog(out, {**channel_units(ps.model)}, provenance.compact(prov), args.log_piece_s,
                       interface.data_bytes)
        try:
            stage = f"{name}: {mode} against {ecu}, {args.frame_ms:g} ms frames"
            with progress.stage(stage):
                result = run_hil(ps, t, v, bus=bus, interface=interface, frame_s=frame_s, realtime=not args.lockstep,
                                 log=log, overrun_limit=args.overrun_limit, wait_for_ecu_s=wait,
                                 max_jitter_s=args.max_jitter_ms / 1000.0,
                                 max_latency_s=None if args.max_latency_ms is None else args.max_latency_ms / 1000.0,
                                 ecu=None if fmu is None else fmu.side, ecu_constants=constants, **options,
                                 progress=lambda f: progress.update(
                                     stage, "run", progress.share(name, "run", f)))
        except BaseException as e:
            log.abandon()
            if child is not None and isinstance(e, HdhilsError):
                emulator_ended(e, child, child_errors)
            raise
        run = result.run
        prov.update(valid=result.valid, reasons=result.reasons, criteria=result.criteria)
        log.close(run.time_s, run.channels, prov)
    state, timing = result.state, result.timing
    summary = {"vehicle": ps.source, "trace": source, "interface": interface.source, "ecu": ecu, "mode": mode,
               "frame_ms": args.frame_ms, **timing, "duration_s": float(run.time_s[-1] - run.time_s[0]),
               "fuel_l": run.fuel_l, "distance_km": float(run.channels["Distance"][-1]),
               "events": [e.to_json() for e in state.events], "fail_release_valid": state.valid,
               "criteria": result.criteria, "valid": result.valid, "reasons": result.reasons, "log": str(out)}
    if args.json:
        write_files_atomically({Path(args.json): json.dumps(provenance.with_json(summary, prov), indent=1) + "\n"})
    jitter = "" if timing["jitter_p99_us"] is None else \
        f", jitter p99 {timing['jitter_p99_us']:.0f} us (max {timing['jitter_max_us']:.0f})"
    print(f"{name}: {summary['duration_s']:.1f} s, {result.frames} frames of {args.frame_ms:g} ms in {mode}, "
          f"{summary['distance_km']:.3f} km, fuel {run.fuel_l:.4f} L; work p99 {timing['compute_p99_us']:.0f} us"
          f"{jitter}, {timing['overruns']} overrun(s) (limit {args.overrun_limit}); fail release: "
          f"{len(state.events)} event(s); run {'valid' if result.valid else 'INVALID'}; wrote {out}")
    for e in state.events:
        print(f"  {e.time_s:.2f} s  {e.port} ({e.signal}): {e.cause}")
    for reason in result.reasons:
        print(f"  invalid: {reason}")
    return 0 if result.valid else 3


def _warm_up(ps) -> None:
    """Load the compiled loop before the clock starts (its first call would be the first frame's)."""
    import numpy as np

    from hdhils.sim import simulator

    simulator(ps.model)(ps, np.array([0.0, 1.0]), np.zeros(2))


def cmd_ecu_emulator(args) -> int:
    """The reference ECU model on a bus until the HILS's frames stop for ``--idle-exit`` seconds."""
    from hdhils.hil.bus import open_bus
    from hdhils.hil.emulator import EmulatorNode, FaultyEcu, reference_ecu

    need_hil_extra()
    ps, interface = _vehicle_and_interface(args.vehicle, args.interface)
    constants = fitted_constants(args, ps)
    # its compiled functions loaded before it is on the bus: its first answer is as quick as the others
    reference_ecu(ps, args.frame_ms / 1000.0, constants).step({b.port: 0.0 for b in interface.to_ecu})
    ecu = reference_ecu(ps, args.frame_ms / 1000.0, constants)
    if args.fault:
        ecu = FaultyEcu(ecu, args.fault, args.fault_after, interface, args.late_ms / 1000.0)
    with open_bus(args.can_interface, args.channel, args.bitrate, can_options(args.can_option), args.can_config) as bus:
        node = EmulatorNode(interface, ecu, bus)
        print(f"hdhils ecu-emulator: the {ps.model} reference ECU on {bus.channel_info}", file=sys.stderr, flush=True)
        try:
            node.serve(args.idle_exit)
        except Exception as e:  # the bus went away (a remote server closed, an adapter unplugged)
            raise HdhilsError(f"--can-interface {args.can_interface} --channel {args.channel}: the bus failed "
                              f"after {node.steps} frames: {e or type(e).__name__}") from None
    print(f"hdhils ecu-emulator: {node.steps} frames answered; no HILS frame for {args.idle_exit:g} s, stopped",
          file=sys.stderr)
    return 0


def add_commands(sub) -> None:
    p = sub.add_parser("hil", help="the model against an ECU over CAN, in real time or lock-step "
                                   "(Ch.1 §1, §3-4, §9)")
    p.add_argument("vehicle", nargs="?", default="parallel", help="'parallel', 'series' (embedded) or a parameter file")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--cycle", help="je05, whvc, hd-udds, urban, or a CSV with time_s, speed_kmh")
    source.add_argument("--driver-file", help="the pedals in place of the driver model: a CSV with time_s, "
                                              "accelerator_pct, brake_pct, optionally grade_pct and (parallel) "
                                              "shift_p, clutch_pct: the gear imposed on the model and sent to the "
                                              "ECU as the shift pattern, the clutch in place of the ECU's")
    p.add_argument("--interface", metavar="IFACE.toml", help=INTERFACE_HELP)
    add_bus_options(p, required=False)
    p.add_argument("--with-emulator", action="store_true", help="the reference ECU model as the ECU, a process of its "
                                                               "own on a loopback bus (127.0.0.1): no hardware needed")
    p.add_argument("--ecu-fmu", metavar="ECU.fmu", help="an ECU as an FMU (a virtual ECU) in place of the bus, with "
                                                        "--lockstep (docs/fmi.md)")
    p.add_argument("--ecu-binding", metavar="BIND.toml", help="with --ecu-fmu: its variable for each port "
                                                              "(default: each port the variable of its name)")
    p.add_argument("--frame-ms", type=POSITIVE, default=10.0, help="the frame [ms], a whole number of 0.5 ms steps")
    p.add_argument("--duration", type=POSITIVE, metavar="S", help="run only the cycle's first S seconds")
    p.add_argument("--lockstep", action="store_true", help="frame by frame as fast as the ECU answers (no wall clock)")
    p.add_argument("--wait-for-ecu", type=NON_NEGATIVE, metavar="S",
                   help=f"wait this long for the ECU's first answer (default {WAIT_FOR_ECU_S:g} s, "
                        f"{WAIT_FOR_EMULATOR_S:g} s for --with-emulator)")
    p.add_argument("--overrun-limit", type=number(0, integer=True), default=0, metavar="N",
                   help="a real-time run with more overruns is invalid (default 0)")
    p.add_argument("--max-jitter-ms", type=POSITIVE, default=1.0, metavar="MS",
                   help="a real-time run with a frame started later than this is invalid (default 1)")
    p.add_argument("--max-latency-ms", type=POSITIVE, metavar="MS",
                   help="the ECU's answer to a frame must arrive within this (whole frames; default one frame: "
                        "before the next frame's start); later, its commands are released as missing (real time)")
    p.add_argument("--log-piece-s", type=POSITIVE, default=30.0, metavar="S",
                   help="save the log every S seconds of the run: a killed run keeps its last piece (default 30)")
    p.add_argument("--soc", type=PERCENT, help="initial SOC [%%] (default: the set's)")
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    p.add_argument("--print-default-interface", choices=["parallel", "series"], metavar="MODEL",
                   help="print the default interface TOML of a model and stop")
    p.add_argument("--write-default-dbc", nargs=2, metavar=("MODEL", "OUT.dbc"),
                   help="write the default DBC of a model and stop")
    p.add_argument("--j1939", action="store_true", help="with --print-default-interface, --write-default-dbc: the "
                                                        "J1939 variant (29-bit identifiers, docs/hil.md)")
    p.add_argument("-o", "--output", help="the log, ASAM MDF4 (.mf4): signals, commands, CAN frames, timing, events")
    p.add_argument("--json", metavar="OUT.json", help="the run's summary: timing, fail-release events, valid")
    p.set_defaults(func=cmd_hil)

    p = sub.add_parser("ecu-emulator", help="the reference ECU model as an ECU on a CAN bus (Ch.1 §7): the HILS's "
                                            "'actual ECU' for demos, tests and commissioning")
    p.add_argument("vehicle", help="'parallel', 'series' (embedded) or a parameter file")
    p.add_argument("--interface", metavar="IFACE.toml", help=INTERFACE_HELP)
    add_bus_options(p, required=True)
    p.add_argument("--frame-ms", type=POSITIVE, default=10.0, help="the HILS's frame [ms]: the ECU's timers' step")
    p.add_argument("--idle-exit", type=POSITIVE, default=5.0, metavar="S",
                   help="stop when no HILS frame has come for S seconds (default 5)")
    p.add_argument("--fault", choices=["stop", "range", "garbage", "late"],
                   help="misbehave from --fault-after on, to commission a rig's fail release: stop answering, the "
                        "interface's first command beyond its limits (a throttle of 150 %% by default), an "
                        "undecodable frame, or answers --late-ms late")
    p.add_argument("--fault-after", type=NON_NEGATIVE, default=0.0, metavar="S", help="the fault's start [s of frames]")
    p.add_argument("--late-ms", type=NON_NEGATIVE, default=30.0, help="with --fault late: each answer's delay [ms]")
    p.add_argument(*CONSTANTS_OPTION[0], **CONSTANTS_OPTION[1])
    p.set_defaults(func=cmd_ecu_emulator)
