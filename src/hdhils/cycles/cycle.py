"""Vehicle speed patterns: JE05 (the city running mode of Ch.3 §3-3), WHVC, HD-UDDS, and users'
files; the urban running mode is seconds 644-1410 of JE05 (Ch.3 §3-3).

Shipped cycles are 1 Hz tables copied from public sources (``data/SOURCES.md``: their origin,
statistics and doubts). JE05's source has no time vector; ``time_s`` is the 0-based sample index
(SOURCES.md, "Time-base doubt"): both ends of the urban segment fall inside idle periods, so the
segment does not depend on that choice.

A user's file is a CSV with ``time_s`` and ``speed_kmh`` columns and optionally ``grade_pct``
(longitudinal gradient, the ``koubai`` input); time must start at or after 0, increase in equal
steps (no gaps) and speeds must be finite and non-negative.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError

SHIPPED = {"je05": "je05.csv", "whvc": "whvc.csv", "hd-udds": "hd_udds.csv"}
URBAN_START_S, URBAN_END_S = 644.0, 1410.0  # Ch.3 §3-3: the 644th to the 1410th second of JE05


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
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise HdhilsError(f"{where}: the file is empty; expected a header row")
    header = [h.strip() for h in rows[0]]
    for col in ("time_s", "speed_kmh"):
        if col not in header:
            raise HdhilsError(f"{where}:1: missing column {col!r}; the columns are {', '.join(header)}")
    it, iv = header.index("time_s"), header.index("speed_kmh")
    ig = header.index("grade_pct") if "grade_pct" in header else None
    t, v, g = [], [], []
    for line_no, r in enumerate(rows[1:], 2):
        if not any(c.strip() for c in r):
            continue
        try:
            vals = (float(r[it]), float(r[iv]), float(r[ig]) if ig is not None else 0.0)
        except (ValueError, IndexError):
            raise HdhilsError(f"{where}:{line_no}: expected numbers in time_s, speed_kmh"
                              f"{' and grade_pct' if ig is not None else ''}") from None
        if not all(np.isfinite(vals)):
            raise HdhilsError(f"{where}:{line_no}: a value is not finite (NaN or Inf)")
        if vals[1] < 0:
            raise HdhilsError(f"{where}:{line_no}: negative speed {vals[1]:g} km/h")
        if t and vals[0] <= t[-1]:
            raise HdhilsError(f"{where}:{line_no}: time {vals[0]:g} s does not follow {t[-1]:g} s (it must increase)")
        t.append(vals[0])
        v.append(vals[1])
        g.append(vals[2])
    if len(t) < 2:
        raise HdhilsError(f"{where}: a cycle needs two or more rows")
    time = np.array(t)
    steps = np.diff(time)
    odd = np.flatnonzero(np.abs(steps - steps[0]) > 1e-9 * max(1.0, steps[0]))
    if odd.size:
        k = int(odd[0])
        raise HdhilsError(f"{where}:{k + 3}: a gap: time goes from {time[k]:g} s to {time[k + 1]:g} s, the step of "
                          f"the file is {steps[0]:g} s")
    if time[0] < 0:
        raise HdhilsError(f"{where}:2: time starts at {time[0]:g} s; it must not be negative")
    return Cycle(name, time, np.array(v), np.array(g), source)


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
    return _parse(path.read_text(encoding="utf-8-sig"), str(path), path.stem, str(path))


def urban_mode() -> Cycle:
    """The urban running mode: seconds 644 to 1410 of JE05 (Ch.3 §3-3)."""
    return load_cycle("je05").between(URBAN_START_S, URBAN_END_S, "urban")
