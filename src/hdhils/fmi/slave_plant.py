"""hdhils's HEV model for approval (Kokujikan No. 281, Ch.1 section 6) as an FMI 2.0 co-simulation
slave (FMI 3.0 with ``--fmi 3``), built by ``hdhils export-fmu --part plant`` with pythonfmu
(pythonfmu3): its inputs are the model's inputs an ECU commands (Table 2 / 3 names) and the road
gradient, its outputs the model's state (hdhils.sim.frame_plant), once per communication step,
which must be the frame it was built for; the compiled loop steps 0.5 ms at a time inside it. The
parameter ``initial_soc_pct`` sets the initial SOC, ``hdhils_parameters`` (a String: a parameter
file's TOML, empty for the FMU's own) the vehicle's parameter set. The set it was built with and the
ports are the FMU's resources; the code is hdhils's, which the Python that runs the FMU must have
installed."""
import json
from pathlib import Path

from hdhils.fmi.slave_api import register_ports, register_time, slave_api

FMI = 2  # hdhils.fmi.export writes 3 here for an FMI 3.0 build (pythonfmu3)
API = slave_api(FMI)
# the base class (pythonfmu's or pythonfmu3's), by the name pythonfmu3's builder looks for in the class line
Fmi3Slave = API.Slave
Causality, DefaultExperiment, Real = API.Causality, API.DefaultExperiment, API.Real
Status, String, Variability = API.Status, API.String, API.Variability


class HdhilsPlant(Fmi3Slave):
    author = "hdhils"
    description = "hdhils HEV model for approval (Kokujikan No. 281, Ch.1 section 6)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._meta = json.loads((Path(self.resources) / "hdhils_plant.json").read_text(encoding="utf-8"))
        self._plant = None
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=self._meta["frame_s"])
        register_time(self, FMI)
        self.initial_soc_pct = float(self._meta["initial_soc_pct"])
        self.register_variable(Real("initial_soc_pct", causality=Causality.parameter,
                                    variability=Variability.fixed))
        self.hdhils_parameters = ""
        self.register_variable(String("hdhils_parameters", causality=Causality.parameter,
                                      variability=Variability.fixed))
        register_ports(self, API, self._meta)

    def exit_initialization_mode(self):
        from hdhils.params import load
        from hdhils.sim.frame_plant import FramePlant

        ps = load(str(Path(self.resources) / "vehicle.toml"))
        if self.hdhils_parameters:  # the run's parameter set in place of the one the FMU was built with
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                given = Path(tmp) / "vehicle.toml"
                given.write_text(self.hdhils_parameters, encoding="utf-8")
                ps = load(str(given))
            if ps.model != self._meta["model"]:
                raise ValueError(f"hdhils_parameters: a {ps.model} parameter set; this FMU is the "
                                 f"{self._meta['model']} model")
        self._plant = FramePlant(ps, self._meta["frame_s"], float(self.initial_soc_pct))
        self._set_outputs()

    def _set_outputs(self):
        for port, value in self._plant.outputs().items():
            setattr(self, port, value)

    def do_step(self, current_time, step_size):
        if abs(step_size - self._meta["frame_s"]) > 1e-9:
            self.log(f"step {step_size} s: this FMU steps by its frame, {self._meta['frame_s']} s", Status.error)
            return False
        try:
            self._plant.step(current_time, {port: float(getattr(self, variable))
                                            for variable, port in self._meta["inputs"].items()})
        except Exception as e:  # a failed step (hdhils.errors.HdhilsError: the time and the component)
            self.log(str(e), Status.error)
            return False
        self._set_outputs()
        return True
