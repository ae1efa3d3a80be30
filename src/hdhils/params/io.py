"""Reading and writing parameter sets: TOML files, the official MATLAB files, embedded sets.

TOML layout (one table per component, keys by their Attached-Sheet names)::

    [meta]
    model = "parallel"            # or "series"
    source = "where the values come from"

    [vehicle]
    ms = 6000.0                   # [kg] vehicle mass at time of test
    ...

Arrays are nested lists in index order: ``motor_tq_drive[i][j][k]`` is MATLAB's
``motor_tq_drive(i+1, j+1, k+1)``.
"""
from __future__ import annotations

import functools
import re
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import tomli_w

from hdhils.errors import HdhilsError, Problem, ValidationError
from hdhils.fileio import read_text, write_files_atomically
from hdhils.params import matlab
from hdhils.params.paramset import ParameterSet, RawValue, build
from hdhils.params.schema import ALIASES, GROUPS, MATLAB_FILES, MODELS, SCHEMAS, is_map_file_parameter

REFERENCE_SOURCES = {
    "parallel": "Kokujikan No. 281 (2007), Attached Sheet 1: SILS reference parameters for the parallel "
                "HEV model, errata corrected (hdhils params/data/ERRATA.md)",
    "series": "Kokujikan No. 281 (2007), Attached Sheet 2: SILS reference parameters for the series "
              "HEV model, errata corrected (hdhils params/data/ERRATA.md)",
}


# --------------------------------------------------------------------------- TOML
def _toml_key_lines(text: str) -> dict[tuple[str, str], int]:
    """(table, key) -> line number of its assignment; '' is the top level."""
    lines: dict[tuple[str, str], int] = {}
    table, depth = "", 0
    for number, line in enumerate(text.splitlines(), 1):
        code = line.split("#", 1)[0]
        if depth == 0:
            header = re.match(r"\s*\[\s*([A-Za-z0-9_-]+)\s*\]\s*$", code)
            if header:
                table = header.group(1)
                lines.setdefault((table, ""), number)
                continue
            key = re.match(r"\s*([A-Za-z0-9_-]+)\s*=", code)
            if key:
                lines.setdefault((table, key.group(1)), number)
        depth += code.count("[") - code.count("]")
    return lines


def _where(path: Path, lines: dict, table: str, key: str) -> str:
    line = lines.get((table, key)) or lines.get((table, ""))
    return f"{path}:{line}" if line else str(path)


def read_toml(path: Path | str) -> tuple[str, str, bool, dict[str, RawValue], list[Problem]]:
    """A TOML parameter file's model, source, fragment flag, raw values and structural problems."""
    path = Path(path)
    text = read_text(path, "a TOML parameter file")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise HdhilsError(f"{path}: not valid TOML: {e}") from None
    lines = _toml_key_lines(text)
    problems: list[Problem] = []
    meta = doc.get("meta")
    if not isinstance(meta, dict) or meta.get("model") not in MODELS:
        found = meta.get("model") if isinstance(meta, dict) else None
        raise ValidationError([Problem(_where(path, lines, "meta", "model"), "meta.model",
                                       f"expected one of {', '.join(map(repr, MODELS))}, found {found!r}")])
    model = meta["model"]
    source = meta.get("source", str(path))
    fragment = meta.get("fragment", False)
    for key in meta:
        if key not in ("model", "source", "fragment"):
            problems.append(Problem(_where(path, lines, "meta", key), f"meta.{key}",
                                    "unknown key (meta holds only 'model', 'source' and 'fragment')"))
    if not isinstance(source, str):
        problems.append(Problem(_where(path, lines, "meta", "source"), "meta.source", "expected a string"))
    if not isinstance(fragment, bool):
        problems.append(Problem(_where(path, lines, "meta", "fragment"), "meta.fragment", "expected true or false"))
    specs = SCHEMAS[model]
    raw: dict[str, RawValue] = {}
    for table, content in doc.items():
        if table == "meta":
            continue
        if not isinstance(content, dict):
            home = specs[table].group if table in specs else None
            hint = f" (put it under [{home}])" if home else ""
            problems.append(Problem(_where(path, lines, "", table), table,
                                    f"must be inside a component table{hint}"))
            continue
        if table not in GROUPS:
            problems.append(Problem(_where(path, lines, table, ""), f"[{table}]",
                                    f"unknown table; expected one of {', '.join(GROUPS)}"))
            continue
        for key, value in content.items():
            where = _where(path, lines, table, key)
            if key in specs and specs[key].group != table:
                problems.append(Problem(where, f"{table}.{key}", f"belongs in [{specs[key].group}]"))
                continue
            raw[key] = RawValue(value, where)
    return model, source, bool(fragment), raw, problems


def load_toml(path: Path | str) -> ParameterSet:
    """Read and validate a complete TOML parameter file."""
    model, source, fragment, raw, problems = read_toml(path)
    if fragment:
        raise HdhilsError(f"{path}: is a fragment (some parameters of a set); merge it into a vehicle with "
                          "'hdhils params merge VEHICLE FRAGMENT -o OUT.toml'")
    try:
        ps = build(model, raw, source, str(path))
    except ValidationError as e:
        problems.extend(e.problems)
    if problems:
        raise ValidationError(problems)
    return ps


def merge(base: ParameterSet, updates: dict[str, RawValue], source: str) -> tuple[ParameterSet, list[str]]:
    """``base`` with some parameters replaced, validated as a whole.

    A table of ``base`` that is not replaced but whose axes are is resampled onto the new axes
    (clamped linear interpolation), and a note says so.
    """
    from hdhils.maps import Table

    raw = {name: RawValue(value, f"{base.source}") for name, value in base.items()}
    raw.update(updates)
    notes = []
    for name, spec in base.specs.items():
        if spec.kind != "table" or name in updates or not any(a in updates for a in spec.axes):
            continue
        new_axes = [np.asarray(raw[a].value, dtype=float).reshape(-1) for a in spec.axes]
        if all(n.shape == base[a].shape and np.array_equal(n, base[a]) for n, a in zip(new_axes, spec.axes)):
            continue
        grids = np.meshgrid(*new_axes, indexing="ij")
        values = Table.from_parameters(base, name).lookup(*grids).values
        raw[name] = RawValue(values, raw[name].where)
        notes.append(f"{name} resampled onto the new {' x '.join(spec.axes)} (clamped linear interpolation)")
    return build(base.model, raw, source, base.source), notes


def _toml_number(spec_kind: str, x) -> str:
    if spec_kind == "int":
        return str(int(x))
    return repr(float(x))


def _toml_array(arr: np.ndarray, indent: int) -> str:
    if arr.ndim == 1:
        return "[" + ", ".join(repr(float(v)) for v in arr) + "]"
    pad = " " * (indent + 4)
    inner = [pad + _toml_array(a, indent + 4) for a in arr]
    return "[\n" + ",\n".join(inner) + ",\n" + " " * indent + "]"


def dumps_toml_values(model: str, source: str, values: dict[str, object], fragment: bool = False) -> str:
    """Values of a model as TOML, one table per component, each key commented with unit and meaning."""
    specs = SCHEMAS[model]
    meta = {"model": model, "source": source}
    if fragment:
        meta["fragment"] = True
    kind = "fragment" if fragment else "set"
    out = [f"# hdhils parameter {kind} ({model} HEV model); units as in the Attached Sheets.\n",
           tomli_w.dumps({"meta": meta})]
    for group in GROUPS:
        names = [n for n in specs if specs[n].group == group and n in values]
        if not names:
            continue
        out.append(f"\n[{group}]\n")
        for name in names:
            spec, value = specs[name], values[name]
            note = f"  # [{spec.unit}] {spec.meaning}"
            if spec.axes:
                note += f"; axes: {' x '.join(spec.axes)}"
            if isinstance(value, np.ndarray):
                out.append(f"{name} = {_toml_array(value, 0)}{note}\n")
            else:
                out.append(f"{name} = {_toml_number(spec.kind, value)}{note}\n")
    return "".join(out)


def dumps_toml(ps: ParameterSet) -> str:
    """The set as TOML (see :func:`dumps_toml_values`)."""
    return dumps_toml_values(ps.model, ps.source, dict(ps.items()))


def save_toml(ps: ParameterSet, path: Path | str) -> None:
    write_files_atomically({Path(path): dumps_toml(ps)})


# --------------------------------------------------------------------------- MATLAB
def detect_model(names) -> str | None:
    """The model a MATLAB workspace belongs to, from the variables only one model has."""
    names = set(names)
    if "gen_rpm" in names:
        return "series"
    if "shift_p" in names:
        return "parallel"
    return None


def import_m(path: Path | str, model: str | None = None) -> tuple[ParameterSet, list[str]]:
    """Execute an official set file (it names its map file) and validate what it assigns.

    Returns the set and notes about spellings read as their canonical names.
    """
    path = Path(path)
    ws = matlab.run_script(path)
    model = model or detect_model(ws.variables)
    if model is None:
        raise HdhilsError(f"{path}: cannot tell whether this is a parallel or a series parameter set "
                          "(neither shift_p nor gen_rpm is assigned); give --model")
    aliases = ALIASES[model]
    raw: dict[str, RawValue] = {}
    notes: list[str] = []
    problems: list[Problem] = []
    for name, b in ws.variables.items():
        where = f"{b.path}:{b.line}"
        canonical = aliases.get(name, name)
        if canonical != name:
            if canonical in ws.variables:
                problems.append(Problem(where, name, f"both '{name}' and '{canonical}' are assigned; "
                                                     f"they are the same parameter"))
                continue
            notes.append(f"{where}: '{name}' read as '{canonical}' (a spelling of the published sheet)")
        raw[canonical] = RawValue(b.value, where)
    try:
        ps = build(model, raw, f"{path} (MATLAB)", str(path))
    except ValidationError as e:
        problems.extend(e.problems)
    if problems:
        raise ValidationError(problems)
    return ps, notes


def dumps_m(ps: ParameterSet) -> dict[str, str]:
    """The set as the two official files: file stem -> text. Values are written as numbers
    (derived values evaluated), each with its unit and meaning as a comment."""
    set_name, map_name = MATLAB_FILES[ps.model]
    header = f"% hdhils parameter set ({ps.model} HEV model), source: {ps.source}\n"
    set_lines = [header, "clear;\n", f"{map_name};\n"]
    map_lines = [header]
    for name, value in ps.items():
        spec = ps.spec(name)
        text = matlab.format_assignment(name, value, f"[{spec.unit}] {spec.meaning}")
        (map_lines if is_map_file_parameter(spec) else set_lines).append(text)
    return {set_name: "".join(set_lines), map_name: "".join(map_lines)}


def export_m(ps: ParameterSet, directory: Path | str) -> list[Path]:
    directory = Path(directory)
    files = {directory / f"{stem}.m": text for stem, text in dumps_m(ps).items()}
    write_files_atomically(files, [directory])
    return list(files)


# --------------------------------------------------------------------------- any source
@functools.lru_cache(maxsize=None)
def reference(model: str) -> ParameterSet:
    """The embedded SILS reference set of Attached Sheet 1 (parallel) or 2 (series)."""
    if model not in MODELS:
        raise HdhilsError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    with resources.as_file(resources.files("hdhils.params.data") / f"{model}.toml") as p:
        return load_toml(p)


def load(spec: str | Path, model: str | None = None) -> ParameterSet:
    """A parameter set from an embedded name (``parallel``, ``series``), a TOML or a ``.m`` file."""
    text = str(spec)
    if text in MODELS:
        ps = reference(text)
    else:
        path = Path(text)
        if not path.exists():
            raise HdhilsError(f"{path}: no such file (or give 'parallel' or 'series' for an embedded set)")
        if path.suffix.lower() == ".m":
            ps = import_m(path, model)[0]
        elif path.suffix.lower() == ".toml":
            ps = load_toml(path)
        else:
            raise HdhilsError(f"{path}: expected a .toml or .m parameter file")
    if model is not None and ps.model != model:
        raise HdhilsError(f"{spec}: is a {ps.model} parameter set, not {model}")
    return ps
