"""The options and checks the ``hdhils`` commands share: the parser whose usage mistakes are user
errors, the number converters, the options of the ECU (reference, FMU, the HILS loop) and the
checks of a vehicle's ECU switch, constants, channels and input files. Imports nothing of
:mod:`hdhils.cli` (every other module of it may import this one)."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from hdhils.constants import MODEL_STEP_S
from hdhils.errors import HdhilsError
from hdhils.hil.emulator_process import WAIT_FOR_ECU_S, WAIT_FOR_EMULATOR_S


class Parser(argparse.ArgumentParser):
    """Usage mistakes are user errors like any other: one ``hdhils: error:`` line, exit 1 (argparse's
    own is 2)."""

    def error(self, message):
        self.exit(1, f"hdhils: error: {self.prog.removeprefix('hdhils ')}: {message}\n"
                     f"(the options: {self.prog} --help)\n")


def number(low: float | None = None, high: float | None = None, *, above: bool = False, integer: bool = False):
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


POSITIVE, NON_NEGATIVE, PERCENT = number(0.0, above=True), number(0.0), number(0.0, 100.0)
FRACTION, COUNT = number(0.0, 1.0, above=True), number(1, integer=True)


def log_rate(text: str) -> float:
    """``--log-rate``'s converter: a rate whose interval is a whole number of the models' 0.5 ms
    steps, checked when the command line is read (not after the run's start)."""
    rate = POSITIVE(text)
    steps = 1.0 / (rate * MODEL_STEP_S)
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6:
        raise argparse.ArgumentTypeError(f"expected a rate whose interval is a whole number of 0.5 ms steps "
                                         f"(1, 10, 20, 100, 2000 Hz, ...), found {text!r}")
    return rate


# the reference ECU's constants not from the set (hdhils.control.ecu_constants, docs/reference_ecu.md)
CONSTANTS_OPTION = (["--fitted-constants"], dict(metavar="FILE.toml", help="the reference ECU's constants (fitted to "
                                                 "Attached Sheets 3-4 by default) and the series plant's "
                                                 "generator_inertia, body_inertia_kgm2, as name = value "
                                                 "(docs/reference_ecu.md)"))


# the operation check a procedure's prerequisite takes (Ch.3 §3-1, Ch.4 §8-1-1; docs/provenance.md)
OPERATION_CHECK_OPTION = (["--operation-check"], dict(
    metavar="CHECK.json", help="an operation check ('hdhils check --json') or a run whose provenance shows the model "
                               "behind these figures with the SILS reference parameters and ECU (Ch.1 §8, "
                               "docs/provenance.md); default: hdhils's own model, checked now"))


# the ECU of the closed-loop runs (Ch.1 §7; the set's switch ECU, checked by check_ecu)
# fuel-economy and emission-cycle: their runs on the HILS loop too (hdhils.hil.runs)
PROCEDURE_ECU_OPTION = (["--ecu"], dict(choices=["reference", "emulator", "can"], help=(
    "reference: the reference ECU model for SILS in the simulation (also when the set's switch ECU = 1 selects "
    "the actual ECU); emulator, can: every run a HIL run against the reference ECU emulator or the ECU on "
    "--can-interface/--channel, in real time or --lockstep (its logs in --report DIR/runs/, docs/hil.md)")))


ECU_OPTION = (["--ecu"], dict(choices=["reference"], help="run with the reference ECU model for SILS (Ch.1 §7), also "
                                                          "when the set's switch ECU = 1 selects the actual ECU"))


def add_ecu_fmu_options(p) -> None:
    p.add_argument("--ecu-fmu", metavar="ECU.fmu", help="an ECU as an FMU (FMI 2.0 co-simulation) in place of the "
                                                        "reference ECU model, stepped once per --frame-ms "
                                                        "(docs/fmi.md; needs pip install 'hdhils[fmi]')")
    p.add_argument("--ecu-binding", metavar="BIND.toml", help="the FMU's variable for each port, with scale, offset, "
                                                              "limits and safe defaults (default: each port the "
                                                              "variable of its name, the default interface's limits)")
    p.add_argument("--frame-ms", type=POSITIVE, help="with --ecu-fmu or --model-fmu: the communication step [ms], a "
                                                     "whole number of 0.5 ms steps (default: the model FMU's step, "
                                                     "else 10)")
    p.add_argument("--model-fmu", metavar="PLANT.fmu", help="the HEV model for approval as an FMU (FMI 2.0 "
                                                             "co-simulation) in place of hdhils's own, driven by the "
                                                             "driver model and the ECU once per frame (docs/fmi.md)")
    p.add_argument("--model-binding", metavar="BIND.toml", help="the plant FMU's variable for each port, its initial-"
                                                                "SOC parameter and parameters set from the vehicle's "
                                                                "(default: each port the variable of its name)")


def add_bus_options(p, required: bool) -> None:
    p.add_argument("--can-interface", metavar="NAME", required=required,
                   help="python-can's interface: socketcan, pcan, vector, kvaser, remote, virtual, ...")
    p.add_argument("--channel", metavar="CH", required=required, help="the interface's channel (can0, PCAN_USBBUS1, "
                                                                      "ws://127.0.0.1:54701/, ...)")
    p.add_argument("--bitrate", type=COUNT, metavar="B", help="the bus's bit rate [bit/s]")
    p.add_argument("--can-option", action="append", metavar="KEY=VALUE",
                   help="a further keyword of the python-can interface (repeatable), e.g. app_name=CANalyzer")
    p.add_argument("--can-config", metavar="FILE|env",
                   help="with --can-interface: the bus's further settings from a python-can configuration file (its "
                        "[default] section), or 'env' for python-can's own search (CAN_CONFIG, ~/.canrc, can.ini); "
                        "by default the bus is configured by the command line alone")


# --interface of hil, ecu-emulator and the procedures' HIL runs (hdhils.hil.interface.interface_for)
INTERFACE_HELP = ("the interface conversion model: a TOML file, or hdhils's own, 'default' (11-bit identifiers; the "
                  "default) or 'default-j1939' (J1939's 29-bit ones); hdhils hil --print-default-interface parallel "
                  "[--j1939] prints them")


def add_hil_run_options(p) -> None:
    """A procedure's options for its runs on the HILS loop (``--ecu emulator|can``, :mod:`hdhils.hil.runs`)."""
    add_bus_options(p, required=False)
    p.add_argument("--interface", metavar="IFACE.toml", help="with --ecu emulator|can: " + INTERFACE_HELP)
    p.add_argument("--lockstep", action="store_true", help="with --ecu emulator|can: frame by frame as fast as the "
                                                           "ECU answers (no wall clock)")
    p.add_argument("--wait-for-ecu", type=NON_NEGATIVE, metavar="S",
                   help=f"with --ecu emulator|can: wait this long for the ECU's first answer of each run (default "
                        f"{WAIT_FOR_ECU_S:g} s, {WAIT_FOR_EMULATOR_S:g} s for the emulator); a run without one is made "
                        "once more")
    p.add_argument("--ecu-settle-s", type=NON_NEGATIVE, default=1.0, metavar="S",
                   help="with --ecu emulator|can: the time the ECU is given to restart between runs (default 1)")
    p.add_argument("--overrun-limit", type=number(0, integer=True), default=0, metavar="N",
                   help="with --ecu emulator|can in real time: a run with more overruns is invalid (default 0)")
    p.add_argument("--max-jitter-ms", type=POSITIVE, default=1.0, metavar="MS",
                   help="with --ecu emulator|can in real time: a run with a frame started later is invalid (default 1)")
    p.add_argument("--resume", action="store_true", help="with --ecu emulator|can and --report DIR: keep the finished "
                                                         "runs of an interrupted procedure (DIR/runs/) and go on from "
                                                         "the first unfinished one")


def add_json_option(p, what: str) -> None:
    """``--json OUT.json`` of a command that shows something: the file, as every command's ``--json``
    takes, or ``-`` for stdout in place of the text (:func:`show_json`)."""
    p.add_argument("--json", metavar="OUT.json", help=f"write {what} as JSON to OUT.json ('-': to stdout, in place "
                                                      "of the text)")


def json_file(args) -> str | None:
    """The file of ``--json`` to check before the work (None: not given, or stdout)."""
    return None if args.json in (None, "-") else args.json


def show_json(args, doc) -> bool:
    """``doc`` as ``--json`` asks: True when it took stdout (the command prints nothing else)."""
    import json

    from hdhils.fileio import write_files_atomically

    text = json.dumps(doc, indent=1, ensure_ascii=False) + "\n"
    if args.json == "-":
        print(text, end="")
        return True
    if args.json:
        write_files_atomically({Path(args.json): text})
    return False


def check_ecu(ps, ecu: str | None) -> None:
    """The set's ECU switch (Ch.1 §7: 0 the reference ECU model for SILS, 1 the actual ECU): the
    offline runs are made with the reference ECU model; a set that selects the actual ECU runs only
    when ``--ecu reference`` says so; the actual ECU is run against the model by ``hdhils hil``
    (Ch.1 §3-4)."""
    if ecu is None and int(ps["ECU"]) == 1:
        raise HdhilsError(f"{ps.source}: ECU = 1 selects the actual ECU (Ch.1 §7), which 'hdhils hil' runs against "
                          "the model over CAN (Ch.1 §3-4); run the reference ECU model for SILS with --ecu reference")


def fitted_constants(args, ps) -> dict | None:
    """The constants file of ``--fitted-constants``, read and checked against ``ps``'s ECU."""
    from hdhils.control.ecu_constants import read_constants

    return read_constants(args.fitted_constants, ps) if args.fitted_constants else None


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


def input_files(*names) -> list[Path]:
    """The files among ``names`` (None, and embedded names such as 'parallel' or 'je05', skipped)."""
    return [Path(n) for n in names if n is not None and Path(n).is_file()]


def implausible(ps) -> list[str]:
    """The set's physically impossible maps (hdhils.params.plausibility)."""
    from hdhils.params.plausibility import conversion_warnings

    return conversion_warnings(ps)


def warn(lines) -> None:
    for line in lines:
        print(f"hdhils: warning: {line}", file=sys.stderr)


def frame_seconds(frame_ms: float, log_rate_hz: float = 10.0) -> float:
    """``--frame-ms`` in seconds: a whole number of the models' 0.5 ms steps, and of frames in a
    log interval (a run with an ECU outside the model logs every frame, keeping every n-th)."""
    from hdhils.sim.trace import external_log_every

    frame_s = frame_ms / 1000.0
    if abs(frame_s / MODEL_STEP_S - round(frame_s / MODEL_STEP_S)) > 1e-6:
        raise HdhilsError(f"--frame-ms: expected a whole number of 0.5 ms steps, found {frame_ms:g}")
    try:
        external_log_every(frame_s, log_rate_hz)
    except HdhilsError:
        raise HdhilsError(f"--frame-ms: expected a frame that divides the log's {1000.0 / log_rate_hz:g} ms "
                          f"({log_rate_hz:g} Hz), found {frame_ms:g}") from None
    return frame_s
