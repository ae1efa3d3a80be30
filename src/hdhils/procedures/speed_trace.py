"""Allowable errors in speed and time during the simulated running (Kokujikan No. 281, Ch.3 §3-3,
Table 1, Fig. 1).

The simulated speed must stay inside the band of the reference speed widened by +-2.0 km/h in
speed and +-1.0 s in time: at time t the band is

    lower(t) = min(ref(tau) for tau in [t - 1, t + 1]) - 2.0 km/h
    upper(t) = max(ref(tau) for tau in [t - 1, t + 1]) + 2.0 km/h

with the reference linear between its samples. A run may leave the band (Table 1) if each
deviation lasts 1.0 s or less and their total is 2.0 s or less; deviations at starts and gear
changes are left out of the total (``excluded``), and a deviation below the band while the
accelerator is fully depressed does not count (``exempt``, the vehicle cannot go faster).
Durations are counted in samples of the run: a deviation of k samples lasts k * dt.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.errors import HdhilsError

SPEED_TOLERANCE_KMH = 2.0  # Ch.3 §3-3
TIME_TOLERANCE_S = 1.0  # Ch.3 §3-3
ONE_DEVIATION_MAX_S = 1.0  # Ch.3 Table 1, item 1
CUMULATIVE_DEVIATION_MAX_S = 2.0  # Ch.3 Table 1, item 2


@dataclass(frozen=True)
class Deviation:
    start_s: float
    duration_s: float
    side: str  # "above" or "below" the band
    worst_kmh: float  # furthest distance outside the band
    excluded: bool  # at a start or gear change: not in the cumulative total

    def to_json(self) -> dict:
        return {"start_s": self.start_s, "duration_s": self.duration_s, "side": self.side,
                "worst_kmh": self.worst_kmh, "excluded": self.excluded}


@dataclass(frozen=True)
class TraceCheck:
    deviations: list[Deviation]
    cumulative_s: float
    longest_s: float
    lower_kmh: np.ndarray
    upper_kmh: np.ndarray

    @property
    def passed(self) -> bool:
        return self.longest_s <= ONE_DEVIATION_MAX_S + 1e-9 and self.cumulative_s <= CUMULATIVE_DEVIATION_MAX_S + 1e-9


def tolerance_band(ref_time_s, ref_speed_kmh, at_time_s, speed_tol_kmh=SPEED_TOLERANCE_KMH,
                   time_tol_s=TIME_TOLERANCE_S):
    """(lower, upper) of Fig. 1 at ``at_time_s``; the reference is held at its ends beyond them."""
    rt, rv = np.asarray(ref_time_s, dtype=float), np.asarray(ref_speed_kmh, dtype=float)
    t = np.asarray(at_time_s, dtype=float)
    lo_edge, hi_edge = np.interp(t - time_tol_s, rt, rv), np.interp(t + time_tol_s, rt, rv)
    lower, upper = np.minimum(lo_edge, hi_edge), np.maximum(lo_edge, hi_edge)
    first = np.searchsorted(rt, t - time_tol_s, side="right")
    last = np.searchsorted(rt, t + time_tol_s, side="left")
    for k in range(int((last - first).max(initial=0))):  # reference samples strictly inside the window
        idx = first + k
        inside = idx < last
        vals = rv[np.minimum(idx, rv.size - 1)]
        lower = np.where(inside, np.minimum(lower, vals), lower)
        upper = np.where(inside, np.maximum(upper, vals), upper)
    return lower - speed_tol_kmh, upper + speed_tol_kmh


def check_speed_trace(time_s, speed_kmh, ref_time_s, ref_speed_kmh, *, excluded=None, exempt=None) -> TraceCheck:
    """Every deviation from the band of Fig. 1 with its time and duration, and the verdict."""
    t, v = np.asarray(time_s, dtype=float), np.asarray(speed_kmh, dtype=float)
    if t.shape != v.shape or t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise HdhilsError("speed trace: time and speed must be equal-length vectors, time increasing")
    if not np.all(np.isfinite(v)):
        raise HdhilsError("speed trace: the speed has a non-finite value (NaN or Inf)")
    dt = float(np.median(np.diff(t)))
    excluded = np.zeros(t.size, bool) if excluded is None else np.asarray(excluded, bool)
    exempt = np.zeros(t.size, bool) if exempt is None else np.asarray(exempt, bool)
    lower, upper = tolerance_band(ref_time_s, ref_speed_kmh, t)
    above, below = v > upper, (v < lower) & ~exempt
    deviations = []
    for side, mask, excess in (("above", above, v - upper), ("below", below, lower - v)):
        edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
        for start, stop in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            deviations.append(Deviation(float(t[start]), (stop - start) * dt, side, float(excess[start:stop].max()),
                                        bool(excluded[start:stop].any())))
    deviations.sort(key=lambda d: d.start_s)
    cumulative = sum(d.duration_s for d in deviations if not d.excluded)
    longest = max((d.duration_s for d in deviations), default=0.0)
    return TraceCheck(deviations, cumulative, longest, lower, upper)
