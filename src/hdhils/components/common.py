"""What the three component procedures of Chapter 2 share: measurement files with units in
their column names, the list of rules checked, and the result handed to reports and to the
parameter set.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdhils.csvio import header_of, parse_csv, read_text
from hdhils.errors import HdhilsError

# Accepted units per quantity: column suffix -> factor to the unit the procedure works in.
UNITS: dict[str, dict[str, float]] = {
    "speed": {"rpm": 1.0},
    "torque": {"nm": 1.0},
    "command": {"pct": 1.0},
    "power": {"kw": 1.0, "w": 1e-3},
    "voltage": {"v": 1.0},
    "current": {"a": 1.0},
    "volume": {"l": 1.0, "ml": 1e-3},
    "mass": {"kg": 1.0, "g": 1e-3},
    "duration": {"s": 1.0},
    "temperature": {"c": 1.0},
    "depth": {"pct": 1.0},
}
CANONICAL = {"speed": "rpm", "torque": "nm", "command": "pct", "power": "kw", "voltage": "v", "current": "a",
             "volume": "l", "mass": "kg", "duration": "s", "temperature": "c", "depth": "pct"}


@dataclass(frozen=True)
class Check:
    """One rule of the procedure applied to the data: its clause, the figure found, the verdict."""

    rule: str
    clause: str
    passed: bool
    found: str


class RuleFailure(HdhilsError):
    """The data fail one or more rules of the procedure; nothing is written."""

    def __init__(self, component: str, checks: list[Check]):
        self.checks = [c for c in checks if not c.passed]
        lines = [f"{component}: {c.clause}: {c.rule} — {c.found}" for c in self.checks]
        super().__init__("\n".join(lines))


@dataclass
class ComponentResult:
    """Maps produced by a component procedure, by Attached-Sheet name, and how they were made."""

    component: str
    model: str
    parameters: dict[str, object]
    checks: list[Check]
    notes: list[str] = field(default_factory=list)
    inputs: list[Path] = field(default_factory=list)
    plots: list = field(default_factory=list)  # (caption, a callable drawing on a matplotlib Figure)

    def require(self) -> "ComponentResult":
        """Raise :class:`RuleFailure` if any rule failed."""
        if any(not c.passed for c in self.checks):
            raise RuleFailure(self.component, self.checks)
        return self


@dataclass(frozen=True)
class Measurements:
    """Columns of one file in the procedure's units, with each row's line in the file."""

    path: Path
    columns: dict[str, np.ndarray]
    text: dict[str, list[str]]
    lines: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def has(self, name: str) -> bool:
        return name in self.columns

    def where(self, index: int) -> str:
        return f"{self.path}:{self.lines[index]}"


def _find_column(path: Path, header: list[str], base: str, quantity: str) -> tuple[str, float] | None:
    """The header column for ``base`` (e.g. ``speed`` -> ``speed_rpm``) and its unit factor."""
    found = []
    for col in header:
        if col.startswith(base + "_"):
            unit = col[len(base) + 1:]
            if "_" in unit and unit.split("_")[0] in ("target",):  # speed_target_rpm is another column
                continue
            found.append((col, unit))
    known = [(c, UNITS[quantity][u]) for c, u in found if u in UNITS[quantity]]
    unknown = [c for c, u in found if u not in UNITS[quantity]]
    if len(known) > 1:
        raise HdhilsError(f"{path}:1: mixed units: {' and '.join(c for c, _ in known)} give the same quantity; "
                          f"keep one column")
    if not known and unknown:
        accepted = ", ".join(f"{base}_{u}" for u in UNITS[quantity])
        raise HdhilsError(f"{path}:1: column {unknown[0]!r}: unit not accepted for {quantity}; use {accepted}")
    return known[0] if known else None


def read_measurements(path: Path | str, required: dict[str, str], optional: dict[str, str] | None = None,
                      text_columns: tuple[str, ...] = ()) -> Measurements:
    """Read a CSV file with a header row whose numeric columns are named ``<name>_<unit>``.

    ``required`` and ``optional`` map a column's base name to its quantity (``{"speed":
    "speed"}`` accepts ``speed_rpm``); values are converted to the procedure's unit. Text
    columns are read as they are (lower case). Every problem names the file, the line and the column.
    """
    path = Path(path)
    text = read_text(path, "CSV text")
    header = header_of(text, str(path))
    found: dict[str, tuple[str, float]] = {}
    for base, quantity in {**required, **(optional or {})}.items():
        hit = _find_column(path, header, base, quantity)
        if hit is not None:
            found[base] = hit
        elif base in required:
            expected = " or ".join(f"{base}_{u}" for u in UNITS[quantity])
            raise HdhilsError(f"{path}:1: missing column {expected}; the columns are {', '.join(header)}")
    table = parse_csv(text, str(path), numeric=[col for col, _ in found.values()], text_columns=text_columns)
    columns = {base: table.columns[col] * factor for base, (col, factor) in found.items()}
    cells = {base: table.cells[col] for base, (col, _) in found.items()}
    cells.update({n: table.cells[n] for n in text_columns})
    return Measurements(path, columns, cells, table.lines)


def shaft_output_kw(torque_nm, speed_rpm):
    """P = 2*pi*T*N / (60*1000) [kW] (Ch.2 §4-4-3; the same relation gives engine power)."""
    return 2.0 * np.pi * np.asarray(torque_nm) * np.asarray(speed_rpm) / (60.0 * 1000.0)


def decimals(cell: str) -> int:
    """Digits after the decimal point as written (``'0.1200'`` -> 4, ``'1e-4'`` -> 4)."""
    text = cell.strip().lower()
    if "e" in text:
        mantissa, exp = text.split("e")
        return max(0, decimals(mantissa) - int(exp))
    return len(text.split(".")[1]) if "." in text else 0


def within_speed_tolerance(measured: np.ndarray, target: np.ndarray, pct: float, rpm: float) -> np.ndarray:
    """|measured - target| within the larger of ``pct`` % of the target and ``rpm`` r/min."""
    return np.abs(measured - target) <= np.maximum(np.abs(target) * pct / 100.0, rpm)


def count_check(rule: str, clause: str, found: int, minimum: int, what: str) -> Check:
    return Check(rule, clause, found >= minimum, f"{found} {what}")
