"""Verification of the HILS system against the actual vehicle (Kokujikan No. 281, Ch.5).

Two vehicle tests (§4-2): the one heap of JE05 (its 1st to 121st second) and the whole of JE05,
each measured every 0.2 s or faster (§4-3). The HILS side of each is either given (a run of the
user's HILS) or run here with the same parameters (§5-1): the one heap driven by the measured
manipulation quantities (accelerator, brake and, parallel, gear and clutch) as dot-sequential
commands, the whole JE05 by the driver model on the measured vehicle speed (or JE05's) with the
measured gear positions (§5-2). Then:

* §6-1 (one heap): r² of the two sides per Table 1: vehicle speed or engine speed >= 0.97; motor
  torque and output, engine torque and output, storage-device output >= 0.88;
* §6-2 (whole JE05): r² of vehicle or engine speed >= 0.97 and of engine torque >= 0.88 (judged for
  the emission test only, §6-2-4), W_eng_HILS / W_eng_vehicle >= 0.97, FE_HILS / FE_vehicle <= 1.03
  (both FE by the fuel efficiency calculation-assisting program over each side's engine operating
  points, §6-2-2 (2)), and |dE_HILS - dE_vehicle| / C < 0.003 (§6-2-3).

Decisions where the document is silent (docs/verification.md has them all):

* "Vehicle speed or engine revolution speed": both r² are computed and shown; the item holds when
  either does.
* The one-sided limits of Table 2 are read as written: the HILS may do more engine work than the
  vehicle but not less than 97 % of it, and give a fuel economy at most 3 % above the vehicle's
  (a HILS that is pessimistic on both passes).
* Time alignment: a HILS run given is placed on the record's clock, its first sample at the
  record's first (both start the test condition). The comparison grid is the record's own samples
  (every 0.2 s or faster, §4-3) that the HILS run covers, the HILS run read there linearly: the
  figures do not depend on the rate the HILS logs at (on the HILS side's samples, a 50 Hz log's
  torque ringing that a 5 Hz record cannot show gave motor torque r² 0.902 where a 5 Hz log of the
  same run gave 0.989). No lag is searched by default (Ch.5 is silent, and a search can only raise
  the r²); ``--max-lag-s S`` searches the record's lag within +-S s on its own samples that best
  fits vehicle and engine speed together (:func:`hdhils.procedures.emission_validation.best_time_shift`,
  positive when the record lags the HILS), and the r² at lag 0 are shown beside those it moved.
* Ch.5 §7's further verification for the fuel economy test ("a method specified separately") is a
  prerequisite of a fuel verification, always "not shown": the method is not in the document.
* dE of each side from its own storage current: dAh = integral of the current (discharge > 0)
  [Ah], dE = dAh x V_nominal x 3600 J (V_nominal as in Ch.3), C from the HILS side's fuel.
* Engine torque not measured: from the set's torque map (Ch.2 §3-5, ``eg_tq_map``) at the measured
  speed and ``engine_command_pct`` (§6-2-2 (1) "calculated by using ... the engine torque
  characteristics acquired pursuant to Chapter 2"); said in the output.
* The initial SOC of a run made here: the record's ``ress_soc_pct`` at its first sample if given,
  else the set's ``initial_batt_capacity``.
* A HILS side run by hdhils is hdhils's model with the reference ECU model (SILS), not a HILS with
  the vehicle's actual ECU: the criteria are evaluated, but the result is not valid for approval.
* §6-2-4 (1) and (2), under which an engine torque r² below 0.88 may still be deemed verified, are
  not applied (they rest on emission masses or on a judgement of fixed-point operation): the
  torque is judged as measured, which may refuse what the document would grant, never the reverse.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.procedures import prerequisites
from hdhils.procedures.emission_validation import best_time_shift, power_kw
from hdhils.procedures.fuel_economy import run_name
from hdhils.procedures.stats import linear_regression

ONE_HEAP_S = (1.0, 121.0)  # §4-2 (1)
MAX_PERIOD_S = 0.2  # §4-3
# the gears of the entire JE05's HILS run. §5-1: "the same gear positions (except the difference in
# gear positions involved in gear change operations) as those in the actual vehicle test shall be
# used": the record's, imposed (the default; an MT's or AT's must be, Ch.1 §11 (1)); or an AMT's
# ECU shifting on its own (Ch.1 §11 (2)), §5-1's gear comparison then judging its positions
FULL_GEARS = {"record": "measured gears", "ecu": "ECU's own gears"}
SHIFT_MARGIN_S = 1.0  # §6-1, §6-2-1: the gear change and one second before and after may be omitted
TABLE1_R2 = {"speed": 0.97, "motor_torque": 0.88, "motor_output": 0.88, "engine_torque": 0.88,
             "engine_output": 0.88, "storage_output": 0.88}
TABLE2_R2 = {"speed": 0.97, "engine_torque": 0.88}
WORK_RATIO_MIN, FE_RATIO_MAX, BALANCE_LIMIT = 0.97, 1.03, 0.003  # Table 2, §6-2-3
PURPOSES = ("fuel", "emission")

REQUIRED = ("speed_kmh", "engine_speed_rpm", "motor_speed_rpm", "motor_torque_nm", "ress_voltage_v",
            "ress_current_a", "accelerator_pct", "brake_pct")
PARALLEL_ONLY = ("gear", "clutch_pct")
OPTIONAL = ("engine_torque_nm", "engine_command_pct", "system_speed_rpm", "system_torque_nm", "ress_soc_pct")
NAMES = ("time_s", *REQUIRED, *PARALLEL_ONLY, *OPTIONAL)
# the same quantities in the channels hdhils simulate writes
HILS_NAMES = {"parallel": {"speed_kmh": "Speed_Out", "engine_speed_rpm": "Ne_rpm_Out", "engine_torque_nm": "Eng_Tq",
                           "motor_speed_rpm": "Motor_Rev", "motor_torque_nm": "Motor_Tq",
                           "ress_voltage_v": "RESS_Voltage", "ress_current_a": "RESS_Current", "gear": "shift_p",
                           "clutch_pct": "CL_q_1"},
              "series": {"speed_kmh": "Vehicle_Speed", "engine_speed_rpm": "Eng_Ne", "engine_torque_nm": "EgDriveTq",
                         "motor_speed_rpm": "Motor_Speed", "motor_torque_nm": "Motor_Tq",
                         "ress_voltage_v": "RESS_Voltage", "ress_current_a": "RESS_Current"}}


@dataclass(frozen=True)
class Side:
    """One side of the comparison: its time base and quantities by the names of :data:`NAMES`."""
    source: str
    time_s: np.ndarray
    columns: dict
    notes: tuple = ()

    def items(self) -> dict[str, np.ndarray]:
        """The compared quantities: speeds, torques and outputs [kW]."""
        c = self.columns
        return {"vehicle_speed": c["speed_kmh"], "engine_speed": c["engine_speed_rpm"],
                "motor_torque": c["motor_torque_nm"], "motor_output": power_kw(c["motor_speed_rpm"],
                                                                               c["motor_torque_nm"]),
                "engine_torque": c["engine_torque_nm"], "engine_output": power_kw(c["engine_speed_rpm"],
                                                                                  c["engine_torque_nm"]),
                "storage_output": c["ress_voltage_v"] * c["ress_current_a"] / 1000.0}


def read_measured(path, ps, names: dict | None = None) -> Side:
    """A vehicle test record (§4-3): CSV, Parquet or MDF4, sampled every 0.2 s or faster at a
    constant rate, with the columns of :data:`REQUIRED` (``gear`` and ``clutch_pct`` for a parallel
    vehicle, none for a series one) named as ``names`` maps."""
    from hdhils.records import read_record

    names = names or {}
    record = read_record(path, time_names=(names.get("time_s", "time_s"),))
    name = lambda ours: names.get(ours, ours)  # noqa: E731
    model = ps.model
    if model == "series":
        for ours in PARALLEL_ONLY:
            if name(ours) in record.columns:
                raise HdhilsError(f"{path}:1: column {name(ours)!r}: a series HEV has no gears or clutch (Ch.1 §11)")
    wanted = REQUIRED + (PARALLEL_ONLY if model == "parallel" else ())
    columns = {ours: record.column(ours, [name(ours)], "--channels") for ours in wanted}
    columns.update({ours: record.columns[name(ours)] for ours in OPTIONAL if name(ours) in record.columns})
    step = record.sampling_step_s()
    if step > MAX_PERIOD_S + 1e-9:
        raise HdhilsError(f"{path}: sampled every {step:g} s; expected {MAX_PERIOD_S:g} s or less (Ch.5 §4-3)")
    notes = []
    if "engine_torque_nm" not in columns:
        if "engine_command_pct" not in columns:
            raise HdhilsError(f"{path}:1: no engine torque: give an engine_torque_nm column, or engine_command_pct "
                              "for the torque from the engine's map (Ch.5 §6-2-2 (1))")
        from hdhils.maps import Table

        columns["engine_torque_nm"] = Table.from_parameters(ps, "eg_tq_map")(columns["engine_speed_rpm"],
                                                                              columns["engine_command_pct"])
        notes.append("the vehicle's engine torque from the set's torque map eg_tq_map at the measured speed and "
                     "engine command (Ch.5 §6-2-2 (1))")
    if model == "parallel":
        axis = np.asarray(ps["shift_p"], dtype=float)
        for k in np.flatnonzero(~np.isin(columns["gear"], axis))[:1]:
            raise HdhilsError(f"{record.where(k)}: column {name('gear')!r}: gear {columns['gear'][k]:g} is not one of "
                              f"the vehicle's ({', '.join(f'{g:g}' for g in axis)}, shift_p)")
    return Side(str(path), record.time_s, columns, tuple(notes))


def read_hils(path, model: str) -> Side:
    """A HILS run of the user's own system: the channels ``hdhils simulate`` writes, or the
    names of :data:`NAMES`."""
    from hdhils.records import read_record

    record = read_record(path)
    columns = {}
    for ours, theirs in HILS_NAMES[model].items():
        columns[ours] = record.column(ours, [theirs, ours])
    return Side(str(path), record.time_s, columns)


def _covers(side: Side, start_s: float, end_s: float, what: str) -> None:
    if side.time_s[0] > start_s + 1e-6 or side.time_s[-1] < end_s - 1e-6:
        raise HdhilsError(f"{side.source}: the record covers {side.time_s[0]:g}-{side.time_s[-1]:g} s; expected "
                          f"{what}, {end_s - start_s:g} s")


def check_records(one_heap: Side, full: Side, hils_one_heap: Side | None, hils_full: Side | None) -> None:
    """Before any run: each record covers its test condition (§4-2), the HILS runs are both given
    or neither."""
    length = ONE_HEAP_S[1] - ONE_HEAP_S[0]
    _covers(one_heap, one_heap.time_s[0], one_heap.time_s[0] + length, f"the one heap of JE05 ({ONE_HEAP_S[0]:g} to "
                                                                         f"{ONE_HEAP_S[1]:g} s)")
    _covers(full, full.time_s[0], full.time_s[0] + 1829.0, "the whole of JE05")
    if (hils_one_heap is None) != (hils_full is None):
        raise HdhilsError("--hils-one-heap and --hils-full: give both HILS runs, or neither (hdhils runs them)")


def run_one_heap(ps, measured: Side, simulate=None, by: str = "hdhils's model", progress=None) -> Side:
    """§5-2 (1): the model driven by the measured accelerator, brake (and gear, clutch) as
    dot-sequential commands (:mod:`hdhils.control.pedals`), on the record's time base from 0 s;
    ``simulate`` another model's (:func:`hdhils.cli.procedure.procedure_runs`), ``by`` what ran,
    ``progress(fraction)`` as the run goes."""
    from hdhils.control.pedals import DriverCommands
    from hdhils.sim import drive

    c, t = measured.columns, measured.time_s - measured.time_s[0]
    parallel = ps.model == "parallel"
    commands = DriverCommands(t, c["accelerator_pct"], c["brake_pct"], np.zeros(t.size),
                              c["gear"] if parallel else None, c["clutch_pct"] if parallel else None, measured.source)
    run = drive(ps.model, ps, commands, simulate, soc_pct=_initial_soc(ps, measured),
                log_rate_hz=_log_rate_hz(measured), progress=progress, **run_name(simulate, "one-heap"))
    return _run_side(ps.model, run, measured.time_s[0], f"{by}, driven by the one heap's measured manipulation "
                                                         "quantities (Ch.5 §5-2 (1))")


def run_full(ps, measured: Side, reference_speed: str = "je05", simulate=None, by: str = "hdhils's model",
             gears: str = "record", progress=None) -> Side:
    """§5-2 (2): the driver model on JE05's speed (``reference_speed`` "measured": the record's)
    with the measured gear positions (parallel; ``gears`` "ecu": the ECU's own, see
    :data:`FULL_GEARS`), on the record's time base from 0 s; ``simulate`` and ``by`` as for
    :func:`run_one_heap`, ``progress`` too.

    JE05 by default: §5-2 (2) allows "the actual vehicle speed or reference vehicle speed", and a
    measured speed carries the vehicle's own transients, which a driver model then chases. The
    embedded parallel vehicle's own JE05 run taken as the record and re-driven: on JE05, W ratio
    0.9999, engine speed r² 0.999, torque 0.94; on its measured speed, W 1.050, torque 0.80 — at
    each downshift the logged speed rings by +-3 km/h within 2 s (the driveline's torsion), and
    following it costs 8.6 % more positive and 21 % more negative tractive work."""
    from hdhils.sim import simulator

    c, t = measured.columns, measured.time_s - measured.time_s[0]
    # on the record's time base either way: JE05's 1 s points read there (as the driver model reads any
    # trace, linearly), so that the gears are the record's at its own rate; on JE05's 1 s points the
    # gears changed up to 1 s late (engine speed r² 0.954, torque 0.689 against the model's own run)
    t_ref = t
    v_ref = np.interp(t, *_je05()) if reference_speed == "je05" else c["speed_kmh"]
    options = {"soc_pct": _initial_soc(ps, measured), "log_rate_hz": _log_rate_hz(measured), "progress": progress,
               **run_name(simulate, "full")}
    if gears not in FULL_GEARS:
        raise HdhilsError(f"gears: expected one of {', '.join(FULL_GEARS)}, found {gears!r}")
    if ps.model == "parallel" and gears == "record":
        options["gear_schedule"] = c["gear"]
    run = (simulate or simulator(ps.model))(ps, t_ref, v_ref, **options)
    return _run_side(ps.model, run, measured.time_s[0], f"{by}, the driver model on the "
                                                         f"{'JE05' if reference_speed == 'je05' else 'measured'} "
                                                         f"vehicle speed with the {FULL_GEARS[gears]} (Ch.5 §5-2 (2))")


def _je05():
    from hdhils.cycles import load_cycle

    je05 = load_cycle("je05")
    return je05.time_s, je05.speed_kmh


def _log_rate_hz(measured: Side, least_hz: float = 10.0) -> float:
    """A run made here logs at the record's rate times the smallest whole number that reaches
    ``least_hz``: the comparison is on the record's samples, where a run logged slower would be
    read between its samples (at 10 Hz, a 50 Hz record's one heap gave the motor torque r² 0.924
    instead of 0.956), and the electricity balance integrates the logged current, which 5 Hz
    samples do worse than 10 Hz ones (|dE| / C 0.0057 instead of 0.0008 on the example)."""
    step = round(float(np.median(np.diff(measured.time_s))) / 0.0005) * 0.0005  # whole 0.5 ms steps
    return math.ceil(least_hz * step - 1e-9) / step


def _initial_soc(ps, measured: Side) -> float:
    soc = measured.columns.get("ress_soc_pct")
    return float(soc[0]) if soc is not None else float(ps["initial_batt_capacity"])


def _run_side(model: str, run, t0: float, source: str) -> Side:
    columns = {ours: run.channels[theirs] for ours, theirs in HILS_NAMES[model].items()}
    return Side(source, run.time_s + t0, columns)


@dataclass
class Item:
    name: str
    r2: float
    limit: float
    judged: bool = True  # False: reported, not part of the verdict (engine torque for fuel, §6-2-4)

    @property
    def passed(self) -> bool:
        return self.r2 >= self.limit

    def to_json(self) -> dict:
        return {"r2": self.r2 if math.isfinite(self.r2) else None, "limit": self.limit,
                "pass": self.passed if self.judged else None, "judged": self.judged}


@dataclass
class Comparison:
    """One test condition: the two sides on one grid, the r² items and (whole JE05) the ratios."""
    condition: str
    lag_s: float
    time_s: np.ndarray  # the comparison grid: the record's samples the HILS run covers (the record's clock)
    hils: dict  # item -> values on the grid (the HILS run read at t - lag)
    vehicle: dict  # item -> the record's values on the grid
    omitted: np.ndarray  # grid points left out (gear changes and 1 s around them)
    items: dict  # name -> Item
    ratios: dict = field(default_factory=dict)  # name -> (value, limit, passed, text)
    items_at_zero_lag: dict | None = None  # with a lag found: the items without it
    gear_mismatches: int | None = None  # grid points whose HILS gear is not the record's (§5-1); None: no gears

    @property
    def passed(self) -> bool:
        speed = [self.items[k] for k in ("vehicle_speed", "engine_speed")]
        others = [i for k, i in self.items.items() if k not in ("vehicle_speed", "engine_speed") and i.judged]
        return any(i.passed for i in speed) and all(i.passed for i in others) and \
            all(r[2] for r in self.ratios.values()) and not self.gear_mismatches

    def to_json(self) -> dict:
        doc = {"items": {k: i.to_json() for k, i in self.items.items()}, "lag_s": self.lag_s,
               "items_at_zero_lag": None if self.items_at_zero_lag is None else
               {k: i.to_json() for k, i in self.items_at_zero_lag.items()},
               "omitted_points": int(self.omitted.sum()), "points": int(self.time_s.size),
               "speed_item": "vehicle speed or engine speed: either r2 >= 0.97"}
        doc.update({k: v[0] for k, v in self.ratios.items()})
        doc.update({f"{k}_pass": v[2] for k, v in self.ratios.items()})
        if self.gear_mismatches is not None:
            doc.update(gear_mismatch_points=self.gear_mismatches, gears_pass=self.gear_mismatches == 0)
        return {**doc, "pass": self.passed}


def compare(condition: str, hils: Side, measured: Side, limits: dict, omit_shifts: bool,
            judged: tuple = (), max_lag_s: float = 0.0) -> Comparison:
    """The two sides of one test condition on the record's own samples that the HILS run covers, the
    HILS run read there linearly (so that the figures do not depend on the HILS log's rate); the
    r² of each item of ``limits`` (``judged``: those in the verdict; all if empty). With
    ``max_lag_s`` > 0 the record's lag within +-``max_lag_s`` that best fits vehicle and engine speed
    is searched (:func:`hdhils.procedures.emission_validation.best_time_shift`) and the items at
    lag 0 are kept beside (``items_at_zero_lag``)."""
    lag = 0.0
    if max_lag_s > 0.0:
        lag = best_time_shift(hils.time_s, hils.columns["speed_kmh"], hils.columns["engine_speed_rpm"],
                              measured.time_s, measured.columns["speed_kmh"], measured.columns["engine_speed_rpm"],
                              max_lag_s)

    def at(shift: float):
        on_hils = measured.time_s - shift
        inside = (on_hils >= hils.time_s[0] - 1e-9) & (on_hils <= hils.time_s[-1] + 1e-9)
        t = measured.time_s[inside]
        m = {k: v[inside] for k, v in measured.items().items()}
        h = {k: np.interp(t - shift, hils.time_s, v) for k, v in hils.items().items()}
        omitted = _near_gear_changes(measured, t) if omit_shifts and "gear" in measured.columns else \
            np.zeros(t.size, bool)
        items = {}
        for name, limit in limits.items():
            for key in (("vehicle_speed", "engine_speed") if name == "speed" else (name,)):
                fit = linear_regression(m[key][~omitted], h[key][~omitted])
                items[key] = Item(key, fit.r2, limit, not judged or name in judged)
        return t, h, m, omitted, items

    t, h, m, omitted, items = at(lag)
    comparison = Comparison(condition, lag, t, h, m, omitted, items)
    if "gear" in hils.columns and "gear" in measured.columns:
        comparison.gear_mismatches = gear_mismatches(hils, measured, t, lag)
    if lag != 0.0:
        comparison.items_at_zero_lag = at(0.0)[4]
    return comparison


def gear_mismatches(hils: Side, measured: Side, at_s, lag_s: float = 0.0) -> int:
    """§5-1: "the same gear positions (except the difference in gear positions involved in gear
    change operations) as those in the actual vehicle test": the points of ``at_s`` (the record's
    clock) where the HILS's gear (held from its last sample at or before, read at t - lag) is not
    the record's, outside 1 s around each change of the record's gear (the gear change operation,
    as §6-1 omits it)."""
    t_m, g_m = measured.time_s, measured.columns["gear"]
    k = np.clip(np.searchsorted(t_m, at_s + 1e-9) - 1, 0, t_m.size - 1)
    j = np.clip(np.searchsorted(hils.time_s, at_s - lag_s + 1e-9) - 1, 0, hils.time_s.size - 1)
    differ = hils.columns["gear"][j] != g_m[k]
    for change in t_m[1:][np.diff(g_m) != 0]:
        differ &= np.abs(at_s - change) > SHIFT_MARGIN_S
    return int(np.sum(differ))


def _near_gear_changes(measured: Side, at_s) -> np.ndarray:
    """§6-1, §6-2-1: inside a gear change of the record (clutch disengagement to engagement) or
    within 1 s of one."""
    from hdhils.procedures.emission_cycle import gear_change_mask, true_runs

    c = measured.columns
    out = np.zeros(np.size(at_s), bool)
    for start, end in true_runs(gear_change_mask(measured.time_s, c["clutch_pct"], c["gear"], c["speed_kmh"])):
        out |= (at_s >= measured.time_s[start] - SHIFT_MARGIN_S) & (at_s <= measured.time_s[end - 1] + SHIFT_MARGIN_S)
    return out


def positive_work_kwh(side: Side) -> float:
    """The positive engine work of a side [kWh] (trapezoids over its samples)."""
    p = np.maximum(power_kw(side.columns["engine_speed_rpm"], side.columns["engine_torque_nm"]), 0.0)
    return float(np.trapezoid(p, side.time_s) / 3600.0)


def delta_e_j(side: Side, nominal_v: float) -> float:
    """dE = dAh x V_nominal x 3600 [J], dAh the integral of the storage current (discharge > 0)."""
    return float(np.trapezoid(side.columns["ress_current_a"], side.time_s) / 3600.0) * nominal_v * 3600.0


@dataclass
class VerificationResult:
    vehicle: str
    model: str
    purpose: str
    one_heap: Comparison
    full: Comparison
    fe_hils_km_per_l: float
    fe_vehicle_km_per_l: float
    hils_given: bool
    notes: list
    prerequisites: list
    warnings: list = field(default_factory=list)  # physically impossible maps of the set (params.plausibility)
    stand_ins: list = field(default_factory=list)

    @property
    def criteria_met(self) -> bool:
        return self.one_heap.passed and self.full.passed

    @property
    def passed(self) -> bool:
        return self.criteria_met and all(p.passed for p in self.prerequisites)

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "model": self.model, "purpose": self.purpose,
                "one_heap": self.one_heap.to_json(),
                "full": {**self.full.to_json(), "fe_hils_km_per_l": self.fe_hils_km_per_l,
                         "fe_vehicle_km_per_l": self.fe_vehicle_km_per_l},
                "hils_side": "given" if self.hils_given else "run by hdhils (SILS with the reference ECU model)",
                "criteria_met": self.criteria_met, "prerequisites": [p.to_json() for p in self.prerequisites],
                "notes": self.notes, "warnings": self.warnings, "pass": self.passed,
                "valid_for_approval": self.passed}


def hils_side_prerequisite(ps, given: dict | None, by: str = prerequisites.SILS_RUNS) -> prerequisites.Prerequisite:
    """Ch.5 §5-1: the HILS side is the HILS system of Ch.1 with the actual ECU, shown by each run's
    provenance (``given``: condition -> the run's provenance record, or the reason it has none;
    :func:`hdhils.procedures.prerequisites.hils_run_reasons`; a HIL run made here, its log kept). A
    run made here without the HILS loop (hdhils's model, FMUs: ``by``) does not show it."""
    name = ("the HILS side is the HILS system under verification (actual ECU)", "HILS side", "Ch.5 §5-1, Ch.1 §3-4")
    if not given:
        return prerequisites.Prerequisite(*name, prerequisites.NOT_SHOWN,
                                          f"the HILS side was run here with {by}, not the HILS system with the "
                                          "actual ECU over CAN; give --hils-one-heap and "
                                          "--hils-full, your HILS's runs of the two conditions")
    problems = []
    for key, prov in given.items():
        reasons = [prov] if isinstance(prov, str) else prerequisites.hils_run_reasons(prov, ps)
        if reasons:
            problems.append(f"{key.removeprefix('hils_').replace('_', ' ')}: {'; '.join(reasons)}")
    if problems:
        return prerequisites.Prerequisite(*name, prerequisites.NOT_SHOWN, " / ".join(problems))
    return prerequisites.Prerequisite(*name, prerequisites.PASS, "both runs are valid real-time hdhils hil runs of "
                                                                 "this parameter set against an actual ECU over CAN")


def further_verification() -> prerequisites.Prerequisite:
    """Ch.5 §7: "For the time being, when the fuel economy test pursuant to Chapter 3 is used, ...
    further verification shall be performed according to a method specified separately": the
    method is in neither the document nor this tool."""
    return prerequisites.Prerequisite(
        "further verification for the fuel economy test, by a method specified separately", "further verification",
        "Ch.5 §7", prerequisites.NOT_SHOWN,
        "Ch.5 §7 asks it for the fuel economy test 'according to a method specified separately', a method that "
        "Kokujikan No. 281 does not give: not in this tool")


def verify(ps, one_heap: Side, full: Side, *, hils_one_heap: Side | None = None, hils_full: Side | None = None,
           reference_speed: str = "je05", purpose: str = "fuel", omit_shifts: bool = False,
           nominal_v: float | None = None, density_kg_l: float | None = None,
           lower_heating_value_j_kg: float | None = None, hils_provenance: dict | None = None,
           max_lag_s: float = 0.0, simulate=None, by: str = prerequisites.SILS_RUNS,
           full_gears: str = "record", progress=None) -> VerificationResult:
    """Ch.5 §5 and §6 on the two vehicle tests (see the module). ``hils_provenance``: for the HILS
    runs given, condition (``hils_one_heap``, ``hils_full``) -> the run's provenance record, or the
    reason it has none (:func:`hils_side_prerequisite`). ``simulate``, ``by``: the HILS side run
    here by another model or ECU (FMUs, :func:`hdhils.cli.procedure.procedure_runs`) and what it is;
    ``full_gears`` the entire JE05's gears (:data:`FULL_GEARS`); ``progress(condition)`` gives the
    ``progress(fraction)`` of that condition's run made here ("one heap", "entire JE05")."""
    from hdhils.procedures.fuel import (DIESEL_DENSITY_KG_L, DIESEL_LOWER_HEATING_VALUE_J_KG,
                                        fuel_from_operating_points)
    from hdhils.procedures.fuel_economy import nominal_voltage_v

    if purpose not in PURPOSES:
        raise HdhilsError(f"purpose must be one of {', '.join(PURPOSES)}, found {purpose!r}")
    check_records(one_heap, full, hils_one_heap, hils_full)
    given = hils_one_heap is not None
    if given:  # a HILS run of the condition from its start, on the record's clock (its own may start at 0 s)
        hils_one_heap, hils_full = (Side(h.source, h.time_s - h.time_s[0] + m.time_s[0], h.columns, h.notes)
                                    for h, m in ((hils_one_heap, one_heap), (hils_full, full)))
    else:
        show = progress or (lambda condition: None)
        hils_one_heap, hils_full = run_one_heap(ps, one_heap, simulate, by, show("one heap")), \
            run_full(ps, full, reference_speed, simulate, by, full_gears, show("entire JE05"))
    first = compare("one heap of JE05 (Ch.5 §6-1, Table 1)", hils_one_heap, one_heap, TABLE1_R2, omit_shifts,
                    max_lag_s=max_lag_s)
    judged = ("speed", "engine_torque") if purpose == "emission" else ("speed",)
    overall = compare("entire JE05 (Ch.5 §6-2, Table 2)", hils_full, full, TABLE2_R2, omit_shifts, judged,
                      max_lag_s)
    rho = DIESEL_DENSITY_KG_L if density_kg_l is None else density_kg_l
    hu = DIESEL_LOWER_HEATING_VALUE_J_KG if lower_heating_value_j_kg is None else lower_heating_value_j_kg
    fe = {}
    for key, side in (("hils", hils_full), ("vehicle", full)):
        c = side.columns
        fe[key] = fuel_from_operating_points(ps, side.time_s, c["engine_speed_rpm"], c["engine_torque_nm"],
                                             c["speed_kmh"])
    work_ratio = positive_work_kwh(hils_full) / positive_work_kwh(full)
    fe_ratio = fe["hils"].km_per_l / fe["vehicle"].km_per_l
    v_nom = nominal_voltage_v(ps) if nominal_v is None else nominal_v
    c_j = fe["hils"].fuel_l * rho * hu
    balance = abs(delta_e_j(hils_full, v_nom) - delta_e_j(full, v_nom)) / c_j if c_j > 0 else math.inf
    overall.ratios = {"work_ratio": (work_ratio, WORK_RATIO_MIN, work_ratio >= WORK_RATIO_MIN,
                                     "W_eng_HILS / W_eng_vehicle >= 0.97"),
                      "fe_ratio": (fe_ratio, FE_RATIO_MAX, fe_ratio <= FE_RATIO_MAX, "FE_HILS / FE_vehicle <= 1.03"),
                      "balance": (balance, BALANCE_LIMIT, balance < BALANCE_LIMIT,
                                  "|dE_HILS - dE_vehicle| / C < 0.003")}
    notes = [*one_heap.notes, *full.notes]
    if purpose == "fuel":
        notes.append("engine torque r² reported, not judged: the fuel economy test (Ch.5 §6-2-4)")
    notes.append(f"V_nominal {v_nom:g} V, rho {rho:g} kg/L, Hu {hu:g} J/kg (§6-2-3)")
    from hdhils.params.plausibility import conversion_warnings

    return VerificationResult(ps.source, ps.model, purpose, first, overall, fe["hils"].km_per_l,
                              fe["vehicle"].km_per_l, given, notes,
                              [hils_side_prerequisite(ps, (hils_provenance or {"hils_one_heap": "no provenance given",
                                                                              "hils_full": "no provenance given"})
                                                      if given else None, by)]
                              + ([further_verification()] if purpose == "fuel" else []),
                              conversion_warnings(ps))
