"""The exhaust-gas measurement cycle from HILS simulated running of JE05 (Kokujikan No. 281,
Ch.4 §8), and the hybrid system's work W_sys_ref behind the g/kWh (§11).

Steps, each a function here:

1. :func:`emission_cycle` runs JE05 with the driver model on the vehicle's own set (§8-1-3), the
   initial SOC searched until |dE / W_eng_ref| < 0.03 with dE = dAh x V_nominal / 1000 kWh
   (§8-1-4; :mod:`hdhils.procedures.soc_search`), and checks the speed trace by the tolerance of
   §8-1-3 Table 1 and Fig. 1 (the check of Ch.3 §3-3, :func:`hdhils.procedures.fuel_economy.trace_masks`
   and :func:`hdhils.procedures.speed_trace.check_speed_trace`: the two chapters' tables agree);
2. :func:`cycle_from_run` takes the run's values at every whole second (§8-1-3: 1 Hz) as the test
   engine speed and torque, replaces a negative test torque by the engine friction torque curve
   at that speed (§8-2), optionally holds the data before each gear change over it (§8-1-3), and
   flags the rows §9-3-3 Table 2 needs later.

Decisions where the document is silent (docs/emission_cycle.md has them all):

* Vehicle mass and road load: §8-1-2 takes them from the Measurement Procedure for Exhaust
  Emissions from Heavy-Duty Motor Vehicles, which is not in the seed; the run uses the vehicle
  set's own (``ms``, ``la``, ``lb``, ``lc``, ``j1`` ...). A user gives theirs in their set.
* The test engine torque is the engine model's output torque (``Eng_Tq``, ``EgDriveTq``); the
  friction torque curve of §8-2 is the set's ``eg_loss`` over ``eg_rev`` (Ch.2 §3-6), held at
  its ends.
* W_sys_ref, "the integrated positive shaft output of the hybrid system" (§11), is taken where
  engine and motor have joined and hand their power on: for the parallel model the transmission
  input shaft, T_clutch x w_input + T_motor x w_motor (the power the clutch and the motor deliver);
  for the series model the traction motor's shaft, T_motor x w_motor. Only the positive part is
  integrated, over the run's 10 Hz log (trapezoids), and written cumulatively as
  ``system_work_kwh`` so that the cycle file carries it to the validation.
* Flags, from the run's sample at that second: ``gear_change`` inside a gear-change period (the
  clutch fully disengaged while the vehicle moves, with a change of gear in it); ``motoring`` where
  §8-2 replaced the torque; ``full_load`` throttle fully open (>= 99.9 %) or the torque within
  1 % of the maximum torque at that speed; ``closed_throttle`` throttle fully closed, or the engine
  unloaded (parallel: clutch disengaged; series: generator torque below 1 Nm); ``idle`` unloaded
  and within +-50 r/min of the idle speed; ``generation_fixed_point`` (series) at the reference
  ECU's generation point, speed within 1 % of it and the generator torque within 1 % of its
  command.
* V_nominal as in Ch.3: the discharge map's open voltage at 50 % SOC unless given.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from hdhils.control.ecu_constants import applied, used
from hdhils.control.ecu_series import series_ecu_params
from hdhils.cycles import load_cycle
from hdhils.errors import HdhilsError
from hdhils.plant.engine import idle_speed_rpm
from hdhils.procedures.emission_validation import full_load_maxima, power_kw
from hdhils.procedures.measurement_cycle import FLAGS, MeasurementCycle
from hdhils.procedures.fuel_economy import (CHANNELS, TRANSMISSIONS, NO_TRANSMISSION, nominal_voltage_v, run_name,
                                            trace_masks)
from hdhils.procedures.soc_search import search_initial_soc
from hdhils.procedures.speed_trace import TraceCheck, check_speed_trace

BALANCE_LIMIT = 0.03  # §8-1-4: |dE / W_eng_ref| < 0.03
THROTTLE_OPEN_PCT, THROTTLE_CLOSED_PCT = 99.9, 1e-6
FULL_LOAD_SHARE = 0.99
IDLE_BAND_RPM = 50.0
UNLOADED_GENERATOR_NM = 1.0
FIXED_POINT_SHARE = 0.01
MOVING_KMH = 0.1


def friction_torque_nm(ps, speed_rpm):
    """§8-2: the engine friction torque curve (``eg_loss`` over ``eg_rev``) at ``speed_rpm``."""
    return np.interp(speed_rpm, np.asarray(ps["eg_rev"], dtype=float), np.asarray(ps["eg_loss"], dtype=float))


def system_power_kw(model: str, channels: dict) -> np.ndarray:
    """The hybrid system's shaft power (see the module): parallel at the transmission input,
    series at the traction motor's shaft."""
    if model == "parallel":
        return power_kw(channels["Ni_rpm"], channels["Eg_Fuka_Nm"]) + power_kw(channels["Motor_Rev"],
                                                                              channels["Motor_Tq"])
    return power_kw(channels["Motor_Speed"], channels["Motor_Tq"])


def true_runs(mask) -> list[tuple[int, int]]:
    """The (start, end) index pairs, end exclusive, of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], np.asarray(mask).astype(np.int8), [0]))))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def gear_change_mask(time_s, clutch_pct, gear, speed_kmh) -> np.ndarray:
    """§8-1-3's gear-change periods (clutch disengagement to engagement) on the run's samples:
    runs of a fully disengaged clutch in which the gear changes and the vehicle does not stop."""
    open_ = np.asarray(clutch_pct) <= 0.0
    mask = np.zeros(open_.size, bool)
    for start, end in true_runs(open_):
        before, after = gear[max(start - 1, 0)], gear[min(end, gear.size - 1)]
        if (before != after or np.any(gear[start:end] != before)) and np.all(speed_kmh[start:end] > MOVING_KMH):
            mask[start:end] = True
    return mask


def cycle_from_run(ps, run, cycle_time_s, hold_shifts: bool = False, ecu_constants=None) -> MeasurementCycle:
    """The run's values at the cycle's whole seconds as the measurement cycle (see the module)."""
    t, ch = run.time_s, run.channels
    names = CHANNELS[ps.model]
    rows = np.searchsorted(t, np.asarray(cycle_time_s) - 1e-9)
    if np.any(rows >= t.size) or np.any(np.abs(t[np.minimum(rows, t.size - 1)] - cycle_time_s) > 1e-6):
        raise HdhilsError("the run's log has no sample at every whole second of the cycle")
    at = lambda a: np.asarray(a, dtype=float)[rows]  # noqa: E731
    speed, raw = at(ch[names.engine_speed]), at(ch[names.engine_torque])
    motoring = raw < 0.0
    torque = np.where(motoring, friction_torque_nm(ps, speed), raw)  # §8-2
    throttle, max_nm = at(ch["Eg_Tq_map_sirei"]), at(ch["EgMaxTq"])
    series = ps.model == "series"
    unloaded = np.abs(at(ch["Gen_Tq"])) < UNLOADED_GENERATOR_NM if series else at(ch["CL_q_1"]) <= 0.0
    flags = {
        "gear_change": np.zeros(rows.size, bool) if series else
        gear_change_mask(t, ch["CL_q_1"], ch["shift_p"], ch[names.speed])[rows],
        "motoring": motoring,
        "full_load": (throttle >= THROTTLE_OPEN_PCT) | ((max_nm > 0.0) & (raw >= FULL_LOAD_SHARE * max_nm)),
        "closed_throttle": (throttle <= THROTTLE_CLOSED_PCT) | unloaded,
        "idle": unloaded & (speed > 0.0) & (np.abs(speed - idle_speed_rpm(ps)) <= IDLE_BAND_RPM),
        "generation_fixed_point": _fixed_point(ps, speed, at(ch["Gen_Tq"]), ecu_constants) if series
        else np.zeros(rows.size, bool),
    }
    positive = np.maximum(system_power_kw(ps.model, ch), 0.0)
    work = np.concatenate(([0.0], np.cumsum(0.5 * (positive[1:] + positive[:-1]) * np.diff(t)))) / 3600.0  # trapezoids
    columns = {"engine_speed_rpm": speed, "engine_torque_nm": torque, **{k: v.astype(float) for k, v in flags.items()},
               "system_work_kwh": work[rows]}
    if hold_shifts:
        columns = hold_gear_changes(columns)
    return MeasurementCycle(np.asarray(cycle_time_s, dtype=float), columns)


def hold_gear_changes(columns: dict) -> dict:
    """§8-1-3: every row of a gear-change period takes the values of the row immediately before
    the period (its ``gear_change`` flag and the system's work are kept)."""
    shifting = columns["gear_change"] > 0.5
    source = np.arange(shifting.size)
    for k in range(1, shifting.size):
        if shifting[k]:
            source[k] = source[k - 1]
    kept = ("gear_change", "system_work_kwh")
    return {name: (values if name in kept else values[source]) for name, values in columns.items()}


def _fixed_point(ps, speed_rpm, generator_nm, ecu_constants=None):
    q = applied(series_ecu_params(ps), ecu_constants)
    return ((np.abs(speed_rpm - q.generation_rpm) <= FIXED_POINT_SHARE * q.generation_rpm)
            & (np.abs(np.abs(generator_nm) - q.gen_torque_nm) <= FIXED_POINT_SHARE * q.gen_torque_nm))


@dataclass(frozen=True)
class Iteration:
    initial_soc_pct: float
    delta_ah: float
    dE_over_W: float  # NaN: the engine did no positive work
    released: int = 0  # an ECU outside the model: its commands' fail-release events in this run


@dataclass
class EmissionCycleResult:
    vehicle: str
    model: str
    transmission: str
    cycle: MeasurementCycle
    run: object = field(repr=False)
    trace: TraceCheck = None
    initial_soc_pct: float = math.nan
    delta_ah: float = math.nan
    dE_over_W: float = math.nan
    balanced: bool = False
    iterations: list = field(default_factory=list)
    nominal_voltage_v: float = math.nan
    hold_shifts: bool = False
    exempt_s: float = 0.0
    max_torque_nm: float = math.nan
    max_power_kw: float = math.nan
    prerequisites: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    stand_ins: list = field(default_factory=list)
    fitted: dict = field(default_factory=dict)
    fitted_given: list = field(default_factory=list)

    @property
    def released(self) -> int:
        """Fail-release events of an ECU outside the model over every SOC-search run."""
        return sum(i.released for i in self.iterations)

    @property
    def valid(self) -> bool:
        """The procedure's own criteria: the speed trace (§8-1-3) and the electricity balance (§8-1-4),
        and no run whose ECU's commands were released."""
        return bool(self.balanced and self.trace.passed and self.released == 0)

    @property
    def passed(self) -> bool:
        """PASS: valid and every prerequisite (§8-1-1, §8-1-2, §8-1-3's HILS system) shown."""
        return self.valid and all(p.passed for p in self.prerequisites)

    def to_json(self) -> dict:
        c = self.cycle
        ratio = self.dE_over_W if math.isfinite(self.dE_over_W) else None
        return {"vehicle": self.vehicle, "model": self.model, "transmission": self.transmission,
                "initial_soc_pct": self.initial_soc_pct, "delta_ah": self.delta_ah, "dE_over_W": ratio,
                "electricity_balance": {"limit": BALANCE_LIMIT, "ok": self.balanced, "clause": "Ch.4 §8-1-4",
                                        "nominal_voltage_v": self.nominal_voltage_v,
                                        "note": "|dE / W_eng_ref| < 0.03 with dE = dAh x V_nominal (kWh), not "
                                                "Ch.3 §3-4's |dE / C| < 0.003"},
                "soc_iterations": [{**vars(i), "dE_over_W": i.dE_over_W if math.isfinite(i.dE_over_W) else None}
                                   for i in self.iterations],
                "speed_violations": [d.to_json() for d in self.trace.deviations],
                "speed_cumulative_s": self.trace.cumulative_s, "speed_longest_s": self.trace.longest_s,
                "speed_below_band_exempt_s": self.exempt_s,
                "w_eng_ref_kwh": c.w_eng_ref_kwh, "w_sys_ref_kwh": c.w_sys_ref_kwh,
                "w_sys_ref_shaft": SYSTEM_SHAFT[self.model],
                "max_torque_nm": self.max_torque_nm, "max_power_kw": self.max_power_kw,
                "n": int(c.time_s.size), "duration_s": float(c.time_s[-1] - c.time_s[0]),
                "flags": {k: int(np.sum(c.columns[k] > 0.5)) for k in FLAGS}, "hold_shifts": self.hold_shifts,
                "ecu_fail_release_events": self.released,
                "valid": self.valid, "pass": self.passed, "valid_for_approval": self.passed,
                "prerequisites": [p.to_json() for p in self.prerequisites], "stand_ins": self.stand_ins,
                "provisional": bool(self.stand_ins), "warnings": self.warnings,
                "reference_ecu_constants": self.fitted, "reference_ecu_constants_given": self.fitted_given}


SYSTEM_SHAFT = {"parallel": "transmission input shaft: clutch torque x input speed + motor torque x motor speed",
                "series": "traction motor shaft: motor torque x motor speed"}


def emission_cycle(ps, transmission: str, *, shift_schedule=None, hold_shifts: bool = False,
                   nominal_v: float | None = None, operation_check_file=None, progress=None,
                   strategy=None, jobs: int = 1, verification_file=None,
                   ecu_constants=None, ecu=None, model=None, runs_by: str | None = None,
                   run_provenance: list | None = None) -> EmissionCycleResult:
    """Ch.4 §8 for one vehicle (``transmission`` "none" for a series one). Gear positions as in
    Ch.3 (Ch.1 §11): ``shift_schedule`` a file, else for MT and AT ``strategy(ps, cycle)``
    (:func:`hdhils.procedures.gears.full_load_schedule`), else (AMT) the ECU shifts.
    ``progress(run, fraction)`` after every chunk of every SOC-search run. With ``jobs`` > 1 the
    operation check of hdhils's own model (no ``operation_check_file``) runs in a forked process
    beside the JE05 runs; the results are the same. ``ecu_constants``: the reference ECU's constants
    in place of its defaults, for the runs and the own model's check (:mod:`hdhils.control.ecu_constants`).
    ``ecu``, ``model``, ``runs_by``, ``run_provenance``: an ECU outside the model, a model FMU, what the runs
    were made with and the HIL runs' provenance, as for :func:`hdhils.procedures.fuel_economy.fuel_economy`."""
    from hdhils.params.plausibility import conversion_warnings
    from hdhils.procedures import gears, prerequisites
    from hdhils.sim import simulator

    allowed = (NO_TRANSMISSION,) if ps.model == "series" else TRANSMISSIONS
    if transmission not in allowed:
        raise HdhilsError(f"transmission must be one of {', '.join(allowed)} for a {ps.model} vehicle, found "
                          f"{transmission!r}")
    if ps.model == "series" and shift_schedule is not None:
        raise HdhilsError(f"{shift_schedule}: a series HEV has no transmission, so no gear positions (Ch.1 §11)")
    je05 = load_cycle("je05")
    schedule = None
    if shift_schedule is not None:
        schedule = gears.read_shift_schedule(shift_schedule, ps, je05)
    elif transmission in ("MT", "AT"):
        schedule = (strategy or gears.full_load_schedule)(ps, je05)
    verified = prerequisites.hils_verification("Ch.4 §8-1-2", verification_file, ps, "emission")
    simulate = simulator(ps.model)
    if ecu_constants:
        simulate = functools.partial(simulate, ecu_constants=ecu_constants)
    if ecu is not None:
        simulate = ecu(simulate)
    # a results file is read (and refused) before the work; the own model's check may run beside it
    check = _beside(jobs if operation_check_file is None else 1, ps, prerequisites.operation_check, ps.model,
                    operation_check_file, "Ch.4 §8-1-1", ecu_constants, model)
    nominal = nominal_voltage_v(ps) if nominal_v is None else float(nominal_v)
    iterations: list[Iteration] = []
    runs = {}

    def balance(soc: float) -> float:
        report = None if progress is None else (lambda f: progress(len(iterations), f))
        run = simulate(ps, je05.time_s, je05.speed_kmh, grade_pct=je05.grade_pct, soc_pct=soc, progress=report,
                       **({} if schedule is None else {"gear_schedule": schedule}),
                       **run_name(simulate, f"JE05-{len(iterations) + 1}"))
        cycle = cycle_from_run(ps, run, je05.time_s, hold_shifts, ecu_constants)
        w = cycle.w_eng_ref_kwh
        ratio = run.delta_ah * nominal / 1000.0 / w if w > 0.0 else math.copysign(1.0, run.delta_ah)
        iterations.append(Iteration(soc, run.delta_ah, ratio if w > 0.0 else math.nan, len(run.ecu_events)))
        runs[soc] = (run, cycle)
        return ratio

    found = search_initial_soc(balance, float(ps["initial_batt_capacity"]), BALANCE_LIMIT)
    best = found if found is not None else min(
        iterations, key=lambda i: abs(i.dE_over_W) if math.isfinite(i.dE_over_W) else math.inf).initial_soc_pct
    run, cycle = runs[best]
    checks = [check(), verified, prerequisites.hils_running("Ch.4 §8-1-3", runs_by, run_provenance, ps)]
    last = next(i for i in reversed(iterations) if i.initial_soc_pct == best)
    excluded, exempt = trace_masks(run, je05)
    speed = run.channels[CHANNELS[ps.model].speed]
    trace = check_speed_trace(run.time_s, speed, je05.time_s, je05.speed_kmh, excluded=excluded, exempt=exempt)
    exempt_s = float(np.sum((speed < trace.lower_kmh) & exempt) * np.median(np.diff(run.time_s)))
    max_nm, max_kw = full_load_maxima(ps)
    stand = []
    if schedule is not None and shift_schedule is None:
        stand.append("gear positions: hdhils's full-load strategy (Ch.1 §11: the official gear-position program of "
                     "TRIAS is not public); give --shift-schedule FILE")
    stand.append("vehicle mass and road load: the vehicle set's own (Ch.4 §8-1-2 takes them from the Measurement "
                 "Procedure for Exhaust Emissions from Heavy-Duty Motor Vehicles, not in this tool's sources); give "
                 "them in the set")
    return EmissionCycleResult(ps.source, ps.model, transmission, cycle, run, trace, best, last.delta_ah,
                               last.dE_over_W, found is not None, iterations, nominal, hold_shifts, exempt_s,
                               max_nm, max_kw, checks, conversion_warnings(ps), stand, used(ps, ecu_constants),
                               sorted(ecu_constants or ()))


def _beside(jobs: int, ps, function, *args):
    """``function(*args)`` now, or (``jobs`` > 1, where processes can fork) started in a forked process
    after the closed loop is compiled; returns the callable that gives its result."""
    import multiprocessing

    if jobs <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        value = function(*args)
        return lambda: value
    from concurrent.futures import ProcessPoolExecutor

    from hdhils.sim import warm_up

    warm_up(ps)  # a cold cache compiled once, before the fork
    pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"))
    future = pool.submit(function, *args)

    def result():
        try:
            return future.result()
        finally:
            pool.shutdown()

    return result
