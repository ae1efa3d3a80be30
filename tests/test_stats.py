"""Regression statistics and the Table 1 criteria of Ch.1 §8."""
import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.procedures.stats import linear_regression, table1_check


def test_regression_worked_by_hand():
    # x = 1..4, y = 2, 4.1, 5.9, 8: xm = 2.5, ym = 5; Sxx = 5, Sxy = 9.9 -> slope 1.98, intercept 0.05
    # residuals y - (1.98x + 0.05) = -0.03, 0.09, -0.09, 0.03
    reg = linear_regression([1, 2, 3, 4], [2.0, 4.1, 5.9, 8.0])
    assert reg.slope == pytest.approx(1.98) and reg.intercept == pytest.approx(0.05)
    ss_res = 0.03 ** 2 + 0.09 ** 2 + 0.09 ** 2 + 0.03 ** 2  # 0.018
    ss_tot = 9 + 0.81 + 0.81 + 9  # (y - 5)^2 summed = 19.62
    assert reg.r2 == pytest.approx(1 - ss_res / ss_tot)
    assert reg.see == pytest.approx(np.sqrt(ss_res / 2))
    assert reg.n == 4


def test_r2_equals_squared_correlation():
    rng = np.random.default_rng(2)
    x = rng.normal(size=50)
    y = 3 * x + rng.normal(size=50)
    assert linear_regression(x, y).r2 == pytest.approx(np.corrcoef(x, y)[0, 1] ** 2, rel=1e-12)


def test_table1_criteria_at_their_bounds():
    x = np.linspace(-200.0, 100.0, 301)  # maximum magnitude 200: intercept limit 0.1
    assert table1_check("item", x, 1.0004 * x + 0.099).passed
    c = table1_check("item", x, 1.0006 * x)
    assert not c.slope_ok and c.intercept_ok and c.r2_ok
    c = table1_check("item", x, x + 0.11)
    assert c.slope_ok and not c.intercept_ok and c.intercept_limit == pytest.approx(0.1)
    rng = np.random.default_rng(0)
    c = table1_check("item", x, x + rng.normal(0, 10, x.size))
    assert not c.r2_ok


@pytest.mark.parametrize("x, y, words", [
    ([1, 2, np.nan], [1, 2, 3], "non-finite"),
    ([1, 1, 1], [1, 2, 3], "an x that varies"),
    ([1, 2], [1, 2, 3], "equal-length"),
])
def test_bad_input(x, y, words):
    with pytest.raises(HdhilsError, match=words):
        linear_regression(x, y)
