"""The HEV model for approval as an FMU (FMI 2.0 or 3.0 co-simulation, loaded with FMPy) in place of
hdhils's own (``--model-fmu``): the official model library exported from Simulink, a maker's
changed library, or hdhils's own plant exported by ``hdhils export-fmu --part plant``.

hdhils drives it frame by frame as a HILS drives its model (Ch.1 §3-4): at every frame's start
the FMU's outputs give the model's state by port; hdhils's driver model (Ch.1 §5) turns the
reference speed and the vehicle speed into its demand, given to the ECU as pedal positions; the
ECU (hdhils's reference ECU model for SILS, Ch.1 §7, stepped once a frame; or an ECU FMU) answers
with its commands, which are set on the FMU's inputs with the road gradient; the FMU steps over the
frame. The binding names the FMU variable of every port, with the level tuning of Ch.1 §9 (model
value = scale x FMU value + offset), the FMU parameter that sets the initial SOC, and FMU parameters
set from the vehicle's parameter file (which also gives the driver model, the ECU and the
procedures their vehicle data). The run's channels are the bound outputs by port, the driver's
demand and reference speed besides, so that the procedures and ``check`` take it like any run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.fmi.instance import Instance, fmu_description, is_real

INITIAL_SOC = "initial_soc_pct"  # hdhils's plant FMU's parameter, and the binding's key naming the FMU's
# hdhils's plant FMU's String parameter that takes the run's parameter set (TOML), and the binding's key
PARAMETER_SET = "hdhils_parameters"


@dataclass(frozen=True)
class PlantBinding:
    """The FMU variable of each port (``inputs``, ``outputs``: (port, variable, scale, offset)),
    the parameter that sets the initial SOC (or None), ``parameters`` (variable -> the vehicle
    parameter's name) and the String parameter that takes the whole parameter set (or None)."""

    model: str
    source: str
    inputs: tuple
    outputs: tuple
    initial_soc: str | None
    parameters: dict
    parameter_set: str | None


def required_outputs(model: str) -> tuple[str, ...]:
    """The ports a plant FMU must give: what the reference ECU reads, and the procedures' channels
    (vehicle speed, engine speed and torque, the storage's current and SOC)."""
    from hdhils.hil.emulator import ParallelEcu, SeriesEcu
    from hdhils.procedures.fuel_economy import CHANNELS

    names = CHANNELS[model]
    reads = (ParallelEcu if model == "parallel" else SeriesEcu).READS
    return tuple(dict.fromkeys(reads + (names.speed, names.engine_speed, names.engine_torque, "RESS_Current",
                                        "RESS_SOC")))


def load_plant_binding(path: Path | None, ps, md, fmu_path: Path) -> PlantBinding:
    """The binding of the plant FMU ``md`` (docs/fmi.md): the TOML ``path``, or by default each port
    of hdhils's plant bound to the FMU variable of its name (an input that is an output too with
    ``_in``). A variable the FMU does not have, of the wrong causality or not Real, a port that is
    not the model's, an unbound model input or required output: one line naming the file and entry."""
    from hdhils.fmi import binding_document
    from hdhils.fmi.export import input_variable
    from hdhils.sim.frame_plant import GRADIENT, plant_ports

    model = ps.model
    variables = {v.name: v for v in md.modelVariables}
    in_ports, out_ports = plant_ports(model)
    if path is None:
        source = f"the default binding of the {model} model to {fmu_path.name} (each port the FMU variable of its name)"
        doc = {"model": model, "input": [{"port": p, "variable": input_variable(p, out_ports)} for p in in_ports
                                         if input_variable(p, out_ports) in variables],
               "output": [{"port": p, "variable": p} for p in out_ports if p in variables]}
        for key in (INITIAL_SOC, PARAMETER_SET):
            if key in variables:
                doc[key] = key
    else:
        source = str(path)
        doc = binding_document(path, model)

    def variable(where: str, name, causality: str):
        v = variables.get(name)
        if v is None:
            raise HdhilsError(f"{where}: variable {name!r} is not in the FMU {fmu_path.name}")
        if v.causality != causality or not is_real(v):
            raise HdhilsError(f"{where}: variable {name!r} of {fmu_path.name} is {v.causality} {v.type}; expected "
                              f"a real-number {causality} (Real, Float64)")
        return name

    def entries(key: str, ports, causality: str):
        out = []
        for k, entry in enumerate(doc.get(key) or []):
            where = f"{source}: {key}[{k}]"
            port = entry.get("port")
            if port not in ports:
                raise HdhilsError(f"{where}: port {port!r} is not an {key} of the {model} model's plant "
                                  f"(expected one of {', '.join(ports)})")
            scale, offset = entry.get("scale", 1.0), entry.get("offset", 0.0)
            for name, value in (("scale", scale), ("offset", offset)):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise HdhilsError(f"{where}: {name}: expected a number, found {value!r}")
            if scale == 0:
                raise HdhilsError(f"{where}: scale: expected a number other than 0, found 0")
            out.append((port, variable(where, entry.get("variable"), causality), float(scale), float(offset)))
        return tuple(out)

    inputs, outputs = entries("input", in_ports, "input"), entries("output", out_ports, "output")
    soc = doc.get(INITIAL_SOC)
    if soc is not None:
        _parameter(f"{source}: {INITIAL_SOC}", variables, soc, fmu_path)
    whole = doc.get(PARAMETER_SET)
    if whole is not None:
        _parameter(f"{source}: {PARAMETER_SET}", variables, whole, fmu_path, "String")
    parameters = {}
    for name, key in (doc.get("parameters") or {}).items():
        where = f"{source}: parameters.{name}"
        _parameter(where, variables, name, fmu_path)
        if key not in ps:
            raise HdhilsError(f"{where}: {key!r} is not a parameter of the {model} model (hdhils params)")
        if np.ndim(ps[key]) != 0:
            raise HdhilsError(f"{where}: {key!r} is a table; expected a parameter that is a number")
        parameters[name] = key
    unbound = [p for p in in_ports if p not in {b[0] for b in inputs} and p != GRADIENT]
    unbound += [p for p in required_outputs(model) if p not in {b[0] for b in outputs}]
    if unbound:
        raise HdhilsError(f"{source}: no FMU variable bound for {', '.join(unbound)} (the {model} model's inputs and "
                          "the outputs the ECU and the procedures read; hdhils fmu-info FMU --binding-template MODEL "
                          "--part plant)")
    return PlantBinding(model, source, inputs, outputs, soc, parameters, whole)


def _parameter(where: str, variables: dict, name, fmu_path: Path, kind: str = "Real") -> None:
    v = variables.get(name)
    if v is None or v.causality != "parameter" or not (is_real(v) if kind == "Real" else v.type == kind):
        raise HdhilsError(f"{where}: {name!r} is not a {kind} parameter of the FMU {fmu_path.name}")


class FmuPlant:
    """A started instance of the plant FMU: ``outputs()`` by port (model values), ``step(t, inputs)``
    one frame with the inputs by port. A failing ``doStep`` raises an error with the time and the
    FMU's own message."""

    def __init__(self, path: Path, md, binding: PlantBinding, ps, *, frame_s: float, soc_pct: float | None,
                 start_s: float = 0.0):
        from hdhils.params import dumps_toml

        self.path, self.binding, self.frame_s = Path(path), binding, frame_s
        vr = {v.name: v.valueReference for v in md.modelVariables}
        parameters = {vr[name]: float(ps[key]) for name, key in binding.parameters.items()}
        if soc_pct is not None:
            if binding.initial_soc is None:
                raise HdhilsError(f"{binding.source}: {INITIAL_SOC}: the run sets the initial SOC ({soc_pct:g} %); "
                                  f"name the FMU parameter that sets it")
            parameters[vr[binding.initial_soc]] = float(soc_pct)
        strings = {} if binding.parameter_set is None else {vr[binding.parameter_set]: dumps_toml(ps)}
        self.in_vr = [vr[b[1]] for b in binding.inputs]
        self.in_ports = [b[0] for b in binding.inputs]
        self.in_scale = np.array([b[2] for b in binding.inputs])
        self.in_offset = np.array([b[3] for b in binding.inputs])
        self.ports = [b[0] for b in binding.outputs]
        self.out_vr = [vr[b[1]] for b in binding.outputs]
        self.out_scale = np.array([b[2] for b in binding.outputs])
        self.out_offset = np.array([b[3] for b in binding.outputs])
        self.instance = Instance(self.path, md, "plant", start_s, parameters, strings)

    def outputs(self) -> dict:
        values = np.array(self.instance.get_real(self.out_vr)) * self.out_scale + self.out_offset
        return dict(zip(self.ports, values.tolist()))

    def step(self, t: float, inputs: dict) -> None:
        model = np.array([inputs[p] for p in self.in_ports])
        try:
            self.instance.set_real(self.in_vr, ((model - self.in_offset) / self.in_scale).tolist())
            self.instance.do_step(t, self.frame_s)
        except Exception as e:  # FMPy raises FMICallException for a status other than OK
            raise PlantFmuFailed(f"{self.path}: the plant FMU failed at {t:.3f} s: {self.instance.reason(e)}") \
                from None

    def close(self) -> None:
        self.instance.close()


class PlantFmuFailed(HdhilsError):
    """A plant FMU's failing step: the run to that point is ``run`` (set by :func:`simulate_plant_fmu`)."""

    run = None


def reference_ecu_side(ps, frame_s: float, ecu_constants: dict | None = None, matched_shifts: bool = True):
    """hdhils's reference ECU model for SILS stepped once a frame (:mod:`hdhils.hil.emulator`) as
    the ECU of a run: ``(t, values) -> commands``; ``matched_shifts`` as for the closed loop
    (:mod:`hdhils.control.ecu_parallel`, the parallel ECU's)."""
    from hdhils.hil.emulator import ParallelEcu, SeriesEcu
    from hdhils.hil.loop import with_firing

    ecu = SeriesEcu(ps, frame_s, ecu_constants) if ps.model == "series" else \
        ParallelEcu(ps, frame_s, ecu_constants, matched_shifts)
    return lambda t, values: with_firing(ecu.step(values))


def simulate_plant_fmu(plant_factory, ps, ref_time_s, ref_speed_kmh, *, grade_pct=None, soc_pct: float | None = None,
                       log_rate_hz: float = 10.0, frame_s: float = 0.01, external_ecu=None,
                       driver_options: dict | None = None, ecu_constants: dict | None = None,
                       matched_shifts: bool = True, driver_commands=None, gear_schedule=None, progress=None):
    """Follow the speed trace with the plant FMU made by ``plant_factory(soc_pct, start_s)``
    (:class:`FmuPlant`), hdhils's driver model and the ECU (``external_ecu(t, values) ->
    commands``, hdhils's reference ECU by default), frame by frame (see the module); returns a
    :class:`hdhils.sim.trace.Run` whose channels are the bound outputs by port and the driver's.
    ``driver_commands`` (:mod:`hdhils.control.pedals`, on the trace's time base): the pedals in
    place of the driver model, their clutch in place of the ECU's, their gear as ``gear_schedule``;
    ``gear_schedule`` a gear for every sample of the trace, imposed on the model and given to the
    ECU as the pattern (``shift_p_in``, as in hdhils's closed loop with an ECU outside it)."""
    from hdhils.control.driver import driver_demand_n
    from hdhils.control.pedals import pedal_force_n
    from hdhils.sim import pedal_scales_n
    from hdhils.sim.frame_plant import GRADIENT
    from hdhils.sim.parallel_sils import pattern_ports
    from hdhils.sim.trace import Run, external_log_every, pedal_positions, reference_trace

    every = external_log_every(frame_s, log_rate_hz)
    t_ref, v_ref, step_s, grade = reference_trace(ref_time_s, ref_speed_kmh, grade_pct)
    n_frames = int(round((t_ref[-1] - t_ref[0]) / frame_s))
    n_frames -= n_frames % every
    d = _driver(ps, driver_options)
    integral = np.zeros(1)
    full_drive_n, full_brake_n = pedal_scales_n(ps)
    gear_at, clutch_at = _held_commands(ps, t_ref, driver_commands, gear_schedule)
    ecu = reference_ecu_side(ps, frame_s, ecu_constants, matched_shifts) if external_ecu is None else external_ecu
    speed_port = "Speed_Out" if ps.model == "parallel" else "Vehicle_Speed"
    full = None if ps.model == "parallel" else _full_demand(ps)
    plant = plant_factory(soc_pct, float(t_ref[0]))
    rows, times = [], []
    ah, t = 0.0, float(t_ref[0])

    def run_so_far():
        channels = {port: np.array([r[port] for r in rows]) for port in rows[0]} if rows else {}
        delta = channels["delta_ah"][-1] if "delta_ah" in channels else ah
        fuel = channels["Fuel_Consumption"][-1] if "Fuel_Consumption" in channels else math.nan
        limited = channels["storage_limited_s"][-1] if "storage_limited_s" in channels else 0.0
        return Run(np.array(times), channels, float(fuel), float(delta), float(limited))

    try:
        values = plant.outputs()
        for k in range(n_frames + 1):
            t = float(t_ref[0]) + k * frame_s
            if driver_commands is None:
                speed_m_s = values[speed_port] / 3.6
                force, v_ref_kmh = driver_demand_n(d, integral, t, speed_m_s, t_ref[0], step_s, v_ref, frame_s)
                values.update(pedal_positions(force, full_drive_n, full_brake_n))
            else:  # the pedals of the commands (a reference speed of 0, as in hdhils's closed loop)
                acc, brake = (float(np.interp(t, t_ref, c)) for c in (driver_commands.accelerator_pct,
                                                                      driver_commands.brake_pct))
                force, v_ref_kmh = pedal_force_n(acc, brake, full_drive_n, full_brake_n), 0.0
                values.update(accelerator_pct=acc, brake_pct=brake)
            values["driver_force_N"], values["v_ref_kmh"] = force, v_ref_kmh
            if full is not None:  # the series speed-trace check's exemption, as the closed loop logs it
                values["full_demand"] = float(full(force, values["MotorDriveTqMax"]))
            if k % every == 0:
                rows.append(dict(values))
                times.append(t)
                if progress is not None and k % (every * 600) == 0:
                    progress(k / max(n_frames, 1))
            if k == n_frames:
                break
            values.setdefault("twist_rate_rad_s", 0.0)
            if ps.model == "parallel":
                values.update(pattern_ports(None if gear_at is None else gear_at(t)))
            commands = ecu(t, values)
            if gear_at is not None:
                commands["shift_p"] = values["shift_p_in"]
            if clutch_at is not None:
                commands["CL_q_1"] = clutch_at(t)
            commands[GRADIENT] = float(np.interp(t, t_ref, grade))
            ah += values["RESS_Current"] * frame_s / 3600.0
            plant.step(t, commands)
            values = plant.outputs()
    except PlantFmuFailed as e:
        e.run = run_so_far()
        raise
    finally:
        plant.close()
    if progress is not None:
        progress(1.0)
    return run_so_far()


def _held_commands(ps, t_ref, driver_commands, gear_schedule):
    """``(gear_at, clutch_at)``, each ``t -> value`` or None: a schedule's gear held from its
    sample, the commands' clutch interpolated."""
    if driver_commands is not None and driver_commands.motor_clutch_pct is not None:
        raise HdhilsError(f"{driver_commands.source}: column 'motor_clutch_pct': the model FMU's motor clutch is "
                          "inside it")
    if driver_commands is not None and driver_commands.shift_p is not None:
        gear_schedule = driver_commands.shift_p
    gear_at = clutch_at = None
    if gear_schedule is not None:
        gears = np.asarray(gear_schedule, dtype=float)
        if gears.shape != t_ref.shape:
            raise HdhilsError("the gear schedule must give a gear for every sample of the reference speed")
        step = float(t_ref[1] - t_ref[0])  # held from its sample, as hdhils's closed loop holds it
        gear_at = lambda t: float(gears[min(max(int((t - t_ref[0]) / step + 1e-9), 0), gears.size - 1)])  # noqa: E731
    if driver_commands is not None and driver_commands.clutch_pct is not None:
        clutch = np.asarray(driver_commands.clutch_pct, dtype=float)
        clutch_at = lambda t: float(np.interp(t, t_ref, clutch))  # noqa: E731
    if (gear_at or clutch_at) and ps.model != "parallel":
        raise HdhilsError("a gear or clutch command: the series model has neither")
    return gear_at, clutch_at


def _full_demand(ps):
    """``(force, max drive torque) -> bool``: the series closed loop's ``full_demand``."""
    from hdhils.plant.series import compile_series
    from hdhils.sim.series_sils import full_demand

    sp = compile_series(ps)
    p = sp.drive
    return lambda force, max_drive_nm: full_demand(force, p.rd, p.ratio[0] * p.tm_eff[0] * p.diff_eff, sp.motor_num,
                                                   max_drive_nm)


def _driver(ps, driver_options):
    """The driver model of ``ps``'s vehicle, as its closed loop has it."""
    if ps.model == "parallel":
        from hdhils.control.driver import driver_params

        return driver_params(ps, **(driver_options or {}))
    from hdhils.plant.series import compile_series
    from hdhils.sim.series_sils import series_driver_params

    return series_driver_params(ps, compile_series(ps), driver_options)


class PlantFmuSimulate:
    """A model's ``simulate`` with the plant FMU (``--model-fmu``): every run a fresh instance of
    the FMU from the run's initial SOC (each run a procedure makes starts the model anew), driven
    by hdhils's driver model and the reference ECU, or the ``external_ecu`` given. Holds only paths
    and numbers, so that the procedures' worker processes can make their instances."""

    def __init__(self, path, binding_path, frame_s: float):
        self.path, self.binding_path, self.frame_s = Path(path), binding_path, frame_s

    def __call__(self, ps, time_s, speed_kmh, *, external_ecu=None, frame_s=None, **options):
        import inspect

        from hdhils.sim import simulator

        native = inspect.signature(simulator(ps.model)).parameters
        changed = sorted(k for k, v in options.items() if k not in RUN_OPTIONS and v != native[k].default)
        if changed:
            raise HdhilsError(f"--model-fmu: the plant FMU's run takes no {', '.join(changed)} (the model's "
                              "construction and constants are inside the FMU)")
        if frame_s is not None and abs(frame_s - self.frame_s) > 1e-12:
            raise HdhilsError(f"--frame-ms: the ECU's frame {frame_s * 1000:g} ms is not the plant FMU's "
                              f"{self.frame_s * 1000:g} ms")
        md = fmu_description(self.path)
        binding = load_plant_binding(self.binding_path, ps, md, self.path)

        def plant(soc_pct, start_s):
            return FmuPlant(self.path, md, binding, ps, frame_s=self.frame_s, soc_pct=soc_pct, start_s=start_s)

        kept = {k: v for k, v in options.items() if k in RUN_OPTIONS}
        return simulate_plant_fmu(plant, ps, time_s, speed_kmh, external_ecu=external_ecu, frame_s=self.frame_s,
                                  **kept)


# the options of a run the plant FMU takes (the rest change the model, inside the FMU)
RUN_OPTIONS = ("grade_pct", "soc_pct", "log_rate_hz", "driver_options", "ecu_constants", "matched_shifts",
               "driver_commands", "gear_schedule", "progress")
