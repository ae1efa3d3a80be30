"""Simulation: the signal interface of the HEV models (Ch.1 §9) and their closed-loop runs."""


def simulator(model: str):
    """The closed-loop ``simulate`` of a model: :func:`hdhils.sim.parallel_sils.simulate` or
    :func:`hdhils.sim.series_sils.simulate` (imported on demand)."""
    if model == "parallel":
        from hdhils.sim.parallel_sils import simulate
    elif model == "series":
        from hdhils.sim.series_sils import simulate
    else:
        raise ValueError(f"no closed-loop simulation for a {model!r} model")
    return simulate


def warm_up(ps) -> None:
    """Compile the closed loop of ``ps``'s model in this process, or load it from the cache, with
    2 s at standstill: processes forked after it have it ready (one compile, not one in each)."""
    import numpy as np

    simulator(ps.model)(ps, np.arange(3.0), np.zeros(3))


def drive(model: str, ps, commands, simulate=None, **options):
    """Run a model on dot-sequential driver commands (:mod:`hdhils.control.pedals`) in place of the
    driver model, on the commands' time base and gradient; ``options`` as for ``simulate``
    (``simulate``: another model's, :class:`hdhils.fmi.plant.PlantFmuSimulate`)."""
    import numpy as np

    return (simulate or simulator(model))(ps, commands.time_s, np.zeros_like(commands.time_s), grade_pct=commands.grade_pct,
                            driver_commands=commands, **options)


def pedal_scales_n(ps) -> tuple[float, float]:
    """(accelerator 100 %, brake 100 %) of dot-sequential commands (:mod:`hdhils.control.pedals`)
    as forces at the tyres [N] for the vehicle ``ps``: a driver's demand turned into pedal positions
    by them drives the model as the driver model did."""
    if ps.model == "parallel":
        from hdhils.sim.parallel_sils import pedal_scales_n as scales
    else:
        from hdhils.sim.series_sils import pedal_scales_n as scales
    return scales(ps)
