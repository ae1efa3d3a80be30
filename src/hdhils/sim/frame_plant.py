"""hdhils's HEV model for approval (Ch.1 §6) alone, stepped one communication step (frame) at a
time: what the plant FMU of ``hdhils export-fmu --part plant`` runs (:mod:`hdhils.fmi.slave_plant`).

Its inputs are the model's inputs of Table 2 / 3 that an ECU commands frame by frame (the firing as
``IG_In`` / ``Keyon_In`` and ``Fuel_cut``) and the road gradient ``koubai`` [%]; its outputs the
logged channels of the closed loop (Table 2 / 3 outputs among them) less the driver model's, and
what an ECU outside the model reads besides (:data:`EXTRA_OUTPUTS`). The same compiled loop as the
SILS and HILS runs steps 0.5 ms at a time inside each frame with the commands held, as in a HILS
run with an ECU outside the model (:mod:`hdhils.hil.loop`); the driver model is outside it.
"""
from __future__ import annotations

import numpy as np

from hdhils.sim.trace import Trace

# the driver model's channels of the closed loop, which a plant without it does not have
DRIVER_CHANNELS = ("driver_force_N", "v_ref_kmh", "full_demand")
# what the plant gives besides its logged channels: the drive shaft's twist rate (the reference ECUs'
# active damping), the charge out of the storage since the start [Ah] and its time at a limit [s]
EXTRA_OUTPUTS = ("twist_rate_rad_s", "delta_ah", "storage_limited_s")
GRADIENT = "koubai"  # Table 2 / 3's road gradient input [%]


def _model(model: str):
    if model == "parallel":
        from hdhils.sim import parallel_sils as module
    else:
        from hdhils.sim import series_sils as module
    return module


def plant_ports(model: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(inputs, outputs) of the frame plant by port."""
    module = _model(model)
    inputs = module.FRAME_INPUTS + (GRADIENT,)
    outputs = tuple(c for c in module.CHANNELS if c not in DRIVER_CHANNELS) + \
        (module.P.DERIVED if model == "parallel" else ()) + EXTRA_OUTPUTS
    return inputs, outputs


class FramePlant:
    """``ps``'s model at rest from ``soc_pct`` (its default initial SOC if None); ``outputs()`` by
    port at the current frame's start, ``step(t0, inputs)`` advances one frame of ``frame_s``."""

    def __init__(self, ps, frame_s: float, soc_pct: float | None = None):
        from hdhils.errors import HdhilsError

        self.model, self.module = ps.model, _model(ps.model)
        m = self.module
        self.plant = m.P.compile_parallel(ps) if ps.model == "parallel" else m.S.compile_series(ps)
        dt = self.plant.drive.dt
        self.steps = int(round(frame_s / dt))
        if self.steps < 1 or abs(self.steps * dt - frame_s) > 1e-9:
            raise HdhilsError(f"frame {frame_s * 1000:g} ms: expected a whole number of {dt * 1000:g} ms steps")
        self.ps, self.dt, self.frame_s = ps, dt, frame_s
        # no reference speed (the driver model is outside) and the gradient set frame by frame: a trace
        # of two samples that the loop holds beyond its end, logged once a frame
        self.trace = Trace(np.array([0.0, 1.0]), np.zeros(2), np.zeros(2), 1.0, self.steps, 0)
        self.loop = m.ClosedLoop(ps, self.plant, self.trace, soc_pct=soc_pct, external=True)
        self.log = np.zeros((2, len(m.CHANNELS)))
        self.loop.initial_row(self.log[0])
        self.inputs, self.output_ports = plant_ports(ps.model)

    def outputs(self) -> dict:
        """The plant's outputs by port at the current frame's start."""
        from hdhils.plant.driveline import AH_OUT, STORAGE_LIMITED_S

        values = self.loop.values(self.log[0])
        if self.model == "parallel":
            values.update({k: float(v) for k, v in self.module.P.derived_outputs(
                self.ps, {k: np.array(values[k]) for k in ("Ne_rpm_Out", "Ni_rpm", "Motor_Tq")}).items()})
        values["delta_ah"], values["storage_limited_s"] = float(self.loop.x[AH_OUT]), \
            float(self.loop.x[STORAGE_LIMITED_S])
        return {port: values[port] for port in self.output_ports}

    def step(self, t0: float, inputs: dict) -> None:
        """One frame from ``t0`` with the commands ``inputs`` (by :func:`plant_ports`' inputs) held;
        a failed step raises :class:`hdhils.errors.HdhilsError` naming the time and the component."""
        from hdhils.hil.loop import with_firing

        commands = with_firing(dict(inputs))
        self.loop.io[:] = [float(commands[port]) for port in self.module.COMMAND_PORTS]
        self.trace.grade_pct[:] = float(inputs[GRADIENT])
        pos, status, did = self.loop.advance(t0, self.steps, self.log, 1)
        check = self.module.P.check_status if self.model == "parallel" else self.module.S.check_status
        check(status, t0 + did * self.dt)
        self.log[0] = self.log[1]
