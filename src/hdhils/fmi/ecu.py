"""An ECU as an FMU (FMI 2.0 co-simulation, loaded with FMPy) in place of the reference ECU model,
through the interface conversion model of Ch.1 §9: a binding names an FMU variable for each port
(``variable`` where a CAN interface names a ``signal``), with the same scale, offset, limits and safe
defaults, and the same fail release (:class:`hdhils.hil.interface.CommandState`).

Every frame (``frame_s``, 10 ms by default) the model's state at the frame's start is set on the
FMU's inputs, the FMU steps over the frame (``doStep(t, frame)``), and its outputs, after the
binding's level tuning and limits, drive the model over that frame: the ECU's answer acts in the
frame it answers, as in a lock-step HILS run. An output that is NaN or beyond its limits is
released to its safe default; a failing ``doStep`` releases every command for the rest of the run
("FMU doStep failed", its message in the event); any release makes the run invalid.
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

from hdhils.errors import HdhilsError
from hdhils.fmi import need_fmi_extra

IN, OUT = "fmu inputs", "fmu outputs"  # the binding's two "messages"
# FMUs this process has loaded (their number): a command that loaded one ends without the
# interpreter's teardown (hdhils.cli.main): a pythonfmu FMU's library, loaded into this
# interpreter, aborted the process at its exit in about 2 of 10 runs ("corrupted double-linked
# list"), whether or not it had been unloaded
LOADED = [0]
DOSTEP_FAILED = "FMU doStep failed"


def fmu_description(path: Path):
    """FMPy's model description of a co-simulation FMU, or a one-line error naming the file."""
    need_fmi_extra("fmpy")
    from fmpy import read_model_description

    path = Path(path)
    if not path.is_file():
        raise HdhilsError(f"{path}: cannot read (No such file or directory)")
    try:
        md = read_model_description(str(path))
    except Exception as e:  # FMPy's own errors for a file that is not an FMU
        raise HdhilsError(f"{path}: expected an FMU (FMI 2.0 co-simulation), {str(e).splitlines()[0]}") from None
    if md.coSimulation is None:
        raise HdhilsError(f"{path}: an FMU without co-simulation (FMI {md.fmiVersion} model exchange only); "
                          "expected co-simulation")
    if md.fmiVersion != "2.0":
        raise HdhilsError(f"{path}: an FMI {md.fmiVersion} FMU; this version runs FMI 2.0 co-simulation")
    return md


def fmu_identity(path: Path, md) -> dict:
    """What names an FMU in a run's provenance: its file's hash, modelIdentifier, GUID, FMI version."""
    return {"file": str(path), "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
            "modelIdentifier": md.coSimulation.modelIdentifier, "guid": md.guid, "fmiVersion": md.fmiVersion}


def load_binding(path: Path | None, model: str, md, fmu_path: Path):
    """The binding (an :class:`hdhils.hil.interface.Interface` whose messages are the FMU's inputs
    and outputs): the TOML ``path``, or by default each port of hdhils's default interface bound to
    the FMU variable of its name, with that interface's limits and safe defaults."""
    import tomllib

    from hdhils.fileio import read_text
    from hdhils.hil.interface import default_interface, parse_interface

    variables = {v.name: v for v in md.modelVariables}
    signals = {name: IN for name, v in variables.items() if v.causality == "input" and v.type == "Real"}
    signals.update({name: OUT for name, v in variables.items() if v.causality == "output" and v.type == "Real"})
    if path is None:
        from hdhils.fmi.export import INPUT_SUFFIX

        default = default_interface(model)
        named = lambda port: port if signals.get(port) == IN or port + INPUT_SUFFIX not in signals \
            else port + INPUT_SUFFIX  # noqa: E731
        doc = {"model": model,
               "to_ecu": [{"port": b.port, "signal": named(b.port)} for b in default.to_ecu],
               "from_ecu": [{"port": b.port, "signal": b.port, "min": b.minimum, "max": b.maximum,
                             "default": b.default, "initial": b.initial} for b in default.from_ecu]}
        source = f"the default binding of the {model} model to {fmu_path.name} (each port the FMU variable of its name)"
    else:
        try:
            doc = tomllib.loads(read_text(path, "TOML"))
        except tomllib.TOMLDecodeError as e:
            raise HdhilsError(f"{path}: expected TOML, {e}") from None
        if doc.get("model") != model:
            raise HdhilsError(f"{path}: model: expected {model!r} (the vehicle's), found {doc.get('model')!r}")
        for direction in ("to_ecu", "from_ecu"):
            for entry in doc.get(direction) or []:
                entry["signal"] = entry.pop("variable", entry.get("signal"))
        source = str(path)
    return parse_interface(doc, source, None, signals=signals, where_signals=f"the FMU {fmu_path.name}'s Real "
                                                                               "inputs and outputs",
                           directions={"to_ecu": IN, "from_ecu": OUT})


class FmuEcu:
    """The ECU side of a run (``simulate(..., external_ecu=FmuEcu(...), frame_s=...)``): called at
    every frame's start with the time and the state by port, gives the commands (see the module)."""

    def __init__(self, path, interface, md, *, frame_s: float, start_s: float = 0.0):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        from hdhils.hil.interface import CommandState

        self.path, self.interface, self.frame_s = Path(path), interface, frame_s
        self.state = CommandState(interface, started_s=start_s)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [self.vr[b.signal] for b in interface.to_ecu]
        self.outputs = [b.signal for b in interface.from_ecu]
        self.output_vr = [self.vr[name] for name in self.outputs]
        self.unzipped = extract(str(self.path))
        LOADED[0] += 1
        try:
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipped,
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ecu")
            self.fmu.instantiate()
            self.fmu.setupExperiment(startTime=start_s)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
        except Exception as e:  # a missing platform binary, an FMU that will not instantiate
            self.close()
            raise HdhilsError(f"{self.path}: the FMU does not start: {str(e).splitlines()[0] if str(e) else e}") \
                from None
        self.frames, self.failed = 0, None

    def __call__(self, t: float, values: dict) -> dict:
        from hdhils.hil.loop import with_firing

        if self.failed is None:
            try:
                self.fmu.setReal(self.inputs, [b.bus_value(values[b.port]) for b in self.interface.to_ecu])
                self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=self.frame_s)
                out = self.fmu.getReal(self.output_vr)
            except Exception as e:  # FMPy raises FMICallException for a status other than OK
                self.failed = f"{DOSTEP_FAILED} at {t:.3f} s: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
                self.state.fault = self.failed
            else:
                self.state.received[OUT] = (t, {name: float(v) if math.isfinite(v) else math.nan
                                                for name, v in zip(self.outputs, out)})
        self.frames += 1
        return with_firing(self.state.commands(t))

    def close(self) -> None:
        import shutil

        if getattr(self, "fmu", None) is not None:
            try:
                self.fmu.terminate()
                # the instance freed, its shared library left loaded (FMPy's freeInstance also unloads
                # it): a pythonfmu FMU's library runs inside this interpreter, and unloading it
                # aborted the process at its exit in 2 of 10 runs ("corrupted double-linked list")
                self.fmu.fmi2FreeInstance(self.fmu.component)
            except Exception:  # an FMU that failed may refuse to terminate: its instance goes with the process
                pass
            self.fmu = None
        shutil.rmtree(self.unzipped, ignore_errors=True)


class FmuSimulate:
    """A model's ``simulate`` with an ECU FMU: every run a fresh instance of the FMU (each run a
    procedure makes, each SOC-search iteration, starts the ECU anew, as a rig restarts it), the run
    returned with the released commands' events (``Run.ecu_events``). Holds only paths and numbers,
    so that the procedures' worker processes can each make their instances."""

    def __init__(self, simulate, path, binding, model: str, frame_s: float):
        self.simulate, self.path, self.binding, self.model, self.frame_s = simulate, Path(path), binding, model, frame_s

    def __call__(self, ps, time_s, speed_kmh, **options):
        import dataclasses

        md = fmu_description(self.path)
        side = FmuEcu(self.path, load_binding(self.binding, self.model, md, self.path), md, frame_s=self.frame_s,
                      start_s=float(time_s[0]))
        try:
            run = self.simulate(ps, time_s, speed_kmh, external_ecu=side, frame_s=self.frame_s, **options)
        finally:
            side.close()
        return dataclasses.replace(run, ecu_events=tuple(side.state.events))
