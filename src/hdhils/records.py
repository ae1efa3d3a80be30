"""Logged and measured records: one reader for the formats a run or a test cell writes.

A record is a time column and named numeric columns. ``read_record`` takes CSV (a header row,
:mod:`hdhils.csvio`), Parquet (as ``hdhils simulate -o run.parquet`` writes it; needs pyarrow) and
ASAM MDF4 (``.mf4``/``.mdf``, read with asammdf: the channels on one time raster, the master
channel as the time) by the file's suffix, and gives every problem as one line naming the file
and, where there is one, the line, column or channel.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.csvio import read_csv
from hdhils.errors import HdhilsError

PARQUET = (".parquet", ".pq")
MDF4 = (".mf4", ".mdf")


@dataclass(frozen=True)
class Record:
    path: str
    time_s: np.ndarray
    columns: dict[str, np.ndarray]
    elsewhere: tuple[str, ...] = ()  # an MDF file's channels on another time raster than ``columns``

    def where(self, index: int) -> str:
        """The place of data row ``index`` (0 the first): a CSV's line, else the row or sample."""
        suffix = Path(self.path).suffix.lower()
        if suffix in MDF4 or suffix in PARQUET:
            return f"{self.path}: {'sample' if suffix in MDF4 else 'row'} {index + 1}"
        return f"{self.path}:{index + 2}"

    def sampling_step_s(self, tolerance: float = 0.01) -> float:
        """The record's constant time step [s]: the time increasing, every step within ``tolerance``
        of the median step (a test cell's clock jitter); else an error naming the sample."""
        t = self.time_s
        if t.size < 3:
            raise HdhilsError(f"{self.path}: {t.size} samples; expected a record of the whole test")
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            raise HdhilsError(f"{self.where(bad[0] + 1)}: the time does not increase ({t[bad[0]]:g} s, then "
                              f"{t[bad[0] + 1]:g} s)")
        step = float(np.median(steps))
        off = np.flatnonzero(np.abs(steps - step) > tolerance * step)
        if off.size:
            k = off[0]
            raise HdhilsError(f"{self.where(k + 1)}: the time step is {steps[k]:g} s; expected a constant sampling "
                              f"rate ({step:g} s, {1.0 / step:g} Hz, within {tolerance:.0%})")
        return step

    def column(self, label: str, names, option: str | None = None, required: bool = True):
        """The first of ``names`` the record has; else an error naming what was looked for (and the
        option that names another column), or None if not ``required``."""
        for name in names:
            if name in self.columns:
                return self.columns[name]
        if not required:
            return None
        hint = f"; give {option}" if option else ""
        apart = [n for n in names if n in self.elsewhere]
        if apart:
            raise HdhilsError(f"{self.path}: channel {apart[0]!r} ({label}) is sampled on another time raster than "
                              f"{', '.join(self.columns)}; expected them on one raster (resample it in the test-cell "
                              "software)")
        where = "" if self.path.lower().endswith(MDF4) else ":1"
        kind = "channel" if not where else "column"
        raise HdhilsError(f"{self.path}{where}: no {label} {kind} ({' or '.join(names)}); the {kind}s are "
                          f"{', '.join(self.columns)}{hint}")


def read_record(path: Path | str, time_names=("time_s",)) -> Record:
    """The record in ``path`` with its time column, the first of ``time_names`` it has."""
    path = Path(path)
    if path.suffix.lower() in MDF4:
        return _read_mdf(path)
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
        columns[name] = _finite(path, f"column {name!r}", values.astype(float))
    if not columns or table.num_rows == 0:
        raise HdhilsError(f"{path}: no data rows")
    return columns


def _finite(path: Path, name: str, values: np.ndarray, row: str = "row") -> np.ndarray:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise HdhilsError(f"{path}: {name}, {row} {bad[0] + 1}: expected a finite number, found {values[bad[0]]}")
    return values


def open_mdf(path: Path | str):
    """``path`` opened by asammdf, or a clear error: missing, not an MDF file, truncated or damaged
    (asammdf raises what its reader met: a seek out of range, a short read, a bad block)."""
    import gc

    from asammdf import MDF

    path = Path(path)
    if not path.is_file():
        raise HdhilsError(f"{path}: cannot read (No such file or directory)")
    hook = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: None  # a half-made reader fails once more when collected
    try:
        try:
            return MDF(path)
        except Exception as e:  # asammdf's own and the reader's errors alike
            problem = _first_line(e)
        gc.collect()  # the error and the half-made reader it held gone, while its complaint is not shown
    finally:
        sys.unraisablehook = hook
    raise HdhilsError(f"{path}: expected an ASAM MDF file, whole; cannot read it ({problem}: truncated or damaged?)")


def _first_line(e: Exception) -> str:
    return (str(e).splitlines() or [type(e).__name__])[0]


def _read_mdf(path: Path) -> Record:
    """The channels of an MDF file on the time raster that holds the most of them (the master
    channel, in s, as the time); those on other rasters are named, not resampled."""
    mdf = open_mdf(path)
    rasters: dict[bytes, tuple[np.ndarray, dict]] = {}
    try:
        for group, entry in enumerate(mdf.groups):
            master = mdf.masters_db.get(group)
            for index, channel in enumerate(entry.channels):
                if index == master:
                    continue
                signal = mdf.get(group=group, index=index, raw=False)
                if signal.samples.dtype.kind not in "iufb" or signal.samples.ndim != 1:
                    continue  # text, byte arrays and structures: not a measured quantity
                key = np.asarray(signal.timestamps, dtype=float).tobytes()
                time_s, channels = rasters.setdefault(key, (np.asarray(signal.timestamps, dtype=float), {}))
                channels[channel.name] = _finite(path, f"channel {channel.name!r}", signal.samples.astype(float),
                                                 "sample")
    except HdhilsError:
        raise
    except Exception as e:  # a data block cut short: the header read, the samples not
        raise HdhilsError(f"{path}: expected an ASAM MDF file, whole; cannot read its samples ({_first_line(e)}: "
                          "truncated or damaged?)") from None
    finally:
        mdf.close()
    if not rasters:
        raise HdhilsError(f"{path}: no numeric channels")
    time_s, columns = max(rasters.values(), key=lambda r: len(r[1]))
    if time_s.size == 0:
        raise HdhilsError(f"{path}: no samples")
    others = tuple(n for t, c in rasters.values() if c is not columns for n in c)
    return Record(str(path), _finite(path, "the master (time) channel", time_s, "sample"), columns, others)
