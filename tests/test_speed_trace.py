"""Allowable errors in speed and time (Ch.3 §3-3, Table 1, Fig. 1)."""
import numpy as np
import pytest

from hdhils.cycles import load_cycle
from hdhils.procedures.speed_trace import check_speed_trace, tolerance_band


def test_band_by_hand_on_a_ramp():
    # reference 0 km/h until 10 s, then +1 km/h per s: at t = 12 the window [11, 13] spans 1..3 km/h
    rt = np.arange(0.0, 31.0)
    rv = np.clip(rt - 10.0, 0.0, None)
    lower, upper = tolerance_band(rt, rv, [12.0, 10.0, 5.0])
    assert lower.tolist() == pytest.approx([1.0 - 2.0, 0.0 - 2.0, -2.0])
    assert upper.tolist() == pytest.approx([3.0 + 2.0, 1.0 + 2.0, 2.0])


def test_band_takes_the_peak_inside_the_window():
    rt = np.array([0.0, 1.0, 2.0, 3.0])
    rv = np.array([0.0, 10.0, 0.0, 0.0])  # a 1 s peak
    lower, upper = tolerance_band(rt, rv, [1.5])
    assert upper[0] == pytest.approx(12.0) and lower[0] == pytest.approx(-2.0)


def test_following_je05_late_by_0_9_s_passes_and_by_2_s_fails():
    je05 = load_cycle("je05")
    t = np.arange(0.0, 1829.0, 0.1)
    late = np.interp(t - 0.9, je05.time_s, je05.speed_kmh)
    ok = check_speed_trace(t, late, je05.time_s, je05.speed_kmh)
    assert ok.passed and ok.deviations == []
    bad = check_speed_trace(t, np.interp(t - 2.0, je05.time_s, je05.speed_kmh), je05.time_s, je05.speed_kmh)
    assert not bad.passed and bad.cumulative_s > 2.0 and bad.deviations[0].start_s > 25.0


def test_deviation_durations_and_exclusions():
    rt = np.arange(0.0, 61.0)
    rv = np.full(rt.size, 50.0)
    t = np.arange(0.0, 60.0, 0.1)
    v = np.full(t.size, 50.0)
    v[(t >= 10.0) & (t < 10.8)] = 53.0  # 0.8 s above: allowed alone
    v[(t >= 20.0) & (t < 20.7)] = 47.0  # 0.7 s below
    v[(t >= 30.0) & (t < 30.9)] = 53.0  # 0.9 s above, at a gear change
    excluded = (t >= 29.5) & (t < 31.0)
    check = check_speed_trace(t, v, rt, rv, excluded=excluded)
    assert [(d.start_s, d.side, d.excluded) for d in check.deviations] == [(10.0, "above", False), (20.0, "below", False),
                                                                          (30.0, "above", True)]
    assert [d.duration_s for d in check.deviations] == pytest.approx([0.8, 0.7, 0.9])
    assert check.cumulative_s == pytest.approx(1.5) and check.passed
    v[(t >= 40.0) & (t < 41.2)] = 53.0  # 1.2 s: one deviation too long
    assert not check_speed_trace(t, v, rt, rv, excluded=excluded).passed


def test_full_load_shortfall_is_exempt():
    rt = np.arange(0.0, 11.0)
    rv = rt * 5.0
    t = np.arange(0.0, 10.0, 0.1)
    v = t * 4.0  # cannot keep up
    assert not check_speed_trace(t, v, rt, rv).passed
    assert check_speed_trace(t, v, rt, rv, exempt=np.ones(t.size, bool)).passed
