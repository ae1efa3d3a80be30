"""Reading numeric CSV tables with a header row, with errors that name file, line and column; writing
logged channels as CSV, Parquet (pyarrow) or ASAM MDF4 (asammdf)."""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError
from hdhils.fileio import read_text


@dataclass(frozen=True)
class CsvTable:
    """Numeric columns by header name (``cells`` keeps the text as written), and each row's line."""

    path: str
    header: list[str]
    columns: dict[str, np.ndarray]
    cells: dict[str, list[str]]
    lines: np.ndarray

    def where(self, index: int) -> str:
        return f"{self.path}:{self.lines[index]}"


def header_of(text: str, where: str) -> list[str]:
    first = next(csv.reader(text.splitlines()), [])
    if not any(c.strip() for c in first):
        raise HdhilsError(f"{where}: the file is empty; expected a header row")
    return [h.strip() for h in first]


def parse_csv(text: str, where: str, numeric=None, text_columns=(), optional=()) -> CsvTable:
    """Parse CSV text; ``numeric`` names the columns read as finite numbers (all if None), and
    ``optional`` numeric columns that are read when present."""
    header = header_of(text, where)
    rows = list(csv.reader(text.splitlines()))
    numeric = [h for h in header if h not in text_columns] if numeric is None else list(numeric)
    numeric += [h for h in optional if h in header and h not in numeric]
    for name in [*numeric, *text_columns]:
        if name not in header:
            raise HdhilsError(f"{where}:1: missing column {name!r}; the columns are {', '.join(header)}")
    kept = [(line_no, record) for line_no, record in enumerate(rows[1:], 2) if any(c.strip() for c in record)]
    if not kept:
        raise HdhilsError(f"{where}: no data rows below the header")
    cells = {}
    for name in [*numeric, *text_columns]:
        i = header.index(name)
        column = [record[i].strip() if i < len(record) else "" for _, record in kept]
        cells[name] = column if name in numeric else [c.lower() for c in column]
    values = {name: _numbers(cells[name], name, where, kept) for name in numeric}
    lines = [line_no for line_no, _ in kept]
    return CsvTable(where, header, values, cells, np.array(lines))


def _numbers(column: list[str], name: str, where: str, kept) -> np.ndarray:
    """A column's cells as finite numbers (numpy's conversion, the same as float()'s), or the first
    bad cell's line and text."""
    try:
        values = np.array(column, dtype=float)
        if np.all(np.isfinite(values)):
            return values
    except ValueError:
        pass
    for (line_no, _), cell in zip(kept, column):
        try:
            v = float(cell)
        except ValueError:
            raise HdhilsError(f"{where}:{line_no}: column {name!r}: expected a number, found {cell!r}") from None
        if not np.isfinite(v):
            raise HdhilsError(f"{where}:{line_no}: column {name!r}: expected a finite number, found {cell!r}")
    raise AssertionError("unreachable: numpy refused a column that float() accepts")  # pragma: no cover


def read_csv(path: Path | str, numeric=None, text_columns=(), optional=()) -> CsvTable:
    return parse_csv(read_text(path, "CSV text"), str(path), numeric, text_columns, optional)


def columns_csv(time_name: str, time_s, columns: dict, time_format: str = ".4f") -> str:
    """A time column and named columns as CSV text (values to 6 significant digits)."""
    names = list(columns)
    rows = np.column_stack([np.asarray(time_s, dtype=float)] + [np.asarray(columns[n], dtype=float) for n in names])
    row_format = ",".join(["%" + time_format] + ["%.6g"] * len(names))  # %-format on a tuple: 2x f-strings
    return "\n".join([",".join([time_name] + names)] + [row_format % tuple(row) for row in rows.tolist()]) + "\n"


def parquet_writer():
    """pyarrow and its parquet module, or the error that says how to install them."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise HdhilsError("writing .parquet needs pyarrow: python -m pip install 'hdhils[parquet]' "
                          "(or write .csv)") from None
    return pa, pq


def columns_parquet(time_name: str, time_s, columns: dict, metadata: dict[str, str] | None = None) -> bytes:
    """A time column and named columns as a Parquet file (float64 columns, ``metadata`` in the
    schema); needs pyarrow (``pip install 'hdhils[parquet]'``)."""
    pa, pq = parquet_writer()
    table = pa.table({time_name: np.asarray(time_s, dtype=float),
                      **{n: np.asarray(v, dtype=float) for n, v in columns.items()}})
    table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in (metadata or {}).items()})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def columns_mdf(time_s, columns: dict, units: dict[str, str] | None = None, comment: str = "") -> bytes:
    """A time raster and named channels as an ASAM MDF 4.10 file (asammdf): one channel group,
    float64 channels with their ``units``, ``comment`` in the file header."""
    import io

    from asammdf import MDF, Signal

    t = np.asarray(time_s, dtype=float)
    mdf = MDF(version="4.10")
    mdf.header.comment = comment
    mdf.append([Signal(np.asarray(v, dtype=float), t, name=name, unit=(units or {}).get(name, ""))
                for name, v in columns.items()], comment=comment)
    sink = io.BytesIO()
    mdf.save(sink)
    mdf.close()
    return sink.getvalue()


OUTPUT_SUFFIXES = (".csv", ".parquet", ".mf4")


def check_columns_output(path: Path | str) -> None:
    """Refuse, before the work, a logged-channels output the writers cannot make: its suffix, and
    pyarrow for .parquet."""
    suffix = Path(path).suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise HdhilsError(f"{path}: expected a {', '.join(OUTPUT_SUFFIXES[:-1])} or {OUTPUT_SUFFIXES[-1]} output file")
    if suffix == ".parquet":
        parquet_writer()


def columns_file(path: Path | str, time_s, columns: dict, metadata: dict[str, str] | None = None,
                 units: dict[str, str] | None = None, comment: str | None = None) -> str | bytes:
    """The content of ``path`` by its suffix: CSV (``time_s`` and the columns), Parquet (with
    ``metadata`` in its schema) or MDF4 (``units`` on the channels, ``comment`` in the header, else
    ``metadata`` as its text)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".parquet":
        return columns_parquet("time_s", time_s, columns, metadata)
    if suffix == ".mf4":
        if comment is None:
            comment = "; ".join(f"{k}: {v}" for k, v in (metadata or {}).items())
        return columns_mdf(time_s, columns, units, comment)
    return columns_csv("time_s", time_s, columns)
