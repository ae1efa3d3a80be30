"""Validation of an engine-bench run against the exhaust-gas measurement cycle (Kokujikan No. 281,
Ch.4 §9-3) and the hybrid system's work for the g/kWh (§11).

The cycle (from the HILS run, §8) gives the test engine speed and torque at 1 Hz; the bench
record gives the measured ones at its own constant rate f. Steps:

* §9-3-1 time correction: one shift of speed and torque together. :func:`best_time_shift` takes
  the shift, on the measured record's own sample grid within ``max_shift_s``, that minimises the
  sum of the squared errors of speed and torque against the cycle, each divided by its cycle's
  variance (so that neither unit outweighs the other); a positive shift means the measured
  record lags the cycle.
* §9-3-2 W_eng_act = (Σ 2π Tq Ne / (60 x 1000) x 1/f) / 3600 kWh, negative measured torque
  counted as 0 (§9-3-2-1); below 5 Hz the positive part of an interval whose torque changes sign
  is counted (the reading here: the measured power is taken as linear between samples and its
  area above zero integrated by trapezoids, the zero crossing found by interpolation).
  W_eng_ref = (Σ 2π Tqref Neref / (60 x 1000)) / 3600 over the 1 Hz cycle, its positive part (§11
  and §8-1-4 call it the integrated *positive* output). §9-3-2-2: -15 % <= 100 (W_act - W_ref) /
  W_ref <= +5 %.
* §9-3-3 regression of the measured 1 s values (the measured record read at the cycle's times
  after the shift) on the test values: a, b, SE and r² (:func:`regression`), for speed, torque
  and power; the points where the test torque is negative left out of torque and power; Table 2's
  exclusions from the cycle's flags (:func:`exclusions`).
* §9-3-4 Table 3 (:func:`table3_limits`).
* §11 W_sys = W_sys_ref x W_act / W_ref if W_act < W_ref, else W_sys_ref.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.procedures.stats import Regression, linear_regression

WORK_DIFFERENCE_RANGE_PCT = (-15.0, 5.0)  # §9-3-2-2
SIGN_CHANGE_RULE_BELOW_HZ = 5.0  # §9-3-2-1


def power_kw(speed_rpm, torque_nm):
    """Shaft power 2π Tq Ne / (60 x 1000) [kW] (§9-3-2)."""
    return 2.0 * math.pi * np.asarray(torque_nm, dtype=float) * np.asarray(speed_rpm, dtype=float) / 60000.0


def w_eng_act_kwh(speed_rpm, torque_nm, f_hz: float) -> float:
    """§9-3-2 (1) with §9-3-2-1: the measured work [kWh], negative torque as 0; below 5 Hz the
    positive part of a sign-changing interval counted (linear between samples)."""
    p = power_kw(speed_rpm, torque_nm)
    if f_hz >= SIGN_CHANGE_RULE_BELOW_HZ:
        return float(np.sum(np.maximum(p, 0.0)) / f_hz / 3600.0)
    # below 5 Hz: the power linear between samples, its area above zero (trapezoids; an interval whose
    # power changes sign counts its part above zero, the crossing found by interpolation)
    a, b = p[:-1], p[1:]
    both = np.where((a >= 0.0) & (b >= 0.0), 0.5 * (a + b), 0.0)
    change = (a > 0.0) & (b < 0.0) | (a < 0.0) & (b > 0.0)
    up = np.maximum(a, b)
    crossing = np.where(change, 0.5 * up * up / np.where(change, np.abs(a) + np.abs(b), 1.0), 0.0)
    return float(np.sum(both + crossing) / f_hz / 3600.0)


def w_eng_ref_kwh(speed_rpm, torque_nm) -> float:
    """§9-3-2 (2) over the 1 Hz cycle, its positive part (§11, §8-1-4) [kWh]."""
    return float(np.sum(np.maximum(power_kw(speed_rpm, torque_nm), 0.0)) / 3600.0)


def full_load_maxima(ps) -> tuple[float, float]:
    """(maximum shaft torque [Nm], maximum shaft output [kW]) of the set's full-load curve
    (``eg_max_trq`` over ``eg_rev``, linear between its points) for Table 3 (§9-3-4). On a segment
    T = T0 + s (n - n0) the power n T is a parabola: its largest value is at an end or at the top
    of the parabola, n = (s n0 - T0) / (2 s), where that lies inside."""
    rev = np.asarray(ps["eg_rev"], dtype=float)
    torque = np.asarray(ps["eg_max_trq"], dtype=float)
    slope = np.diff(torque) / np.diff(rev)
    with np.errstate(divide="ignore", invalid="ignore"):
        top = np.where(slope < 0.0, (slope * rev[:-1] - torque[:-1]) / (2.0 * slope), rev[:-1])
    top = np.clip(top, rev[:-1], rev[1:])
    speeds = np.concatenate((rev, top))
    return float(torque.max()), float(np.max(power_kw(speeds, np.interp(speeds, rev, torque))))


def work_difference_pct(w_act_kwh: float, w_ref_kwh: float) -> float:
    return 100.0 * (w_act_kwh - w_ref_kwh) / w_ref_kwh


def w_sys_kwh(w_sys_ref_kwh: float, w_act_kwh: float, w_ref_kwh: float) -> float:
    """§11: the hybrid system's work for the g/kWh."""
    return w_sys_ref_kwh * w_act_kwh / w_ref_kwh if w_act_kwh < w_ref_kwh else w_sys_ref_kwh


def regression(x, y) -> Regression:
    """§9-3-3 (1), (2): y = a x + b by least squares, SE and r². The document writes them as sums
    (n Σxy - Σx Σy …); :func:`hdhils.procedures.stats.linear_regression` computes the same line
    and figures from centred sums (the same algebra, less cancellation): a = ``slope``, b =
    ``intercept``, SE = ``see`` (the standard error of the estimate, n - 2), r² = ``r2``."""
    fit = linear_regression(x, y)
    if fit.n < 3:
        raise HdhilsError(f"regression needs 3 or more points, found {fit.n}")
    return fit


@dataclass(frozen=True)
class Limits:
    se_max: float
    slope: tuple[float, float]
    r2_min: float
    intercept_max: float

    def check(self, fit: Regression) -> dict[str, bool]:
        return {"se": fit.see <= self.se_max, "slope": self.slope[0] <= fit.slope <= self.slope[1],
                "r2": fit.r2 >= self.r2_min, "intercept": abs(fit.intercept) <= self.intercept_max}


def table3_limits(max_torque_nm: float, max_power_kw: float) -> dict[str, Limits]:
    """§9-3-4 Table 3 for an engine of that maximum shaft torque and output."""
    if not (max_torque_nm > 0.0 and max_power_kw > 0.0):
        raise HdhilsError(f"maximum torque and power: expected values > 0, found {max_torque_nm:g} Nm, "
                          f"{max_power_kw:g} kW")
    return {"speed": Limits(100.0, (0.95, 1.03), 0.97, 50.0),
            "torque": Limits(0.13 * max_torque_nm, (0.83, 1.03), 0.88, max(20.0, 0.02 * max_torque_nm)),
            "power": Limits(0.08 * max_power_kw, (0.89, 1.03), 0.91, max(4.0, 0.02 * max_power_kw))}


def exclusions(ref_speed, ref_torque, meas_speed, meas_torque, flags: dict) -> dict[str, np.ndarray]:
    """Which points leave which regression (True: left out): §9-3-3 (3) and Table 2. ``flags``:
    boolean arrays on the cycle's time base, any of ``full_load``, ``closed_throttle``, ``idle``,
    ``generation_fixed_point`` (missing ones are all False). Returns, per condition, its mask,
    and ``speed``/``torque``/``power``: the union for each regression."""
    n = len(ref_speed)
    flag = {k: np.asarray(flags.get(k, np.zeros(n, bool)), dtype=bool) for k in
            ("full_load", "closed_throttle", "idle", "generation_fixed_point")}
    negative = np.asarray(ref_torque) < 0.0
    conditions = {
        "negative test torque": negative,  # §9-3-3 (3): torque and power
        # Table 2, 1: at full load (maximum torque or accelerator fully open), measured != test
        "full load, torque not the test torque": flag["full_load"] & (meas_torque != ref_torque),
        # 2: closed throttle / unloaded, not idling, measured above the test torque
        "closed throttle, torque above the test torque": flag["closed_throttle"] & ~flag["idle"]
        & (meas_torque > ref_torque),
        # 3: idling with the accelerator closed, measured speed above the test speed
        "idle, speed above the test speed": flag["idle"] & flag["closed_throttle"] & (meas_speed > ref_speed),
        # 4: a series vehicle's fixed-point generation
        "fixed-point generation": flag["generation_fixed_point"],
    }
    affects = {"negative test torque": ("torque", "power"),
               "full load, torque not the test torque": ("torque", "power"),
               "closed throttle, torque above the test torque": ("torque", "power"),
               "idle, speed above the test speed": ("speed", "power"),
               "fixed-point generation": ("speed", "torque")}
    out = {name: mask for name, mask in conditions.items()}
    for item in ("speed", "torque", "power"):
        out[item] = np.zeros(n, bool)
        for name, mask in conditions.items():
            if item in affects[name]:
                out[item] |= mask
    return out


def resample(time_s, values, at_s):
    """The measured record read at ``at_s`` (linear between its samples)."""
    return np.interp(at_s, time_s, values)


MIN_SHIFT_OVERLAP = 0.5  # a shift is tried only while the record covers half the reference or more


def best_time_shift(ref_t, ref_speed, ref_torque, meas_t, meas_speed, meas_torque, max_shift_s: float = 5.0) -> float:
    """§9-3-1: the shift s (the measured record read at t + s) on the measured sample grid within
    +-``max_shift_s`` that minimises the squared errors of speed and torque, each over its cycle
    variance, over the reference points the shifted record covers. Positive: the measured record
    lags the cycle. A record that starts and ends with the cycle (as a bench records it) loses the
    seconds at one end at any shift but 0: those shifts are tried on the rest, not refused."""
    step = float(np.median(np.diff(meas_t)))
    shifts = np.arange(-round(max_shift_s / step), round(max_shift_s / step) + 1) * step
    vs, vt = max(np.var(ref_speed), 1e-12), max(np.var(ref_torque), 1e-12)

    def cost(s):
        t = ref_t + s
        inside = (t >= meas_t[0] - 1e-9) & (t <= meas_t[-1] + 1e-9)
        if inside.sum() < max(2, MIN_SHIFT_OVERLAP * ref_t.size):
            return math.inf
        e_s = resample(meas_t, meas_speed, t[inside]) - ref_speed[inside]
        e_t = resample(meas_t, meas_torque, t[inside]) - ref_torque[inside]
        return float(np.mean(e_s * e_s) / vs + np.mean(e_t * e_t) / vt)

    costs = [cost(s) for s in shifts]
    best = int(np.argmin(costs))
    if not math.isfinite(costs[best]):
        raise HdhilsError("the measured record does not cover the cycle at any time shift")
    return round(float(shifts[best]), 9)  # the grid's k x step, without its float noise


# --- the whole validation (§9-3, §11) on a cycle file and a bench record -------------------------------------

SAMPLING_TOLERANCE = 0.01  # a bench record's steps may differ from their median by 1 % (clock jitter), no more
EMISSION_COMPONENTS = ("CO", "THC", "NMHC", "CH4", "NOx", "CO2", "PM")  # Ch.4 §1
MEASURED_NAMES = ("time_s", "engine_speed_rpm", "engine_torque_nm")
ITEMS = ("speed", "torque", "power")
TABLE2 = ("full load, torque not the test torque", "closed throttle, torque above the test torque",
          "idle, speed above the test speed", "fixed-point generation")


@dataclass(frozen=True)
class BenchRecord:
    """The measured engine speed and torque at a constant rate ``f_hz``."""
    path: str
    time_s: np.ndarray
    speed_rpm: np.ndarray
    torque_nm: np.ndarray
    f_hz: float


def bench_record(record, names: dict[str, str] | None = None) -> BenchRecord:
    """The measured speed and torque of ``record`` (:class:`hdhils.records.Record`), columns named as
    ``names`` maps (``engine_speed_rpm`` -> the record's name), its sampling rate checked."""
    names = names or {}
    speed = record.column("measured engine speed", [names.get("engine_speed_rpm", "engine_speed_rpm")], "--channels")
    torque = record.column("measured engine torque", [names.get("engine_torque_nm", "engine_torque_nm")], "--channels")
    step = record.sampling_step_s(SAMPLING_TOLERANCE)
    return BenchRecord(record.path, record.time_s, speed, torque, 1.0 / step)


@dataclass
class Validation:
    """Everything §9-3 and §11 find for one bench run; the 1 s values behind the regressions."""
    time_shift_s: float
    f_hz: float
    w_eng_act_kwh: float
    w_eng_ref_kwh: float
    w_sys_ref_kwh: float
    fits: dict  # item -> Regression
    verdicts: dict  # item -> {se, slope, r2, intercept: bool}
    limits: dict  # item -> Limits
    excluded: dict  # condition -> mask on the cycle's seconds (and the union per item)
    table2: bool
    reference: dict  # item -> the cycle's 1 s values
    measured: dict  # item -> the measured 1 s values (after the shift)
    cycle_time_s: np.ndarray
    max_torque_nm: float
    max_power_kw: float
    emissions_g: dict = None
    prerequisites: list = field(default_factory=list)  # the cycle's (prerequisites.cycle_prerequisite)
    engine_stopped: str = "count"  # how the seconds with the engine stopped on both sides count
    shift_at_edge: bool = False  # the searched shift is at the window's edge: the lag may be larger
    max_shift_s: float = 5.0

    @property
    def work_difference_pct(self) -> float:
        return work_difference_pct(self.w_eng_act_kwh, self.w_eng_ref_kwh)

    @property
    def work_ok(self) -> bool:
        lo, hi = WORK_DIFFERENCE_RANGE_PCT
        return lo <= self.work_difference_pct <= hi

    @property
    def w_sys_kwh(self) -> float:
        return w_sys_kwh(self.w_sys_ref_kwh, self.w_eng_act_kwh, self.w_eng_ref_kwh)

    @property
    def emissions_g_per_kwh(self) -> dict | None:
        return None if self.emissions_g is None else {k: v / self.w_sys_kwh for k, v in self.emissions_g.items()}

    @property
    def criteria_met(self) -> bool:
        """§9-3-2 and §9-3-3: the work and every regression within Table 3."""
        return self.work_ok and all(all(v.values()) for v in self.verdicts.values())

    @property
    def passed(self) -> bool:
        """The criteria, on a cycle valid for approval (its prerequisite)."""
        return self.criteria_met and all(p.passed for p in self.prerequisites)

    def exclusion_counts(self) -> dict[str, int]:
        """Per condition, the seconds it leaves out."""
        conditions = ("negative test torque",) + (TABLE2 if self.table2 else ()) + (UNCOVERED,) \
            + ((ENGINE_STOPPED,) if self.engine_stopped == "exclude" else ())
        return {c: int(np.sum(self.excluded[c])) for c in conditions}

    def to_json(self) -> dict:
        return {"time_shift_s": self.time_shift_s, "f_hz": self.f_hz, "w_eng_act_kwh": self.w_eng_act_kwh,
                "w_eng_ref_kwh": self.w_eng_ref_kwh, "work_difference_pct": self.work_difference_pct,
                "work_range_pct": list(WORK_DIFFERENCE_RANGE_PCT), "work_ok": self.work_ok,
                "w_sys_ref_kwh": self.w_sys_ref_kwh, "w_sys_kwh": self.w_sys_kwh,
                "regression": {item: {"a": f.slope, "b": f.intercept, "se": f.see,
                                      "r2": f.r2 if math.isfinite(f.r2) else None, "n": f.n,
                                      "pass": all(self.verdicts[item].values()), "checks": self.verdicts[item],
                                      "limits": {"se_max": self.limits[item].se_max,
                                                 "a": list(self.limits[item].slope),
                                                 "r2_min": self.limits[item].r2_min,
                                                 "b_max_abs": self.limits[item].intercept_max}}
                               for item, f in self.fits.items()},
                "exclusions": self.exclusion_counts(), "table2_exclusions": self.table2,
                "engine_stopped": self.engine_stopped, "time_shift_at_window_edge": self.shift_at_edge,
                "max_torque_nm": self.max_torque_nm, "max_power_kw": self.max_power_kw,
                "emissions_g_per_kwh": self.emissions_g_per_kwh, "criteria_met": self.criteria_met,
                "prerequisites": [p.to_json() for p in self.prerequisites], "pass": self.passed,
                "valid_for_approval": self.passed}


UNCOVERED = "not covered by the record at the time shift"
ENGINE_STOPPED = "engine stopped on both sides"
STOPPED_RPM = 50.0  # below any idle: the engine is not turning
ENGINE_STOPPED_READINGS = ("count", "exclude")


def validate(cycle_time_s, cycle: dict, bench: BenchRecord, *, max_torque_nm: float, max_power_kw: float,
             time_shift_s: float | None = None, table2: bool = True, max_shift_s: float = 5.0,
             emissions_g: dict | None = None, engine_stopped: str = "count") -> Validation:
    """§9-3 and §11: ``cycle`` the columns of an ``hdhils emission-cycle`` file on ``cycle_time_s``;
    ``time_shift_s`` None searches the shift (:func:`best_time_shift`).

    The cycle's seconds that the shifted record does not cover (a record that starts and ends with
    the cycle, shifted) are left out of the regressions and of both works, and counted
    (:data:`UNCOVERED`). ``engine_stopped``: the seconds at which the engine is stopped on both
    sides (both speeds below :data:`STOPPED_RPM`; a series HEV's cycle is mostly such) "count", as
    §9-3-3 (1) regresses every second and neither (3) nor Table 2 excludes them, or "exclude" (a
    lab's stricter reading: they make the regressions trivially good); counted either way."""
    if engine_stopped not in ENGINE_STOPPED_READINGS:
        raise HdhilsError(f"engine_stopped: expected one of {', '.join(ENGINE_STOPPED_READINGS)}, found "
                          f"{engine_stopped!r}")
    limits = table3_limits(max_torque_nm, max_power_kw)
    ref_t = np.asarray(cycle_time_s, dtype=float)
    ref_n, ref_tq = cycle["engine_speed_rpm"], cycle["engine_torque_nm"]
    searched = time_shift_s is None
    if searched:
        try:
            time_shift_s = best_time_shift(ref_t, ref_n, ref_tq, bench.time_s, bench.speed_rpm, bench.torque_nm,
                                           max_shift_s)
        except HdhilsError as e:
            raise HdhilsError(f"{bench.path}: {e} (the cycle: {ref_t[0]:g}-{ref_t[-1]:g} s, the record: "
                              f"{bench.time_s[0]:g}-{bench.time_s[-1]:g} s)") from None
    half = 0.5 / bench.f_hz
    if bench.time_s[0] > ref_t[0] + half + 1e-9 or bench.time_s[-1] < ref_t[-1] - half - 1e-9:
        raise HdhilsError(f"{bench.path}: the record covers {bench.time_s[0]:g}-{bench.time_s[-1]:g} s; expected the "
                          f"whole cycle, {ref_t[0]:g}-{ref_t[-1]:g} s (a time shift may uncover seconds at an end, "
                          "not the record leave out part of the cycle)")
    at = ref_t + time_shift_s
    covered = (at >= bench.time_s[0] - 1e-9) & (at <= bench.time_s[-1] + 1e-9)
    if covered.sum() < max(2, MIN_SHIFT_OVERLAP * ref_t.size):
        raise HdhilsError(f"{bench.path}: at the time shift {time_shift_s:+g} s the record covers less than half of "
                          f"the cycle ({bench.time_s[0]:g}-{bench.time_s[-1]:g} s against {at[0]:g}-{at[-1]:g} s)")
    start, end = at[covered][0], at[covered][-1]
    inside = (bench.time_s >= start - half) & (bench.time_s <= end + half)
    w_act = w_eng_act_kwh(bench.speed_rpm[inside], bench.torque_nm[inside], bench.f_hz)
    meas_n = resample(bench.time_s, bench.speed_rpm, at)
    meas_tq = resample(bench.time_s, bench.torque_nm, at)
    flags = {k: np.asarray(cycle[k]) > 0.5 for k in ("full_load", "closed_throttle", "idle", "generation_fixed_point")}
    excluded = exclusions(ref_n, ref_tq, meas_n, meas_tq, flags)
    if not table2:  # only §9-3-3 (3)'s own: the negative test torque, out of torque and power
        negative = excluded["negative test torque"]
        excluded.update(speed=np.zeros(ref_t.size, bool), torque=negative.copy(), power=negative.copy())
    stopped = (np.abs(ref_n) < STOPPED_RPM) & (np.abs(meas_n) < STOPPED_RPM)
    excluded[UNCOVERED], excluded[ENGINE_STOPPED] = ~covered, stopped & covered
    for item in ITEMS:
        excluded[item] = excluded[item] | ~covered | (stopped if engine_stopped == "exclude" else False)
    reference = {"speed": ref_n, "torque": ref_tq, "power": power_kw(ref_n, ref_tq)}
    measured = {"speed": meas_n, "torque": meas_tq, "power": power_kw(meas_n, meas_tq)}
    fits, verdicts = {}, {}
    for item in ITEMS:
        keep = ~excluded[item]
        try:
            fits[item] = regression(reference[item][keep], measured[item][keep])
        except HdhilsError as e:
            raise HdhilsError(f"{bench.path}: {item} regression (§9-3-3): {e}") from None
        verdicts[item] = limits[item].check(fits[item])
    at_edge = searched and abs(time_shift_s) >= max_shift_s - 0.5 / bench.f_hz
    return Validation(float(time_shift_s), bench.f_hz, w_act, w_eng_ref_kwh(ref_n[covered], ref_tq[covered]),
                      float(cycle["system_work_kwh"][-1]), fits, verdicts, limits, excluded, table2, reference,
                      measured, ref_t, float(max_torque_nm), float(max_power_kw), emissions_g,
                      engine_stopped=engine_stopped, shift_at_edge=bool(at_edge), max_shift_s=max_shift_s)


def read_emissions(path) -> dict[str, float]:
    """The emission masses of a bench run (§10): a CSV with ``component`` (CO, THC, NMHC, CH4, NOx,
    CO2, PM) and ``mass_g`` columns, one row per component measured."""
    from hdhils.csvio import read_csv

    table = read_csv(path, numeric=["mass_g"], text_columns=["component"])
    known = {c.lower(): c for c in EMISSION_COMPONENTS}
    masses = {}
    for k, (name, mass) in enumerate(zip(table.cells["component"], table.columns["mass_g"])):
        if name not in known:
            raise HdhilsError(f"{table.where(k)}: column 'component': expected one of {', '.join(EMISSION_COMPONENTS)}, "
                              f"found {name!r}")
        if known[name] in masses:
            raise HdhilsError(f"{table.where(k)}: component {known[name]} given twice")
        if mass < 0.0:
            raise HdhilsError(f"{table.where(k)}: column 'mass_g': expected a mass >= 0, found {mass:g}")
        masses[known[name]] = float(mass)
    return masses
