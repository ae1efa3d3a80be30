"""Vehicle speed patterns: JE05 (the city running mode of Ch.3 §3-3), WHVC, HD-UDDS, and users'
files; the urban running mode is seconds 644-1410 of JE05 (Ch.3 §3-3).

Shipped cycles are 1 Hz tables copied from public sources (``data/SOURCES.md``: their origin,
statistics and doubts). JE05's source has no time vector; ``time_s`` is the 0-based sample index
(SOURCES.md, "Time-base doubt"): both ends of the urban segment fall inside idle periods, so the
segment does not depend on that choice.

A user's file is a CSV with ``time_s`` and ``speed_kmh`` columns and optionally ``grade_pct``
(longitudinal gradient, the ``koubai`` input); time must start at or after 0, increase in equal
steps (no gaps) and speeds must be finite and non-negative.

A file may instead give the speed and gradient against distance (``distance_m`` in place of
``time_s``; Ch.3 §3-3 allows an intercity mode "vs time or distance"): the reference's own time at
each point is the integral of distance over speed (linear speed between the points, so the
segment time is length / mean speed), and the trace is resampled every ``DISTANCE_STEP_S`` by
linear interpolation. The speed must be positive (a stop has no length), distance increasing.
The gradient is then applied at the reference's time, not at the vehicle's position.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from hdhils.csvio import header_of, parse_csv, read_text
from hdhils.errors import HdhilsError

SHIPPED = {"je05": "je05.csv", "whvc": "whvc.csv", "hd-udds": "hd_udds.csv"}
URBAN_START_S, URBAN_END_S = 644.0, 1410.0  # Ch.3 §3-3: the 644th to the 1410th second of JE05
DISTANCE_STEP_S = 1.0  # time step of a trace made from a distance-based file
# no heavy-duty vehicle's trace goes faster (the shipped cycles reach 87.6-93.3 km/h; Japan's heavy trucks are
# limited to 90 km/h): a faster one is a mistake (m/s for km/h, a column shifted), refused at load
MAX_SPEED_KMH = 150.0


@dataclass(frozen=True)
class Cycle:
    name: str
    time_s: np.ndarray
    speed_kmh: np.ndarray
    grade_pct: np.ndarray
    source: str

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def distance_km(self) -> float:
        """Trapezoidal integral of the speed."""
        return float(np.trapezoid(self.speed_kmh, self.time_s) / 3600.0)

    def between(self, start_s: float, end_s: float, name: str) -> "Cycle":
        sel = (self.time_s >= start_s) & (self.time_s <= end_s)
        return Cycle(name, self.time_s[sel], self.speed_kmh[sel], self.grade_pct[sel],
                     f"{self.source}, {start_s:g} s to {end_s:g} s")


def _parse(text: str, where: str, name: str, source: str) -> Cycle:
    if "distance_m" in header_of(text, where) and "time_s" not in header_of(text, where):
        return _parse_distance(text, where, name, source)
    table = parse_csv(text, where, numeric=["time_s", "speed_kmh"], optional=["grade_pct"])
    time, speed = table.columns["time_s"], table.columns["speed_kmh"]
    grade = table.columns.get("grade_pct", np.zeros(time.size))
    if time.size < 2:
        raise HdhilsError(f"{where}: a cycle needs two or more rows")
    for k in np.flatnonzero(speed < 0)[:1]:
        raise HdhilsError(f"{table.where(k)}: negative speed {speed[k]:g} km/h")
    _check_top_speed(table, speed)
    check_time_base(table, time)
    return Cycle(name, time, speed, grade, source)


def _check_top_speed(table, speed) -> None:
    for k in np.flatnonzero(speed > MAX_SPEED_KMH)[:1]:
        raise HdhilsError(f"{table.where(k)}: speed {speed[k]:g} km/h; expected a heavy-duty vehicle's trace, at "
                          f"most {MAX_SPEED_KMH:g} km/h (speed_kmh in km/h)")


def check_time_base(table, time) -> None:
    """A trace's ``time_s`` column (of the :class:`hdhils.csvio.CsvTable` ``table``): increasing in equal
    steps (no gaps), from 0 s or later; the error names the line."""
    for k in np.flatnonzero(np.diff(time) <= 0)[:1]:
        raise HdhilsError(f"{table.where(k + 1)}: time {time[k + 1]:g} s does not follow {time[k]:g} s "
                          "(it must increase)")
    steps = np.diff(time)
    for k in np.flatnonzero(np.abs(steps - steps[0]) > 1e-9 * max(1.0, steps[0]))[:1]:
        raise HdhilsError(f"{table.where(k + 1)}: a gap: time goes from {time[k]:g} s to {time[k + 1]:g} s, the "
                          f"step of the file is {steps[0]:g} s")
    if time[0] < 0:
        raise HdhilsError(f"{table.where(0)}: time starts at {time[0]:g} s; it must not be negative")


def load_cycle(spec: str | Path) -> Cycle:
    """A shipped cycle by name (``je05``, ``whvc``, ``hd-udds``, ``urban``) or a CSV file."""
    text = str(spec)
    if text == "urban":
        return urban_mode()
    if text in SHIPPED:
        data = (resources.files("hdhils.cycles.data") / SHIPPED[text]).read_text(encoding="utf-8")
        return _parse(data, SHIPPED[text], text, f"hdhils cycles/data/{SHIPPED[text]} (see SOURCES.md)")
    path = Path(text)
    if not path.is_file():
        raise HdhilsError(f"{path}: no such file (shipped cycles: {', '.join([*SHIPPED, 'urban'])})")
    return _parse(read_text(path, "CSV text"), str(path), path.stem, str(path))


def _parse_distance(text: str, where: str, name: str, source: str) -> Cycle:
    table = parse_csv(text, where, numeric=["distance_m", "speed_kmh"], optional=["grade_pct"])
    distance, speed = table.columns["distance_m"], table.columns["speed_kmh"]
    grade = table.columns.get("grade_pct", np.zeros(distance.size))
    if distance.size < 2:
        raise HdhilsError(f"{where}: a cycle needs two or more rows")
    for k in np.flatnonzero(speed <= 0)[:1]:
        raise HdhilsError(f"{table.where(k)}: speed {speed[k]:g} km/h; a distance-based mode needs a positive "
                          "speed at every point (a stop has no length)")
    _check_top_speed(table, speed)
    for k in np.flatnonzero(np.diff(distance) <= 0)[:1]:
        raise HdhilsError(f"{table.where(k + 1)}: distance {distance[k + 1]:g} m does not follow {distance[k]:g} m "
                          "(it must increase)")
    segment_s = np.diff(distance) / ((speed[1:] + speed[:-1]) / 2.0 / 3.6)
    at = np.concatenate([[0.0], np.cumsum(segment_s)])
    time = np.arange(0.0, at[-1] + 1e-9, DISTANCE_STEP_S)
    return Cycle(name, time, np.interp(time, at, speed), np.interp(time, at, grade),
                 f"{source} (distance-based, resampled every {DISTANCE_STEP_S:g} s)")


def urban_mode() -> Cycle:
    """The urban running mode: seconds 644 to 1410 of JE05 (Ch.3 §3-3)."""
    return load_cycle("je05").between(URBAN_START_S, URBAN_END_S, "urban")
