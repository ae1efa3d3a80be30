"""Fuel consumption rate of a heavy-duty HEV by HILS/SILS simulated running (Kokujikan No. 281,
Ch.3 §3; vehicle specification Ch.1 §10-4 to §10-10 and Ch.3 Attached Sheet 1).

The steps, each a function here:

1. :func:`running_modes` — city mode JE05, urban mode its seconds 644-1410, intercity mode from a
   file or the stand-in (§3-3);
2. :func:`apply_category` — the category's test mass, rolling and air resistance and the
   standard constants into the vehicle's parameter set (§3-2, Ch.1 §10-4 to §10-10);
3. :func:`run_mode` — simulated running with the driver model, the initial SOC searched by a
   root-finder until |dE/C| < 0.003 (§3-4), the speed-trace tolerance checked (§3-3, Table 1),
   and the fuel from the fuel efficiency calculation-assisting program over the engine operating
   points logged every 0.1 s (Ch.1 §2, §3-5);
4. :func:`fuel_economy` — km/L per mode, the AT factors and the combined figure (§3-5).

Decisions where the document is silent (docs/fuel_economy.md has them all):

* Intercity stand-in: the official intercity table is not public here; the stand-in is 80 km/h
  on a level road for 900 s (20.0 km), started rolling at 80 km/h. Every result that depends on
  it is marked provisional.
* Gear positions (Ch.1 §11): with an AMT the reference ECU shifts (§11 (2)); with an MT or AT
  the positions come from ``--shift-schedule`` (for JE05: the city mode and the urban segment of
  it) or from the full-load strategy of :mod:`hdhils.procedures.gears` (the TRIAS 5-8-2006
  program is not public here), which also gives the intercity mode's. An AMT may use a schedule
  too (§11 (2): "the gear positions specified in Item (1) may be used"). A series vehicle has no
  transmission and no gear positions (§11): its transmission is reported "none".
* Series vehicles (Ch.3 §3-2, Ch.1 §10-4 to §10-10 read for a power train without a gearbox):
  j1 = (W + 0.07 kerb) rd^2 less the driven side's j2 + j3 nf^2; the reduction gear takes the
  "other gears" efficiency 0.95, the final gear 0.95; torsion and engine delay as for parallel.
  The deviations below the band while the driver demands more than the motor's maximum drive
  torque (none at its rotation limit ``upper_rev``) are exempt as "accelerator fully depressed"
  (§3-3).
* A category whose intercity running ratio is 0 % (route buses, BR1-BR5) has no intercity mode:
  it is not run and the combined figure is the city mode's.
* Speed-trace exclusions (§3-3): a deviation that touches the first 2.0 s after the reference
  leaves standstill (a start), or 1.0 s either side of a gear change of the run, is left out of
  the cumulative total (it still counts for the 1.0 s limit of one deviation); a deviation below
  the band at full throttle is exempt (the vehicle cannot go faster): the reference ECU opens the
  throttle beyond 50 % only with the motor commanded to its assist limit, so the mask asks for
  100 % throttle and the motor's torque settled on a positive command.
* V_nominal (§3-4): not a parameter of Attached Sheets 1-2; the open voltage at 50 % SOC of the
  discharge map (282.5 V for the embedded sets) unless given.
* The initial SOC is searched within the reference ECU's SOC window (20-90 %,
  :mod:`hdhils.procedures.soc_search`).
"""
from __future__ import annotations

import functools
import math
import multiprocessing
import os
import queue as queue_module
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from hdhils.control.ecu_constants import used
from hdhils.control.ecu_parallel import SOC_WINDOW_PCT
from hdhils.params.plausibility import conversion_warnings
from hdhils.cycles import load_cycle
from hdhils.cycles.cycle import Cycle, urban_mode
from hdhils.errors import HdhilsError
from hdhils.params.io import merge
from hdhils.params.paramset import RawValue
from hdhils.procedures.categories import CategorySpec
from hdhils.procedures.fuel import (DIESEL_DENSITY_KG_L, DIESEL_LOWER_HEATING_VALUE_J_KG,
                                    ELECTRICITY_BALANCE_LIMIT, at_corrected, combined_km_per_l,
                                    electricity_balance_ratio, fuel_from_operating_points)
from hdhils.procedures.soc_search import search_initial_soc
from hdhils.procedures.speed_trace import TraceCheck, check_speed_trace

INTERCITY_STANDIN_KMH, INTERCITY_STANDIN_S = 80.0, 900.0
ROTATING_MASS_SHARE = 0.07  # Ch.1 §10-6 (2): driven gear to tyres, 7 % of the kerb mass
DIRECT_EFFICIENCY, OTHER_EFFICIENCY, FINAL_EFFICIENCY = 0.98, 0.95, 0.95  # Ch.1 §10-4
TORSION = {"k1": 5000.0, "c1": 300.0, "k2": 60000.0, "c2": 40.0, "k4": 2000.0, "c4": 20.0}  # Ch.1 §10-8
ENGINE_DELAY_S = 0.01  # Ch.1 §10-9: delay time and time constant
MT_GEAR_CHANGE_S = 1.0  # Ch.1 §10-10
START_EXCLUDED_S, SHIFT_EXCLUDED_S = 2.0, 1.0
TRANSMISSIONS = ("MT", "AT", "AMT")


@dataclass(frozen=True)
class Mode:
    name: str  # "city", "intercity" or "urban"
    cycle: Cycle
    provisional: bool


def intercity_standin() -> Cycle:
    """80 km/h on a level road for 900 s (20.0 km): the stand-in for the intercity table."""
    t = np.arange(0.0, INTERCITY_STANDIN_S + 1.0)
    return Cycle("intercity (stand-in)", t, np.full(t.size, INTERCITY_STANDIN_KMH), np.zeros(t.size),
                 f"hdhils stand-in: {INTERCITY_STANDIN_KMH:g} km/h, level, {INTERCITY_STANDIN_S:g} s")


def running_modes(intercity_file=None, *, intercity: bool = True) -> list[Mode]:
    """City (JE05), intercity (``intercity_file`` or the stand-in; left out if not ``intercity``)
    and urban (JE05 644-1410 s)."""
    city = load_cycle("je05")
    modes = [Mode("city", city, False)]
    if intercity:
        cycle = intercity_standin() if intercity_file is None else load_cycle(intercity_file)
        modes.append(Mode("intercity", cycle, intercity_file is None))
    return modes + [Mode("urban", urban_mode(), False)]


@dataclass(frozen=True)
class ModelChannels:
    """The logged channels the procedure reads, by model (Tables 2 and 3 name them differently)."""
    speed: str
    engine_speed: str
    engine_torque: str


CHANNELS = {"parallel": ModelChannels("Speed_Out", "Ne_rpm_Out", "Eng_Tq"),
            "series": ModelChannels("Vehicle_Speed", "Eng_Ne", "EgDriveTq")}
NO_TRANSMISSION = "none"
# the embedded parallel set's 6000 kg is nearest T5's test mass, 5735.5 kg; the series set's 12000 kg
# (Sheet 2: gross weight 15200 kg, a bus whose motor limits it to 61 km/h) is BR5's 11962.5 kg
DEFAULT_CATEGORY = {"parallel": "T5", "series": "BR5"}


def default_transmission(model: str) -> str:
    """AMT for a parallel vehicle (the reference ECU shifts), none for a series one."""
    return NO_TRANSMISSION if model == "series" else "AMT"


def apply_category(ps, spec: CategorySpec, transmission: str):
    """The vehicle set with the category's standard specification (Ch.3 §3-2); returns (set, notes).

    ms = W; la = mu_r W, lb = 0, lc = mu_a A (Ch.1 §10-5, kgf with V in km/h); j1 = (W + 0.07 kerb)
    rd^2 less the driven side's j2 + gear_j nf^2 of the direct (or highest) gear (§10-6 (2));
    transmission 0.98 in the direct gear, 0.95 in the others, final 0.95 (§10-4); torsion of
    §10-8; engine delay 0.01 s / 0.01 s (§10-9); gear change 1 s for an MT (§10-10).
    """
    values = category_values(ps, spec, transmission)
    where = f"category {spec.category} (Ch.3 Attached Sheet 1; Ch.1 §10-4 to §10-10)"
    notes = [f"{name}: {_short(ps[name])} -> {_short(value)}" for name, value in values.items()
             if not np.array_equal(np.asarray(ps[name], dtype=float), np.asarray(value, dtype=float))]
    updated, merge_notes = merge(ps, {k: RawValue(v, where) for k, v in values.items()}, f"{ps.source}; {where}")
    return updated, notes + merge_notes


def category_values(ps, spec: CategorySpec, transmission: str) -> dict:
    """The parameters the procedure sets from the category (:func:`apply_category`), by name: what
    a vehicle of the family cannot set for the fuel-economy test (hdhils batch refuses them)."""
    allowed = (NO_TRANSMISSION,) if ps.model == "series" else TRANSMISSIONS
    if transmission not in allowed:
        raise HdhilsError(f"transmission must be one of {', '.join(allowed)} for a {ps.model} vehicle, found "
                          f"{transmission!r}" + (" (a series HEV has no transmission, Ch.1 §11)"
                                                 if ps.model == "series" else ""))
    if ps.model == "series":
        j_driven = ps["j2"] + ps["j3"] * ps["nf"] ** 2
        gearing = {"reduce_efficiency": OTHER_EFFICIENCY}
    else:
        rate = np.asarray(ps["gear_rate"], dtype=float)
        driven = int(np.argmin(np.abs(rate - 1.0))) if np.any(rate == 1.0) else int(np.argmax(rate))
        j_driven = ps["j2"] + ps["gear_j"][driven] * ps["nf"] ** 2
        gearing = {"tm_efficiency": np.where(rate == 1.0, DIRECT_EFFICIENCY, OTHER_EFFICIENCY)}
    j1 = (spec.test_mass_kg + ROTATING_MASS_SHARE * spec.kerb_mass_kg) * ps["rd"] ** 2 - j_driven
    values = {"ms": spec.test_mass_kg, "la": spec.mu_r * spec.test_mass_kg, "lb": 0.0, "lc": spec.mu_a_A, "j1": j1,
              **gearing, "diff_efficiency": FINAL_EFFICIENCY, **TORSION,
              "eg_m_SIM": np.full(np.shape(ps["eg_m_SIM"]), ENGINE_DELAY_S),
              "eg_j_SIM": np.full(np.shape(ps["eg_j_SIM"]), ENGINE_DELAY_S)}
    if transmission == "MT":
        values["ch_time_tm_MT"] = MT_GEAR_CHANGE_S
    return values


def _short(value) -> str:
    a = np.asarray(value, dtype=float)
    return f"{float(a):.6g}" if a.ndim == 0 else "[" + ", ".join(f"{v:.6g}" for v in a.ravel()) + "]"


@dataclass(frozen=True)
class Iteration:
    initial_soc_pct: float
    delta_ah: float
    dE_over_C: float
    released: int = 0  # an ECU outside the model: its commands' fail-release events in this run


@dataclass
class ModeResult:
    mode: str
    provisional: bool
    distance_km: float
    fuel_l: float
    km_per_l: float  # AT-corrected where it applies
    initial_soc_pct: float
    delta_ah: float
    dE_over_C: float
    iterations: list[Iteration]
    trace: TraceCheck
    balanced: bool
    run: object = field(repr=False)
    points_outside_map: int = 0
    balance_failure: str = ""  # why no initial SOC balances, if none does
    exempt_s: float = 0.0  # time below the band with the accelerator fully depressed (§3-3: not counted)

    @property
    def released(self) -> int:
        """Fail-release events of an ECU outside the model over every run of the mode."""
        return sum(i.released for i in self.iterations)

    @property
    def valid(self) -> bool:
        """Balanced, on the trace, and no run whose ECU's commands were released."""
        return bool(self.balanced and self.trace.passed and self.released == 0 and math.isfinite(self.km_per_l))

    def to_json(self) -> dict:
        return {"ecu_fail_release_events": self.released, "distance_km": self.distance_km, "fuel_l": self.fuel_l,
                "km_per_l": self.km_per_l,
                "initial_soc_pct": self.initial_soc_pct, "delta_ah": self.delta_ah,
                "dE_over_C": self.dE_over_C if math.isfinite(self.dE_over_C) else None,  # None: no fuel used
                "electricity_balance_ok": self.balanced,
                "speed_violations": [d.to_json() for d in self.trace.deviations],
                "speed_cumulative_s": self.trace.cumulative_s, "speed_longest_s": self.trace.longest_s,
                "speed_below_band_exempt_s": self.exempt_s,
                "soc_iterations": [vars(i) for i in self.iterations], "points_outside_fuel_map": self.points_outside_map,
                "provisional": self.provisional, "valid": self.valid,
                **({"electricity_balance_failure": self.balance_failure} if self.balance_failure else {})}


def nominal_voltage_v(ps) -> float:
    """Open voltage at 50 % SOC of the discharge map (the default V_nominal, see the module)."""
    return float(np.interp(50.0, ps["SOC"], ps["disch_open_voltage"]))


def trace_masks(run, ref: Cycle):
    """(excluded, exempt) sample masks of the run for :func:`check_speed_trace` (see the module)."""
    t = run.time_s
    ch = run.channels
    excluded = np.zeros(t.size, bool)
    starts = ref.time_s[1:][(ref.speed_kmh[:-1] <= 0.0) & (ref.speed_kmh[1:] > 0.0)] - 1.0
    for s in starts:
        excluded |= (t >= s) & (t <= s + START_EXCLUDED_S)
    if "shift_p" in ch:  # parallel: gear changes; full throttle with the motor at its assist limit
        for s in t[1:][np.diff(ch["shift_p"]) != 0]:
            excluded |= np.abs(t - s) <= SHIFT_EXCLUDED_S
        settled = np.abs(ch["Motor_Tq"] - ch["Motor_Tq_ref"]) <= 1e-6 * np.maximum(1.0, np.abs(ch["Motor_Tq_ref"]))
        exempt = (ch["throttle_pct"] >= 100.0 - 1e-9) & (ch["Motor_Tq_ref"] > 0.0) & settled
    else:  # series: the driver asks more of the traction motor than its maximum (none at its rotation limit)
        exempt = ch["full_demand"] > 0.5
    return excluded, exempt


def run_name(simulate, name: str) -> dict:
    """``{"run_name": name}`` for a ``simulate`` that names its runs (HIL runs, whose logs are kept
    by name: :class:`hdhils.hil.runs.HilRuns`), else nothing."""
    return {"run_name": name} if makes_hil_runs(simulate) else {}


def makes_hil_runs(simulate) -> bool:
    """Whether ``simulate`` makes HIL runs (:class:`hdhils.hil.runs.HilRuns`), whose runs are named."""
    return getattr(getattr(simulate, "func", simulate), "names_runs", False)


def run_mode(ps, mode: Mode, transmission: str, *, simulate, nominal_v: float, density_kg_l: float,
             lower_heating_value_j_kg: float, progress=None, gear_schedule=None) -> ModeResult:
    """One running mode with the initial SOC searched for the electricity balance (§3-4);
    ``gear_schedule`` a gear for every sample of the mode, or None (the ECU shifts)."""
    cycle = mode.cycle
    gears = {} if gear_schedule is None else {"gear_schedule": gear_schedule}
    iterations: list[Iteration] = []
    runs = {}

    def balance(soc: float) -> float:
        try:
            run = simulate(ps, cycle.time_s, cycle.speed_kmh, grade_pct=cycle.grade_pct, soc_pct=soc, **gears,
                           progress=None if progress is None else (lambda f: progress(mode.name, len(iterations), f)),
                           **run_name(simulate, f"{mode.name}-{len(iterations) + 1}"))
        except HdhilsError as e:  # which run of the procedure stopped (a storage too small for the mode, ...)
            raise HdhilsError(f"{mode.name} mode, SOC search run {len(iterations) + 1} (initial SOC {soc:.2f} %): "
                              f"{e}") from None
        names = CHANNELS[ps.model]
        fuel = fuel_from_operating_points(ps, run.time_s, run.channels[names.engine_speed],
                                          run.channels[names.engine_torque], run.channels[names.speed])
        if fuel.fuel_l > 0.0:
            ratio = electricity_balance_ratio(run.delta_ah, nominal_v, fuel.fuel_l, density_kg_l,
                                              lower_heating_value_j_kg)
        else:  # no fuel (a series engine that never started): the search goes on the sign alone, and dE/C
            ratio = math.copysign(1.0, run.delta_ah)  # is recorded as infinite, shown "no fuel" (no stand-in number)
        iterations.append(Iteration(soc, run.delta_ah, ratio if fuel.fuel_l > 0.0 else math.copysign(math.inf, ratio),
                                    len(run.ecu_events)))
        runs[soc] = (run, fuel)
        return ratio

    found = search_initial_soc(balance, float(ps["initial_batt_capacity"]), ELECTRICITY_BALANCE_LIMIT)
    balanced = found is not None
    soc = found if balanced else min(iterations, key=lambda i: abs(i.dE_over_C)).initial_soc_pct
    run, fuel = runs[soc]
    last = next(i for i in reversed(iterations) if i.initial_soc_pct == soc)
    lo, hi = SOC_WINDOW_PCT
    notes_soc = "" if balanced else f"no initial SOC within {lo:g}-{hi:g} % gives |dE/C| < {ELECTRICITY_BALANCE_LIMIT:g}"
    excluded, exempt = trace_masks(run, cycle)
    trace = check_speed_trace(run.time_s, run.channels[CHANNELS[ps.model].speed], cycle.time_s, cycle.speed_kmh,
                              excluded=excluded, exempt=exempt)
    km_per_l = at_corrected(fuel.km_per_l, mode.name, transmission)
    speed = run.channels[CHANNELS[ps.model].speed]
    exempt_s = float(np.sum((speed < trace.lower_kmh) & exempt) * np.median(np.diff(run.time_s)))
    return ModeResult(mode.name, mode.provisional, fuel.distance_km, fuel.fuel_l, km_per_l, soc, last.delta_ah,
                      last.dE_over_C, iterations, trace, balanced, run, fuel.points_outside_map, notes_soc, exempt_s)


@dataclass
class FuelEconomyResult:
    vehicle: str
    model: str
    category: CategorySpec
    transmission: str
    modes: dict[str, ModeResult]
    combined_km_per_l: float
    notes: list[str]
    nominal_voltage_v: float
    density_kg_l: float
    lower_heating_value_j_kg: float
    prerequisites: list = field(default_factory=list)  # hdhils.procedures.prerequisites.Prerequisite
    warnings: list = field(default_factory=list)  # physically impossible maps of the set (params.plausibility)
    stand_ins: list = field(default_factory=list)  # what the figures rest on in place of the official thing
    fitted: dict = field(default_factory=dict)  # the reference ECU's constants not from the set (ecu_constants.used)
    fitted_given: list = field(default_factory=list)  # those of them a constants file gave

    @property
    def provisional(self) -> bool:
        """The combined figure rests on a stand-in (:attr:`stand_ins`)."""
        return bool(self.stand_ins)

    @property
    def criteria_met(self) -> bool:
        """The procedure's own criteria (Ch.3 §3-3 to §3-5): every mode valid, a combined figure."""
        return all(m.valid for m in self.modes.values()) and math.isfinite(self.combined_km_per_l)

    @property
    def passed(self) -> bool:
        """PASS: the criteria and every prerequisite (Ch.3 §3-1, §3-2, §3-3's HILS system) hold: valid
        for approval."""
        return self.criteria_met and all(p.passed for p in self.prerequisites)

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "model": self.model, "category": self.category.category,
                "transmission": self.transmission, "modes": {k: m.to_json() for k, m in self.modes.items()},
                "combined_km_per_l": self.combined_km_per_l if math.isfinite(self.combined_km_per_l) else None,
                "intercity_ratio_pct": self.category.intercity_ratio_pct,
                "provisional": self.provisional, "stand_ins": self.stand_ins, "pass": self.passed,
                "criteria_met": self.criteria_met, "valid_for_approval": self.passed,
                "prerequisites": [p.to_json() for p in self.prerequisites],
                "vehicle_specification": self.category.to_json(),
                "electricity_balance": {"nominal_voltage_v": self.nominal_voltage_v, "density_kg_l": self.density_kg_l,
                                        "lower_heating_value_j_kg": self.lower_heating_value_j_kg,
                                        "limit": ELECTRICITY_BALANCE_LIMIT},
                "notes": self.notes, "warnings": self.warnings, "reference_ecu_constants": self.fitted,
                "reference_ecu_constants_given": self.fitted_given}


def fuel_economy(ps, spec: CategorySpec, transmission: str, *, intercity_file=None, nominal_v: float | None = None,
                 density_kg_l: float = DIESEL_DENSITY_KG_L,
                 lower_heating_value_j_kg: float = DIESEL_LOWER_HEATING_VALUE_J_KG, progress=None,
                 jobs: int | None = None, shift_schedule=None, strategy=None,
                 operation_check_file=None, verification_file=None, ecu_constants=None,
                 ecu=None, model=None, runs_by: str | None = None,
                 run_provenance: list | None = None) -> FuelEconomyResult:
    """The whole procedure of Ch.3 §3 for one vehicle (``transmission`` "none" for a series one).

    Gear positions (Ch.1 §11): ``shift_schedule`` a file for the city mode (and the urban segment
    of it), else for MT and AT ``strategy(ps, cycle)`` (:func:`hdhils.procedures.gears.full_load_schedule`
    by default), also for the intercity mode; with an AMT the ECU shifts unless a file is given.

    The running modes are independent: with ``jobs`` > 1 (default: the machine's cores) they run in
    that many processes, the longest first; the results are those of a run one after another.

    The prerequisites (:mod:`hdhils.procedures.prerequisites`): the operation check shown by
    ``operation_check_file`` (results ``hdhils check --results`` accepts) or run on hdhils's own
    model; the Chapter 5 verification shown by ``verification_file`` (the JSON of ``hdhils verify``).
    ``ecu_constants``: the reference ECU's constants in place of its defaults, for the runs and the
    own model's operation check alike (:mod:`hdhils.control.ecu_constants`). ``ecu``: an ECU outside
    the model, a function of the model's ``simulate`` giving the ``simulate`` of the runs
    (:class:`hdhils.fmi.ecu.FmuSimulate`); a mode any of whose runs had its commands released is
    not valid. ``model``: the provenance record of a model FMU the runs use in place of hdhils's
    model (``ecu`` then gives its ``simulate``, :func:`hdhils.cli.procedure.procedure_runs`): only a
    check of that model shows the operation check. ``runs_by``: what the runs were made with, in
    words; ``run_provenance``: the runs' provenance as the HILS loop makes them (filled during the work,
    :class:`hdhils.hil.runs.HilRuns`), which shows the HILS running of §3-3 or not."""
    from hdhils.procedures import gears, prerequisites
    from hdhils.sim import simulator

    if ps.model == "series" and shift_schedule is not None:
        raise HdhilsError(f"{shift_schedule}: a series HEV has no transmission, so no gear positions (Ch.1 §11)")

    simulate = simulator(ps.model)
    if ecu_constants:
        simulate = functools.partial(simulate, ecu_constants=ecu_constants)
    if ecu is not None:  # an ECU outside the model (hdhils.fmi.ecu.FmuSimulate): simulate -> its simulate
        simulate = ecu(simulate)
    vehicle, notes = apply_category(ps, spec, transmission)
    nominal = nominal_voltage_v(vehicle) if nominal_v is None else float(nominal_v)
    settings = dict(simulate=simulate, nominal_v=nominal, density_kg_l=density_kg_l,
                    lower_heating_value_j_kg=lower_heating_value_j_kg)
    modes = running_modes(intercity_file, intercity=spec.intercity_ratio_pct > 0.0)
    schedules = {}
    for mode in modes:
        if shift_schedule is not None and mode.name != "intercity":
            schedules[mode.name] = gears.read_shift_schedule(shift_schedule, vehicle, mode.cycle)
        elif transmission in ("MT", "AT"):
            schedules[mode.name] = (strategy or gears.full_load_schedule)(vehicle, mode.cycle)
    # before the modes: a results file with a mistake is refused before the long work
    verified = prerequisites.hils_verification(verification_file=verification_file, ps=ps)
    # the verification file read first (a mistake refused at once), then the own model's check
    checks = [prerequisites.operation_check(ps.model, operation_check_file, ecu_constants=ecu_constants,
                                            model_record=model), verified]
    results = _run_modes(vehicle, modes, transmission, settings, schedules, progress, jobs or os.cpu_count() or 1)
    checks.append(prerequisites.hils_running("Ch.3 §3-3", runs_by, run_provenance, vehicle))
    intercity_km_per_l = results["intercity"].km_per_l if "intercity" in results else math.nan  # not used at 0 %
    combined_of = [results["city"]] + ([results["intercity"]] if spec.intercity_ratio_pct > 0.0 else [])
    # a combined figure only of valid modes: one of a mode the vehicle did not run is no figure at all
    combined = combined_km_per_l(results["city"].km_per_l, intercity_km_per_l, spec.intercity_ratio_pct) \
        if all(m.valid for m in combined_of) else math.nan
    return FuelEconomyResult(ps.source, ps.model, spec, transmission, results, combined, notes, nominal,
                             density_kg_l, lower_heating_value_j_kg, checks, conversion_warnings(ps),
                             stand_ins(results, spec, transmission, shift_schedule is not None, strategy),
                             used(vehicle, ecu_constants), sorted(ecu_constants or ()))


def stand_ins(results: dict, spec: CategorySpec, transmission: str, schedule_given: bool, strategy) -> list[str]:
    """What the figures rest on in place of the official input, each with how to give the real one."""
    lines = []
    if any(m.provisional for m in results.values()):
        lines.append("intercity mode: the stand-in (80 km/h, level road, 900 s), not the official table; give "
                     "--intercity FILE")
    if transmission in ("MT", "AT"):
        which = "the intercity mode" if schedule_given else "every mode"
        program = "hdhils's full-load strategy" if strategy is None else "the strategy given"
        lines.append(f"gear positions of {which}: {program} (Ch.1 §11: the official gear-position program of "
                     "TRIAS is not public)" + ("" if schedule_given else "; give --shift-schedule FILE for the city "
                                                                          "mode"))
    if spec.width_assumed:
        lines.append(f"width {spec.width_m:g} m assumed (Ch.3 Attached Sheet 1 Table 2 prints no tractor width); "
                     "give --width-m")
    return lines


def _run_modes(vehicle, modes: list[Mode], transmission: str, settings: dict, schedules: dict, progress,
               jobs: int) -> dict:
    """``run_mode`` for every mode (gear positions from ``schedules`` by mode name), in order of
    ``modes``; in ``jobs`` forked processes if > 1. ``progress(mode, run, fraction)``, told the
    modes' order and durations by its ``plan`` if it has one when they run one after another."""
    if jobs <= 1 or len(modes) == 1 or "fork" not in multiprocessing.get_all_start_methods():
        if hasattr(progress, "plan"):
            progress.plan({m.name: m.cycle.duration_s for m in modes})
        return {m.name: run_mode(vehicle, m, transmission, progress=progress, gear_schedule=schedules.get(m.name),
                                 **settings) for m in modes}
    from hdhils.sim import warm_up

    warm_up(vehicle)  # before the fork: a cold cache is compiled once, not in every worker
    context = multiprocessing.get_context("fork")
    reports = context.Queue() if progress is not None else None
    longest_first = sorted(modes, key=lambda m: -m.cycle.duration_s)
    # the vehicle and the settings reach the workers by the fork (initargs are not pickled then; a
    # parameter set cannot be), the modes and the results by pickling
    with ProcessPoolExecutor(min(jobs, len(modes)), mp_context=context, initializer=_worker_init,
                             initargs=(reports, vehicle, transmission, settings)) as pool:
        futures = {m.name: pool.submit(_worker_run_mode, m, schedules.get(m.name)) for m in longest_first}
        while reports is not None and not all(f.done() for f in futures.values()):
            try:
                progress(*reports.get(timeout=0.2))
            except queue_module.Empty:
                pass
        return {m.name: futures[m.name].result() for m in modes}


_worker = {}


def _worker_init(reports, vehicle, transmission: str, settings: dict):
    _worker.update(reports=reports, vehicle=vehicle, transmission=transmission, settings=settings)


def _worker_run_mode(mode: Mode, gear_schedule) -> ModeResult:
    """``run_mode`` in a worker process, its progress sent to the parent's queue."""
    reports = _worker["reports"]
    progress = None if reports is None else (lambda *item: reports.put(item))
    return run_mode(_worker["vehicle"], mode, _worker["transmission"], progress=progress, gear_schedule=gear_schedule,
                    **_worker["settings"])
