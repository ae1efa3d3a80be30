"""hdhils's reference ECU model for SILS (Kokujikan No. 281, Ch.1 §7) as an FMI 2.0 co-simulation
slave (FMI 3.0 with ``--fmi 3``), built by ``hdhils export-fmu --part ecu`` with pythonfmu
(pythonfmu3): its inputs are the model's state by the ports of the default interface (Table 2 / 3
names and the driver's), its outputs the commands, once per communication step, which must be the
frame it was built for. The vehicle's parameter set and the ports are the FMU's resources; the code
is hdhils's, which the Python that runs the FMU must have installed (the same version: its
resources name it)."""
import json
from pathlib import Path

from hdhils.fmi.slave_api import register_ports, register_time, slave_api

FMI = 2  # hdhils.fmi.export writes 3 here for an FMI 3.0 build (pythonfmu3)
API = slave_api(FMI)
# the base class (pythonfmu's or pythonfmu3's), by the name pythonfmu3's builder looks for in the class line
Fmi3Slave = API.Slave


class HdhilsReferenceEcu(Fmi3Slave):
    author = "hdhils"
    description = "hdhils reference ECU model for SILS (Kokujikan No. 281, Ch.1 section 7)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._meta = json.loads((Path(self.resources) / "hdhils_ecu.json").read_text(encoding="utf-8"))
        self._ecu = None
        register_time(self, FMI)
        register_ports(self, API, self._meta)

    def do_step(self, current_time, step_size):
        if abs(step_size - self._meta["frame_s"]) > 1e-9:
            return False  # the ECU's timers advance by the frame it was built for
        if self._ecu is None:
            from hdhils.hil.emulator import reference_ecu
            from hdhils.params import load

            ps = load(str(Path(self.resources) / "vehicle.toml"))
            self._ecu = reference_ecu(ps, self._meta["frame_s"])
        inputs = self._meta["inputs"].items()  # variable -> port
        commands = self._ecu.step({port: float(getattr(self, variable)) for variable, port in inputs})
        for port in self._meta["outputs"]:
            setattr(self, port, float(commands[port]))
        return True
