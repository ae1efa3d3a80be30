"""The names the FMU slaves of ``hdhils export-fmu`` (:mod:`hdhils.fmi.slave_ecu`,
:mod:`hdhils.fmi.slave_plant`) are written with: pythonfmu's for an FMI 2.0 build, pythonfmu3's for
FMI 3.0, where a real number is ``Float64`` and the independent variable ``time`` is required."""
from types import SimpleNamespace


def slave_api(fmi: int) -> SimpleNamespace:
    """``Slave``, ``Causality``, ``Variability``, ``Status``, ``Real``, ``String`` and
    ``DefaultExperiment`` of the FMI version ``fmi`` (2 or 3)."""
    if fmi == 3:
        import pythonfmu3 as p

        return SimpleNamespace(Slave=p.Fmi3Slave, Causality=p.Fmi3Causality, Variability=p.Fmi3Variability,
                               Status=p.Fmi3Status, Real=p.Float64, String=p.String,
                               DefaultExperiment=p.DefaultExperiment)
    import pythonfmu as p
    from pythonfmu.default_experiment import DefaultExperiment
    from pythonfmu.enums import Fmi2Status

    return SimpleNamespace(Slave=p.Fmi2Slave, Causality=p.Fmi2Causality, Variability=p.Fmi2Variability,
                           Status=Fmi2Status, Real=p.Real, String=p.String, DefaultExperiment=DefaultExperiment)


def register_ports(slave, api, meta: dict) -> None:
    """The slave's inputs (``meta["inputs"]``: variable -> port) and outputs (``meta["outputs"]``,
    by port) as Real variables, each 0 until set."""
    for variable in meta["inputs"]:
        setattr(slave, variable, 0.0)
        slave.register_variable(api.Real(variable, causality=api.Causality.input))
    for port in meta["outputs"]:
        setattr(slave, port, 0.0)
        slave.register_variable(api.Real(port, causality=api.Causality.output))


def register_time(slave, fmi: int) -> None:
    """FMI 3.0's independent variable, ``time`` (FMI 2.0 does without)."""
    if fmi == 3:
        api = slave_api(3)
        slave.time = 0.0
        slave.register_variable(api.Real("time", causality=api.Causality.independent,
                                         variability=api.Variability.continuous))
