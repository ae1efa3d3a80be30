"""A batch's results: one row per variant as Parquet or CSV, each variant's whole record as JSON in
a folder beside (``RESULTS.variants/NAME.json``), both written as variants finish, so that a
killed batch keeps its rows and ``--resume`` goes on from them.

A row: ``variant``, its settings (``set_<column>``), ``category``, ``parameters_sha256``,
``input_sha256``, ``pass``, ``error``, ``warnings`` and the procedure's figures
(:func:`hdhils.batch.work.flat_figures`); the columns are the union over the rows.
"""
from __future__ import annotations

import json
from pathlib import Path

from hdhils.errors import HdhilsError


def records_folder(out) -> Path:
    """The folder of each variant's JSON beside the results ``out``."""
    out = Path(out)
    return out.with_name(f"{out.stem}.variants")


def row(record: dict) -> dict:
    """A record's row of the results table (see the module)."""
    return {"variant": record["variant"], **{f"set_{k}": str(v) for k, v in record["settings"].items()},
            "category": record["category"], "parameters_sha256": record["parameters_sha256"],
            "input_sha256": record["input_sha256"], "pass": record["pass"], "error": record["error"],
            "warnings": "; ".join(record["warnings"]), **record["figures"]}


def table_bytes(out, rows: list[dict]) -> bytes:
    """The results table of ``rows`` in the format of ``out``'s suffix (.parquet, .csv)."""
    import io

    names = list(dict.fromkeys(k for r in rows for k in r))
    columns = ["variant"] + [k for k in names if k.startswith("set_")] + [k for k in names if k != "variant"
                                                                          and not k.startswith("set_")]
    if Path(out).suffix.lower() == ".csv":
        import csv

        text = io.StringIO()
        writer = csv.DictWriter(text, columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: "" if r.get(k) is None else r[k] for k in columns} for r in rows)
        return text.getvalue().encode()
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise HdhilsError(f"{out}: writing .parquet needs pyarrow: python -m pip install 'hdhils[batch]' (or give "
                          "-o RESULTS.csv)") from None
    table = pa.Table.from_pylist([{k: r.get(k) for k in columns} for r in rows])
    buffer = io.BytesIO()
    pq.write_table(table, buffer)
    return buffer.getvalue()


def check_table_output(out) -> None:
    if Path(out).suffix.lower() not in (".parquet", ".csv"):
        raise HdhilsError(f"{out}: expected a .parquet or .csv results table")
    if Path(out).suffix.lower() == ".parquet":
        table_bytes(out, [{"variant": "check"}])  # pyarrow there, before the work


def finished(out, input_hashes: set[str]) -> dict[str, dict]:
    """The records already in ``out``'s folder whose inputs are still a variant's (``--resume``),
    by input hash; a record that erred is made again."""
    folder, done = records_folder(out), {}
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # a damaged record: its variant is made again
        if isinstance(record, dict) and record.get("input_sha256") in input_hashes and record.get("error") is None:
            done[record["input_sha256"]] = record
    return done


def record_file(out, record: dict) -> tuple[Path, str]:
    """(path, text) of a variant's record in ``out``'s folder."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in record["variant"])
    return records_folder(out) / f"{safe}.json", json.dumps(record, indent=1, default=str) + "\n"
