"""Ch.4 §9-3 and §11 pieces (hdhils.procedures.emission_validation): by hand and against scipy."""
import math

import numpy as np
import pytest
from scipy import stats

from hdhils.errors import HdhilsError
from hdhils.procedures import emission_validation as ev
from hdhils.procedures.stats import Regression


def test_power_by_hand():
    # 2 pi x 500 Nm x 1200 r/min / 60000 = 62.83 kW
    assert ev.power_kw(1200.0, 500.0) == pytest.approx(2 * math.pi * 10.0)


def test_measured_work_counts_negative_torque_as_zero():
    # 10 Hz, 3600 samples of 62.83 kW and 3600 of -10 kW: 360 s at 62.83 kW = 6.2832 kWh
    speed = np.full(7200, 1200.0)
    torque = np.r_[np.full(3600, 500.0), np.full(3600, -79.577)]
    assert ev.w_eng_act_kwh(speed, torque, 10.0) == pytest.approx(2 * math.pi * 10.0 * 360 / 3600)


def test_below_5_hz_the_positive_part_of_a_sign_change_is_counted():
    # 1 Hz: power 10, -10, 10 kW: two intervals, each half above zero: triangles of 10 kW x 0.5 s / 2
    speed = np.full(3, 1000.0)
    torque = np.array([10.0, -10.0, 10.0]) * 60000.0 / (2 * math.pi * 1000.0)
    assert ev.w_eng_act_kwh(speed, torque, 1.0) == pytest.approx(2 * (0.5 * 10.0 * 0.5) / 3600)
    # at 5 Hz and above the rule does not apply: the positive samples' rectangles
    assert ev.w_eng_act_kwh(speed, torque, 5.0) == pytest.approx(20.0 / 5.0 / 3600)


def test_reference_work_is_the_positive_part_of_the_1_hz_cycle():
    assert ev.w_eng_ref_kwh([1000.0, 1000.0, 1000.0], [100.0, -50.0, 100.0]) == pytest.approx(
        2 * 2 * math.pi * 100 * 1000 / 60000 / 3600)


def test_work_range_and_w_sys_by_hand():
    assert ev.work_difference_pct(9.0, 10.0) == pytest.approx(-10.0)
    lo, hi = ev.WORK_DIFFERENCE_RANGE_PCT
    assert (lo, hi) == (-15.0, 5.0)
    assert ev.w_sys_kwh(12.0, 9.0, 10.0) == pytest.approx(10.8)  # §11 (1): W_act < W_ref
    assert ev.w_sys_kwh(12.0, 10.5, 10.0) == 12.0  # §11 (2)


@pytest.mark.parametrize("seed", range(3))
def test_regression_by_the_documents_sums_equals_scipy(seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(600, 2400, 500)
    y = 1.02 * x - 15 + rng.normal(0, 40, 500)
    fit, ref = ev.regression(x, y), stats.linregress(x, y)
    assert fit.slope == pytest.approx(ref.slope, rel=1e-10) and fit.intercept == pytest.approx(ref.intercept, rel=1e-8)
    assert fit.r2 == pytest.approx(ref.rvalue ** 2, rel=1e-10)
    # and the document's own sums (§9-3-3 (1), (2)), written out
    n, sx, sy, sxx, syy, sxy = x.size, x.sum(), y.sum(), (x * x).sum(), (y * y).sum(), (x * y).sum()
    a = (n * sxy - sx * sy) / (n * sxx - sx ** 2)
    b = (sxx * sy - sx * sxy) / (n * sxx - sx ** 2)
    se = math.sqrt((n * syy - sy ** 2 - (n * sxy - sx * sy) ** 2 / (n * sxx - sx ** 2)) / (n * (n - 2)))
    r2 = ((n * sxy - sx * sy) / math.sqrt((n * sxx - sx ** 2) * (n * syy - sy ** 2))) ** 2
    assert (fit.slope, fit.intercept, fit.see, fit.r2) == pytest.approx((a, b, se, r2), rel=1e-8)
    assert fit.n == 500


def test_regression_refuses_too_few_or_constant_points():
    with pytest.raises(HdhilsError, match="3 or more points"):
        ev.regression([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(HdhilsError, match="an x that varies"):
        ev.regression([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])


def test_table3_limits_by_hand():
    # 600 Nm, 150 kW: SE 78 Nm, 12 kW; intercept max(20, 12) = 20 Nm, max(4, 3) = 4 kW
    lim = ev.table3_limits(600.0, 150.0)
    assert lim["speed"] == ev.Limits(100.0, (0.95, 1.03), 0.97, 50.0)
    assert lim["torque"].se_max == pytest.approx(78.0) and lim["torque"].intercept_max == 20.0
    assert lim["power"].se_max == pytest.approx(12.0) and lim["power"].intercept_max == 4.0
    # 1500 Nm, 400 kW: 2 % is larger (30 Nm, 8 kW)
    big = ev.table3_limits(1500.0, 400.0)
    assert big["torque"].intercept_max == pytest.approx(30.0) and big["power"].intercept_max == pytest.approx(8.0)
    fit = lambda a, b, se, r2: Regression(a, b, r2, se, 100)  # noqa: E731
    assert lim["torque"].check(fit(0.84, -19.0, 70.0, 0.881)) == {"se": True, "slope": True, "r2": True,
                                                                   "intercept": True}
    assert lim["torque"].check(fit(0.82, 21.0, 79.0, 0.879)) == {"se": False, "slope": False, "r2": False,
                                                                  "intercept": False}
    with pytest.raises(HdhilsError, match="expected values > 0"):
        ev.table3_limits(0.0, 150.0)


def test_exclusions_of_table_2_by_condition():
    ref_n = np.array([600.0, 1500.0, 1500.0, 1500.0, 1500.0, 2000.0])
    ref_t = np.array([0.0, -50.0, 400.0, 0.0, 100.0, 300.0])
    meas_n = np.array([650.0, 1500.0, 1500.0, 1500.0, 1500.0, 2000.0])
    meas_t = np.array([0.0, -40.0, 390.0, 20.0, 100.0, 300.0])
    flags = {"idle": np.array([1, 0, 0, 0, 0, 0], bool), "closed_throttle": np.array([1, 0, 0, 1, 0, 0], bool),
             "full_load": np.array([0, 0, 1, 0, 0, 0], bool),
             "generation_fixed_point": np.array([0, 0, 0, 0, 0, 1], bool)}
    ex = ev.exclusions(ref_n, ref_t, meas_n, meas_t, flags)
    assert ex["negative test torque"].tolist() == [0, 1, 0, 0, 0, 0]
    assert ex["full load, torque not the test torque"].tolist() == [0, 0, 1, 0, 0, 0]
    assert ex["closed throttle, torque above the test torque"].tolist() == [0, 0, 0, 1, 0, 0]
    assert ex["idle, speed above the test speed"].tolist() == [1, 0, 0, 0, 0, 0]
    assert ex["fixed-point generation"].tolist() == [0, 0, 0, 0, 0, 1]
    assert ex["speed"].tolist() == [1, 0, 0, 0, 0, 1]
    assert ex["torque"].tolist() == [0, 1, 1, 1, 0, 1]
    assert ex["power"].tolist() == [1, 1, 1, 1, 0, 0]


def test_a_known_lag_is_found():
    """A 10 Hz record lagging a 1 Hz cycle by 1.3 s: the shift found is 1.3 s."""
    t = np.arange(0.0, 600.0)
    rng = np.random.default_rng(1)
    speed = 1200 + 500 * np.sin(t / 17.0) + 100 * np.sin(t / 3.1)
    torque = 300 + 250 * np.sin(t / 11.0 + 1.0) + 60 * rng.normal(size=t.size)
    mt = np.arange(-5.0, 610.0, 0.1)
    meas_speed = np.interp(mt - 1.3, t, speed)
    meas_torque = np.interp(mt - 1.3, t, torque)
    assert ev.best_time_shift(t, speed, torque, mt, meas_speed, meas_torque) == pytest.approx(1.3, abs=1e-9)
    with pytest.raises(HdhilsError, match="does not cover the cycle"):
        ev.best_time_shift(t, speed, torque, mt[:100], meas_speed[:100], meas_torque[:100])
