"""Logged and measured records: one reader for the formats a run or a test cell writes.

A record is a time column and named numeric columns. ``read_record`` takes CSV (a header row,
:mod:`hdhils.csvio`) and Parquet (as ``hdhils simulate -o run.parquet`` writes it; needs pyarrow)
by the file's suffix, and gives every problem as one line naming the file and, where there is one,
the line or column.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.csvio import read_csv
from hdhils.errors import HdhilsError

PARQUET = (".parquet", ".pq")


@dataclass(frozen=True)
class Record:
    path: str
    time_s: np.ndarray
    columns: dict[str, np.ndarray]

    def column(self, label: str, names, option: str | None = None, required: bool = True):
        """The first of ``names`` the record has; else an error naming what was looked for (and the
        option that names another column), or None if not ``required``."""
        for name in names:
            if name in self.columns:
                return self.columns[name]
        if not required:
            return None
        hint = f"; give {option}" if option else ""
        raise HdhilsError(f"{self.path}:1: no {label} column ({' or '.join(names)}); the columns are "
                          f"{', '.join(self.columns)}{hint}")


def read_record(path: Path | str, time_names=("time_s",)) -> Record:
    """The record in ``path`` with its time column, the first of ``time_names`` it has."""
    path = Path(path)
    columns = _read_parquet(path) if path.suffix.lower() in PARQUET else dict(read_csv(path).columns)
    time_name = next((n for n in time_names if n in columns), None)
    if time_name is None:
        raise HdhilsError(f"{path}:1: no time column ({' or '.join(repr(n) for n in time_names)}); the columns are "
                          f"{', '.join(columns)}")
    return Record(str(path), columns.pop(time_name), columns)


def _read_parquet(path: Path) -> dict[str, np.ndarray]:
    try:
        import pyarrow.parquet as pq
        from pyarrow import ArrowException
    except ImportError:
        raise HdhilsError(f"{path}: reading .parquet needs pyarrow: python -m pip install 'hdhils[parquet]'") from None
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise HdhilsError(f"{path}: cannot read (No such file or directory)") from None
    except (ArrowException, OSError) as e:
        raise HdhilsError(f"{path}: expected a Parquet file, {str(e).splitlines()[0]}") from None
    columns = {}
    for name in table.column_names:
        values = table.column(name).to_numpy(zero_copy_only=False)
        if values.dtype.kind not in "iufb":
            raise HdhilsError(f"{path}: column {name!r}: expected numbers, found {values.dtype}")
        values = values.astype(float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise HdhilsError(f"{path}: column {name!r}, row {bad[0] + 1}: expected a finite number, found "
                              f"{values[bad[0]]}")
        columns[name] = values
    if not columns or table.num_rows == 0:
        raise HdhilsError(f"{path}: no data rows")
    return columns
