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
from dataclasses import dataclass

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


def best_time_shift(ref_t, ref_speed, ref_torque, meas_t, meas_speed, meas_torque, max_shift_s: float = 5.0) -> float:
    """§9-3-1: the shift s (the measured record read at t + s) on the measured sample grid within
    +-``max_shift_s`` that minimises the squared errors of speed and torque, each over its cycle
    variance. Positive: the measured record lags the cycle."""
    step = float(np.median(np.diff(meas_t)))
    shifts = np.arange(-round(max_shift_s / step), round(max_shift_s / step) + 1) * step
    inside = [s for s in shifts if ref_t[0] + s >= meas_t[0] - 1e-9 and ref_t[-1] + s <= meas_t[-1] + 1e-9]
    if not inside:
        raise HdhilsError("the measured record does not cover the cycle at any time shift")
    vs, vt = max(np.var(ref_speed), 1e-12), max(np.var(ref_torque), 1e-12)

    def cost(s):
        e_s = resample(meas_t, meas_speed, ref_t + s) - ref_speed
        e_t = resample(meas_t, meas_torque, ref_t + s) - ref_torque
        return float(np.mean(e_s * e_s) / vs + np.mean(e_t * e_t) / vt)

    return float(min(inside, key=cost))
