"""The SILS reference calculation results, Attached Sheets 3 (parallel) and 4 (series) of
Kokujikan No. 281, against which the operation check of Ch.1 §8 holds a model's results.

The sheets are shipped as printed; :data:`CORRECTIONS` (listed with their evidence in
``data/ERRATA.md``) are applied on load. The all-zero t = 0 row is an initialisation row and
is left out unless asked for.
"""
from __future__ import annotations

import csv
import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

from hdhils.errors import HdhilsError

SHEETS = {"parallel": "attached_sheet3_parallel_printed.csv", "series": "attached_sheet4_series_printed.csv"}
TIME = "TIME sec"


@dataclass(frozen=True)
class Correction:
    id: str
    model: str
    time_s: float
    column: str
    printed: float
    corrected: float


CORRECTIONS = (
    Correction("R1", "parallel", 16.0, "RESS SOC", 8062.0, 50.62),
    Correction("R2", "parallel", 21.8, "Motor Rev", 7117.93, 4117.93),
    Correction("R3", "series", 54.5, "Motor Speed", 20698.0, 206.98),
    Correction("R4", "series", 35.7, "Gen_Tq Nm", 38.78, -38.78),
    Correction("R5", "series", 27.6, "RESS SOC", 56.07, 56.17),
)


@dataclass(frozen=True)
class ReferenceResults:
    """Columns of a sheet by the sheet's names; ``time_s`` is the 0.1 s time base."""

    model: str
    columns: dict[str, np.ndarray]
    corrections: tuple[Correction, ...]

    @property
    def time_s(self) -> np.ndarray:
        return self.columns[TIME]

    @property
    def names(self) -> list[str]:
        return [n for n in self.columns if n != TIME]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


@functools.lru_cache(maxsize=None)
def _printed(model: str) -> dict[str, np.ndarray]:
    text = (resources.files("hdhils.procedures.data") / SHEETS[model]).read_text(encoding="utf-8")
    rows = list(csv.reader(text.splitlines()))
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return {name: data[:, j] for j, name in enumerate(rows[0])}


def reference_results(model: str, *, corrected: bool = True, include_initial_row: bool = False) -> ReferenceResults:
    """Attached Sheet 3 (``parallel``) or 4 (``series``)."""
    if model not in SHEETS:
        raise HdhilsError(f"unknown model {model!r}; expected one of {', '.join(SHEETS)}")
    cols = {k: v.copy() for k, v in _printed(model).items()}
    applied = tuple(c for c in CORRECTIONS if c.model == model) if corrected else ()
    for c in applied:
        row = int(np.flatnonzero(np.isclose(cols[TIME], c.time_s))[0])
        if cols[c.column][row] != c.printed:
            raise HdhilsError(f"correction {c.id}: {c.column} at {c.time_s} s is {cols[c.column][row]}, "
                              f"not the printed {c.printed}")
        cols[c.column][row] = c.corrected
    if not include_initial_row:
        cols = {k: v[1:] for k, v in cols.items()}
    for v in cols.values():
        v.setflags(write=False)
    return ReferenceResults(model, cols, applied)
