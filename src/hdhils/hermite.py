"""The Hermite interpolation program (Kokujikan No. 281, Ch.1 §2; Ch.2 §3-5-2 (4)).

Measured points lie on lines of constant ``y`` (for the engine: torque measured at about
10 speeds ``x`` for each of 8 command values ``y``). Ch.2 §3-5-2 (4) asks that "all recorded
data undergo the piecewise cubic Hermite interpolation" to give a table of at least 10 speeds
× 10 command values. The program does this in two passes of monotone piecewise cubic Hermite
interpolation (PCHIP, :class:`scipy.interpolate.PchipInterpolator`):

1. along ``x`` within each line of constant ``y``, evaluated at every ``x_grid`` value;
2. along ``y`` at every ``x_grid`` value, across the lines, evaluated at every ``y_grid`` value.

PCHIP is the shape-preserving Hermite scheme (Fritsch–Carlson slopes): it reproduces the data
points, adds no overshoot between them, and keeps monotone data monotone — what a measured
torque or fuel characteristic needs. Points belong to the same line when their ``y`` values
are equal. Grid values outside a line's data are an error unless ``extrapolate`` is set.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

from hdhils.csvio import read_csv
from hdhils.errors import HdhilsError

MIN_POINTS_PER_LINE = 2  # a cubic Hermite piece needs its two end points
RECOMMENDED_GRID = (10, 10)  # Ch.2 §3-5-2 (4): 10 or more speeds and 10 or more command values


class HermiteError(HdhilsError):
    """Data that the Hermite program cannot turn into a table."""


@dataclass(frozen=True)
class HermiteTable:
    """``values[i, j]`` at ``(x_grid[i], y_grid[j])``."""

    x_grid: np.ndarray
    y_grid: np.ndarray
    values: np.ndarray


def _grid(name: str, values) -> np.ndarray:
    g = np.asarray(values, dtype=float).reshape(-1)
    if g.size == 0:
        raise HermiteError(f"{name}: no grid values given")
    if not np.all(np.isfinite(g)):
        raise HermiteError(f"{name}: grid values must be finite")
    if np.any(np.diff(g) <= 0):
        raise HermiteError(f"{name}: grid values must be strictly increasing, found {g.tolist()}")
    return g


def _outside(grid: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return grid[(grid < lo) | (grid > hi)]


OUTSIDE = ("error", "extrapolate", "clamp")


def hermite_table(x, y, z, x_grid, y_grid, *, extrapolate: bool = False, outside: str | None = None,
                  single_point_lines: bool = False, labels: tuple[str, str] = ("x", "y"),
                  rows=None) -> HermiteTable:
    """Table ``z(x_grid, y_grid)`` from points ``(x, y, z)`` on lines of constant ``y``.

    ``outside`` says what grid values beyond a line's data (or beyond the lines) get:
    ``"error"`` (the default), ``"extrapolate"`` (the PCHIP end pieces; ``extrapolate=True`` is
    the same) or ``"clamp"`` (the end value of the data). ``single_point_lines`` accepts a line
    of one point as constant along x (an idle point of a fuel map). ``rows`` gives each point's
    line in the input file, for messages.
    """
    outside = outside or ("extrapolate" if extrapolate else "error")
    if outside not in OUTSIDE:
        raise HermiteError(f"outside must be one of {', '.join(OUTSIDE)}, found {outside!r}")
    x, y, z = (np.asarray(a, dtype=float).reshape(-1) for a in (x, y, z))
    if not (x.size == y.size == z.size):
        raise HermiteError(f"x, y and z have different lengths ({x.size}, {y.size}, {z.size})")
    for name, a in zip(("x", "y", "z"), (x, y, z)):
        if not np.all(np.isfinite(a)):
            raise HermiteError(f"{name} values must be finite (NaN or Inf found)")
    rows = np.arange(2, x.size + 2) if rows is None else np.asarray(rows)
    xg, yg = _grid(f"{labels[0]} grid", x_grid), _grid(f"{labels[1]} grid", y_grid)
    lx, ly = labels
    line_values = np.unique(y)
    if line_values.size < MIN_POINTS_PER_LINE:
        raise HermiteError(f"need at least {MIN_POINTS_PER_LINE} lines of constant {ly} to interpolate "
                           f"along {ly}, found {line_values.size}")
    if outside == "error":
        out = _outside(yg, line_values[0], line_values[-1])
        if out.size:
            raise HermiteError(f"{ly} grid value {out[0]:g} is outside the data [{line_values[0]:g}, "
                               f"{line_values[-1]:g}]; give --extrapolate (hdhils hermite) to allow it")
    along_x = np.empty((line_values.size, xg.size))
    for k, yv in enumerate(line_values):
        on_line = np.flatnonzero(y == yv)
        if on_line.size == 1 and single_point_lines:
            along_x[k] = z[on_line[0]]
            continue
        if on_line.size < MIN_POINTS_PER_LINE:
            raise HermiteError(f"line {ly} = {yv:g} has {on_line.size} point(s), at least "
                               f"{MIN_POINTS_PER_LINE} are needed (row {rows[on_line[0]]})")
        order = on_line[np.argsort(x[on_line], kind="stable")]
        xs = x[order]
        dup = np.flatnonzero(np.diff(xs) == 0)
        if dup.size:
            a, b = rows[order[dup[0]]], rows[order[dup[0] + 1]]
            raise HermiteError(f"line {ly} = {yv:g}: {lx} = {xs[dup[0]]:g} appears twice (rows {a} and {b})")
        if outside == "error":
            out = _outside(xg, xs[0], xs[-1])
            if out.size:
                raise HermiteError(f"line {ly} = {yv:g}: {lx} grid value {out[0]:g} is outside its data "
                                   f"[{xs[0]:g}, {xs[-1]:g}]; give --extrapolate (hdhils hermite) to allow it")
        at = np.clip(xg, xs[0], xs[-1]) if outside == "clamp" else xg
        along_x[k] = PchipInterpolator(xs, z[order], extrapolate=True)(at)
    at = np.clip(yg, line_values[0], line_values[-1]) if outside == "clamp" else yg
    values = PchipInterpolator(line_values, along_x, axis=0, extrapolate=True)(at).T
    return HermiteTable(xg, yg, np.ascontiguousarray(values))


# --------------------------------------------------------------------------- files
def read_points(path: Path | str, x_col: str, y_col: str, z_col: str):
    """Columns ``x_col``, ``y_col``, ``z_col`` of a CSV file with a header row, and each row's line."""
    t = read_csv(path, numeric=[x_col, y_col, z_col])
    return t.columns[x_col], t.columns[y_col], t.columns[z_col], t.lines


def table_csv(table: HermiteTable, x_label: str, y_label: str) -> str:
    """The table as CSV: a header ``x\\y, y1, y2, ...`` then one row per x grid value."""
    lines = [",".join([f"{x_label}\\{y_label}"] + [repr(float(v)) for v in table.y_grid])]
    for xv, row in zip(table.x_grid, table.values):
        lines.append(",".join([repr(float(xv))] + [repr(float(v)) for v in row]))
    return "\n".join(lines) + "\n"


def parse_grid(text: str, option: str) -> np.ndarray:
    """``"0,570,800"`` to an array; a clear error for anything that is not a number."""
    try:
        return np.array([float(v) for v in text.split(",") if v.strip()], dtype=float)
    except ValueError:
        raise HdhilsError(f"{option}: expected comma-separated numbers, found {text!r}") from None
