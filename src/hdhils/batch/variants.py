"""A family's variants (``hdhils batch``): a table of the parameters each variant sets over a base
set, read and validated whole before any work.

CSV, one variant per row::

    variant,category,nf,gear_rate[3],fragment
    short-ratio,T5,4.1,,
    long-ratio,T6,3.6,0.26,motor.toml

or TOML, one ``[[variant]]`` table each (arrays for whole arrays)::

    [[variant]]
    variant = "short-ratio"
    category = "T5"
    nf = 4.1
    "gear_rate[3]" = 0.26
    motor_vol = [210.0, 290.0, 350.0]

Columns (keys): ``variant`` its name (default: ``variant-N``, N its place in the file); ``category`` the fuel-economy
category (Ch.3 Attached Sheet 1); ``vehicle`` a whole parameter file in place of the base;
``fragment`` TOML fragments (``hdhils components``' output) merged over it, ``;`` between several;
any other a parameter by its Attached-Sheet name (``nf``, or with its component, ``driveline.nf``),
``name[k]`` its k-th element, counted from 1 as the official .m files index; a cell ``@FILE``
the numbers of a CSV file beside (a row or a column: an array; rows: a table). An empty cell
leaves the base's value. Each variant is built and validated as a set (ranges, shapes, the tables' axes):
every problem of every row named by file, row and column before the batch starts.

The procedure's own: the fuel-economy procedure sets the test mass, road load and driveline of
its category (Ch.3 §3-2, :func:`hdhils.procedures.fuel_economy.category_values`); a variant that
sets one of them for it is refused (vary the category), never silently overridden.
"""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError, ValidationError

RESERVED = ("variant", "category", "vehicle", "fragment")
ELEMENT = re.compile(r"^(?P<name>[A-Za-z_][\w.]*)\[(?P<k>\d+)\]$")


@dataclass(frozen=True)
class Variant:
    name: str
    where: str  # its row in the file ("variants.csv:3")
    settings: dict  # column -> value as given (the results' input columns)
    ps: object = field(repr=False)  # hdhils.params.ParameterSet: the base with the variant's settings
    category: str | None = None

    def input_sha256(self, procedure: str, options: dict) -> str:
        """What makes two runs the same: the set's content, the category, the procedure and its options."""
        text = json.dumps([self.ps.sha256(), self.category, procedure, options], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()


def read_variants(path, base, procedure: str, transmission: str | None = None) -> list[Variant]:
    """The variants of ``path`` (CSV or TOML) over the base set ``base`` (an embedded name or a
    parameter file), each built and validated; every problem of the file at once
    (:class:`hdhils.errors.ValidationError`)."""
    from hdhils.params import load

    path = Path(path)
    rows = _toml_rows(path) if path.suffix.lower() == ".toml" else _csv_rows(path)
    if not rows:
        raise HdhilsError(f"{path}: no variants")
    base_ps = load(base)
    variants, problems, names = [], [], {}
    for k, (where, row) in enumerate(rows):
        name = str(row.get("variant") or f"variant-{k + 1}")
        if name in names:
            problems.append(f"{where}: variant {name!r} is also {names[name]}'s name")
        names.setdefault(name, where)
        try:
            variants.append(_variant(path, where, name, row, base_ps, procedure, transmission))
        except ValidationError as e:
            problems += [str(p) for p in e.problems]
        except HdhilsError as e:
            problems.append(f"{where}: {e}")
    if problems:
        raise ValidationError(problems)
    return variants


def _csv_rows(path: Path) -> list[tuple[str, dict]]:
    import csv
    import io

    from hdhils.fileio import read_text

    reader = csv.DictReader(io.StringIO(read_text(path, "a CSV file of variants")))
    if not reader.fieldnames:
        raise HdhilsError(f"{path}:1: expected a header row of column names")
    rows = []
    for k, row in enumerate(reader):
        if None in row:
            raise HdhilsError(f"{path}:{k + 2}: more cells than the header's {len(reader.fieldnames)} columns")
        rows.append((f"{path}:{k + 2}", {c.strip(): v.strip() for c, v in row.items() if v is not None and v.strip()}))
    return rows


def _toml_rows(path: Path) -> list[tuple[str, dict]]:
    import tomllib

    from hdhils.fileio import read_text

    try:
        doc = tomllib.loads(read_text(path, "TOML"))
    except tomllib.TOMLDecodeError as e:
        raise HdhilsError(f"{path}: expected TOML, {e}") from None
    tables = doc.get("variant")
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise HdhilsError(f"{path}: expected [[variant]] tables, one per variant")
    return [(f"{path}: variant[{k}]", dict(t)) for k, t in enumerate(tables)]


def _variant(path: Path, where: str, name: str, row: dict, base_ps, procedure: str,
             transmission: str | None) -> Variant:
    from hdhils.params import load
    from hdhils.params.io import merge, read_toml
    from hdhils.params.paramset import RawValue

    ps = load(_beside(path, row["vehicle"])) if "vehicle" in row else base_ps
    updates, problems = {}, []
    for fragment in str(row.get("fragment", "")).split(";") if row.get("fragment") else ():
        model, _, _, raw, fragment_problems = read_toml(_beside(path, fragment.strip()))
        problems += [str(p) for p in fragment_problems]
        if model != ps.model:
            problems.append(f"{where}: fragment {fragment.strip()}: a {model} fragment over a {ps.model} set")
        updates.update(raw)
    for column, value in row.items():
        if column in RESERVED:
            continue
        try:
            parameter, element = _parameter(column, ps)
            updates[parameter] = RawValue(_value(ps, parameter, element, value, updates, path.parent),
                                          f"{where}: column {column}")
        except HdhilsError as e:
            problems.append(f"{where}: column {column}: {e}")
    category = row.get("category")
    if procedure == "fuel-economy":
        problems += [f"{where}: {p}" for p in _fixed_by_procedure(ps, updates, transmission)]
        if category is not None:
            from hdhils.procedures.categories import category_spec

            try:
                category_spec(str(category))
            except HdhilsError as e:
                problems.append(f"{where}: column category: {e}")
    if problems:
        raise ValidationError(problems)
    built, _ = merge(ps, updates, f"{ps.source}; variant {name} of {path.name}") if updates else (ps, [])  # validated
    return Variant(name, where, {k: v for k, v in row.items() if k not in ("variant", "category")}, built,
                   None if category is None else str(category))


def _beside(path: Path, name: str) -> str:
    """A file a variant names, relative to the variants' file (an embedded set's name as it is)."""
    from hdhils.params.io import MODELS

    return name if name in MODELS or Path(name).is_absolute() else str(path.parent / name)


def _parameter(column: str, ps) -> tuple[str, int | None]:
    """(parameter name, 0-based element or None) of a column: ``nf``, ``driveline.nf``, ``gear_rate[3]``."""
    match = ELEMENT.match(column)
    name, element = (match["name"], int(match["k"]) - 1) if match else (column, None)
    group, _, short = name.rpartition(".")
    if short not in ps.specs:
        import difflib

        near = difflib.get_close_matches(short, list(ps.specs), n=1)
        raise HdhilsError(f"not a parameter of the {ps.model} set" + (f" (did you mean {near[0]}?)" if near else ""))
    if group and ps.spec(short).group != group:
        raise HdhilsError(f"{short} is a parameter of {ps.spec(short).group}, not {group}")
    if element is not None and element < 0:
        raise HdhilsError("elements are counted from 1, as the official .m files index")
    return short, element


def _value(ps, name: str, element: int | None, value, updates: dict, folder: Path):
    """A cell's value: a number, an array (TOML), or ``@FILE`` the numbers of a CSV file (a row or
    a column: an array; rows of numbers: a table); with ``element``, the base's (or this
    variant's) array with that element replaced."""
    if isinstance(value, str) and value.startswith("@") and element is None:
        return _numbers_file(folder / value[1:])
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise HdhilsError(f"expected a number, found {value!r}") from None
    if element is None:
        return value
    current = np.array(updates[name].value if name in updates else ps[name], dtype=float)
    if current.ndim != 1:
        raise HdhilsError(f"{name} is a {'x'.join(map(str, current.shape))} table: set it whole (TOML) or by a fragment")
    if element >= current.size:
        raise HdhilsError(f"element {element + 1} of {name}, which has {current.size}")
    current[element] = float(value)
    return current


def _numbers_file(path: Path) -> np.ndarray:
    """The numbers of a CSV file of numbers only (no header): one row or one column an array."""
    from hdhils.fileio import read_text

    rows = [line.split(",") for line in read_text(path, "a CSV file of numbers").splitlines() if line.strip()]
    try:
        values = np.array([[float(v) for v in row] for row in rows])
    except ValueError as e:
        raise HdhilsError(f"{path}: expected numbers only (no header), {e}") from None
    if values.size == 0 or len({len(r) for r in rows}) > 1:
        raise HdhilsError(f"{path}: expected rows of numbers of one length")
    return values.ravel() if 1 in values.shape else values


def _fixed_by_procedure(ps, updates: dict, transmission: str | None) -> list[str]:
    """The settings the fuel-economy procedure replaces from the category (see the module)."""
    from hdhils.procedures.categories import category_spec
    from hdhils.procedures.fuel_economy import DEFAULT_CATEGORY, category_values, default_transmission

    fixed = category_values(ps, category_spec(DEFAULT_CATEGORY[ps.model]), transmission or default_transmission(ps.model))
    return [f"column {name}: the fuel-economy procedure sets it from the category (Ch.3 §3-2, Ch.1 §10): vary the "
            "category instead" for name in updates if name in fixed]
