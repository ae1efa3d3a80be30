"""Regression statistics shared by the procedures: the operation check (Ch.1 §8, Table 1) and,
later, the engine-bench and HILS verifications (Ch.4, Ch.5).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdhils.constants import TABLE1_INTERCEPT_FRACTION, TABLE1_R2_MIN, TABLE1_SLOPE
from hdhils.errors import HdhilsError


@dataclass(frozen=True)
class Regression:
    """Least-squares line y = slope * x + intercept, its coefficient of determination r2 (NaN,
    undefined, when y is constant) and the standard error of estimate ``see`` (residual standard
    deviation, n - 2 degrees of freedom)."""

    slope: float
    intercept: float
    r2: float
    see: float
    n: int


def linear_regression(x, y) -> Regression:
    """Regression of ``y`` (the result checked) on ``x`` (the reference)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise HdhilsError(f"regression needs two equal-length vectors, found {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise HdhilsError("regression on non-finite values (NaN or Inf)")
    if x.size < 2 or np.ptp(x) == 0:
        raise HdhilsError("regression needs two or more points and an x that varies")
    xm, ym = x.mean(), y.mean()
    sxx = np.sum((x - xm) ** 2)
    sxy = np.sum((x - xm) * (y - ym))
    syy = np.sum((y - ym) ** 2)
    slope = sxy / sxx
    intercept = ym - slope * xm
    residual = y - (slope * x + intercept)
    ss_res = float(np.sum(residual ** 2))
    # a y that does not vary has no r² (the document's formulas divide by n Σy² - (Σy)² = 0): NaN,
    # which meets no limit; 1.0 here would pass a record of zeros
    r2 = 1.0 - ss_res / syy if syy > 0 else float("nan")
    see = float(np.sqrt(ss_res / (x.size - 2))) if x.size > 2 else float("nan")
    return Regression(float(slope), float(intercept), float(r2), see, int(x.size))


def r2_text(r2: float, digits: int = 4) -> str:
    """r² as a report shows it: "undefined" for a constant series (:func:`linear_regression`)."""
    return f"{r2:.{digits}f}" if np.isfinite(r2) else "undefined (constant)"


@dataclass(frozen=True)
class ItemCheck:
    """One verification item of Table 1: the regression and its three verdicts."""

    item: str
    regression: Regression
    intercept_limit: float
    slope_ok: bool
    intercept_ok: bool
    r2_ok: bool

    @property
    def passed(self) -> bool:
        return self.slope_ok and self.intercept_ok and self.r2_ok


def table1_check(item: str, reference, result) -> ItemCheck:
    """Ch.1 §8 Table 1 on one item: slope 0.9995-1.0005, |intercept| <= 0.05 % of the item's
    maximum value, r2 >= 0.995. The maximum value is taken as the largest magnitude of the
    reference, so that items that are mostly negative (regenerative current) get a limit too."""
    reg = linear_regression(reference, result)
    limit = TABLE1_INTERCEPT_FRACTION * float(np.max(np.abs(reference)))
    return ItemCheck(item, reg, limit, TABLE1_SLOPE[0] <= reg.slope <= TABLE1_SLOPE[1],
                     abs(reg.intercept) <= limit, reg.r2 >= TABLE1_R2_MIN)
