"""An ECU as an FMU (FMI 2.0 or 3.0 co-simulation, loaded with FMPy) in place of the reference ECU model,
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

import math
from pathlib import Path

from hdhils.errors import HdhilsError
from hdhils.fmi.instance import LOADED, Instance, fmu_description, fmu_identity, is_real  # noqa: F401 (its API)

IN, OUT = "fmu inputs", "fmu outputs"  # the binding's two "messages"
DOSTEP_FAILED = "FMU doStep failed"


def load_binding(path: Path | None, model: str, md, fmu_path: Path):
    """The binding (an :class:`hdhils.hil.interface.Interface` whose messages are the FMU's inputs
    and outputs): the TOML ``path``, or by default each port of hdhils's default interface bound to
    the FMU variable of its name, with that interface's limits and safe defaults."""
    from hdhils.fmi import binding_document
    from hdhils.hil.interface import default_interface, parse_interface

    variables = {v.name: v for v in md.modelVariables}
    signals = {name: IN for name, v in variables.items() if v.causality == "input" and is_real(v)}
    signals.update({name: OUT for name, v in variables.items() if v.causality == "output" and is_real(v)})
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
        doc = binding_document(path, model)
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
        from hdhils.hil.interface import CommandState

        self.path, self.interface, self.frame_s = Path(path), interface, frame_s
        self.state = CommandState(interface, started_s=start_s)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [self.vr[b.signal] for b in interface.to_ecu]
        self.outputs = [b.signal for b in interface.from_ecu]
        self.output_vr = [self.vr[name] for name in self.outputs]
        self.instance = Instance(self.path, md, "ecu", start_s)
        self.frames, self.failed = 0, None

    def __call__(self, t: float, values: dict) -> dict:
        from hdhils.hil.loop import with_firing

        if self.failed is None:
            try:
                self.instance.set_real(self.inputs, [b.bus_value(values[b.port]) for b in self.interface.to_ecu])
                self.instance.do_step(t, self.frame_s)
                out = self.instance.get_real(self.output_vr)
            except Exception as e:  # FMPy raises FMICallException for a status other than OK
                self.failed = f"{DOSTEP_FAILED} at {t:.3f} s: {self.instance.reason(e)}"
                self.state.fault = self.failed
            else:
                self.state.received[OUT] = (t, {name: float(v) if math.isfinite(v) else math.nan
                                                for name, v in zip(self.outputs, out)})
        self.frames += 1
        return with_firing(self.state.commands(t))

    def close(self) -> None:
        self.instance.close()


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
