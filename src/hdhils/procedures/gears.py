"""Gear positions for parallel vehicles with a manual transmission or an AT (Kokujikan No. 281,
Ch.1 §11 (1)).

The document prescribes the gear positions of the calculation program of TRIAS 5-8-2006 (Attached
Table 6 (8)), which is not public here. Two sources are offered instead, both giving a gear for
every sample of the running mode:

* :func:`read_shift_schedule` — positions from a file (``time_s``, ``gear``), e.g. the official
  program's output; each gear must be a forward gear of the vehicle;
* :func:`full_load_schedule` — hdhils's own strategy from the engine's full-load curve (not the
  TRIAS rule), swappable through the ``strategy`` argument of the fuel-economy procedure:

  - the vehicle starts in the reference ECU's start gear (2nd with five or more forward gears,
    else 1st) and keeps it below the speed at which it reaches ``low_rpm``;
  - moving, the gear is the highest forward gear in which the engine turns at ``low_rpm`` or more
    and whose full-load power at that speed, x ``POWER_RESERVE``, covers the power the trace
    asks for (running resistance + equivalent mass x acceleration, x speed); if no gear does, the
    one of most full-load power below the top of the full-load curve;
  - a gear is held ``DWELL_S`` at least (not across a stop);
  - ``low_rpm`` = idle + ``LOW_SHARE`` x (rated - idle), rated being the speed of maximum power
    on the full-load curve ``eg_max_trq``, idle the curve's first non-zero speed. The motor's
    assist is not counted (the positions do not depend on the state of charge).
"""
from __future__ import annotations

import numpy as np

from hdhils.csvio import read_csv
from hdhils.cycles.cycle import Cycle
from hdhils.errors import HdhilsError
from hdhils.plant.vehicle import gradient_sine, sheet_load_n

POWER_RESERVE = 0.9
LOW_SHARE = 0.2
DWELL_S = 2.0
STOP_KMH = 0.5


def forward_gears(ps) -> tuple[np.ndarray, np.ndarray]:
    """(positions, gear ratios n) of the forward gears, lowest first; a position whose ratio repeats
    a lower one is left out."""
    positions, rates = np.asarray(ps["shift_p"], float), np.asarray(ps["gear_rate"], float)
    keep, seen = [], set()
    for p, r in zip(positions, rates):
        if p >= 1 and r > 0 and r not in seen:
            keep.append(p)
            seen.add(r)
    keep = np.array(keep)
    ratios = 1.0 / rates[np.searchsorted(positions, keep)]
    order = np.argsort(-ratios)
    return keep[order], ratios[order]


def start_gear(ps) -> float:
    positions, _ = forward_gears(ps)
    return float(positions[1] if positions.size >= 5 else positions[0])


def read_shift_schedule(path, ps, cycle: Cycle) -> np.ndarray:
    """Gear positions from a CSV (``time_s``, ``gear``), held from each row to the next (the last to
    the end), at the cycle's samples. Every gear must be a forward gear of ``ps``; time must
    increase and start no later than the mode."""
    table = read_csv(path, numeric=["time_s", "gear"])
    time, gear = table.columns["time_s"], table.columns["gear"]
    for k in np.flatnonzero(np.diff(time) <= 0)[:1]:
        raise HdhilsError(f"{table.where(k + 1)}: time {time[k + 1]:g} s does not follow {time[k]:g} s")
    positions, _ = forward_gears(ps)
    for k, g in enumerate(gear):
        if g not in positions:
            raise HdhilsError(f"{table.where(k)}: gear {g:g} is not a forward gear of the vehicle (its gears: "
                              f"{', '.join(f'{p:g}' for p in positions)})")
    if time[0] > cycle.time_s[0]:
        raise HdhilsError(f"{table.where(0)}: the schedule starts at {time[0]:g} s, after the mode's start at "
                          f"{cycle.time_s[0]:g} s")
    index = np.searchsorted(time, cycle.time_s, side="right") - 1
    return gear[np.clip(index, 0, gear.size - 1)]


def full_load_schedule(ps, cycle: Cycle) -> np.ndarray:
    """A gear for every sample of the cycle by the full-load strategy of this module."""
    positions, ratios = forward_gears(ps)
    rev, full = np.asarray(ps["eg_rev"], float), np.asarray(ps["eg_max_trq"], float)
    power_curve = full * rev * 2.0 * np.pi / 60.0
    rated = rev[int(np.argmax(power_curve))]
    idle = rev[rev > 0][0]
    low = idle + LOW_SHARE * (rated - idle)
    top = rev[-1]
    rd, nf = ps["rd"], ps["nf"]
    eff = ps["diff_efficiency"] * np.asarray(ps["tm_efficiency"], float)[np.searchsorted(ps["shift_p"], positions)]
    mass_eq = max(ps["ms"], ps["j1"] / rd ** 2)
    v = cycle.speed_kmh / 3.6
    accel = np.gradient(v, cycle.time_s)
    resist = np.array([sheet_load_n(s, ps["la"], ps["lb"], ps["lc"], ps["ms"], gradient_sine(g), ps["g"])
                       for s, g in zip(cycle.speed_kmh, cycle.grade_pct)])
    need_w = (resist + mass_eq * accel) * v
    first = start_gear(ps)
    k_first = int(np.flatnonzero(positions == first)[0])
    gears = np.empty(cycle.time_s.size)
    current, held_until = first, -np.inf
    for i, t in enumerate(cycle.time_s):
        if cycle.speed_kmh[i] <= STOP_KMH:
            current, held_until = first, -np.inf
            gears[i] = current
            continue
        rpm = v[i] / rd * nf * ratios * 60.0 / (2.0 * np.pi)
        available_w = np.interp(rpm, rev, full) * rpm * 2.0 * np.pi / 60.0 * eff * POWER_RESERVE
        fits = np.flatnonzero((rpm >= low) & (available_w >= need_w[i]) & (rpm <= top))
        if fits.size:
            k = int(fits.max())
        else:
            within = np.flatnonzero(rpm <= top)
            k = int(within[np.argmax(available_w[within])]) if within.size else 0
        if rpm[k_first] < low:  # below the speed at which the start gear reaches low_rpm
            k = k_first
        target = positions[k]
        if target != current and t >= held_until:
            current, held_until = target, t + DWELL_S
        gears[i] = current
    return gears
