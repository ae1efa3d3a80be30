"""Gear positions for MT and AT (Ch.1 §11 (1)): the full-load strategy, schedule files, the kernel
following a schedule, and the fuel-economy procedure with them."""
import json

import numpy as np
import pytest

from hdhils.cycles.cycle import Cycle
from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.procedures.gears import forward_gears, full_load_schedule, read_shift_schedule, start_gear
from hdhils.sim.parallel_sils import simulate
from test_cli import assert_user_error, hdhils

PS = reference("parallel")


def _constant(speed_kmh, seconds=20):
    t = np.arange(0.0, seconds + 1.0)
    return Cycle("c", t, np.full(t.size, float(speed_kmh)), np.zeros(t.size), "test")


def test_forward_gears_and_start_gear_of_the_embedded_set():
    positions, ratios = forward_gears(PS)
    # shift_p 10 repeats the ratio of 6th (gear_rate 1.3333) and is left out
    assert list(positions) == [1, 2, 3, 4, 5, 6]
    assert ratios == pytest.approx([6.7, 4.0, 2.3, 1.4, 1.0, 0.75], rel=1e-9)
    assert start_gear(PS) == 2.0


def test_full_load_strategy_by_hand_at_constant_speeds():
    # low_rpm = idle 570 + 0.2 x (rated 3000 - 570) = 1056 r/min (rated: most power on eg_max_trq,
    # 630 Nm x 3000 r/min); engine speed = v / rd x nf x n x 60 / 2pi
    rpm = lambda kmh, n: kmh / 3.6 / 0.4 * 4.9 * n * 60.0 / (2.0 * np.pi)  # noqa: E731
    assert rpm(60.0, 0.75) > 1056.0  # 6th turns fast enough at 60 km/h ...
    assert np.all(full_load_schedule(PS, _constant(60.0)) == 6.0)
    assert rpm(20.0, 2.3) > 1056.0 > rpm(20.0, 1.4)  # ... at 20 km/h only 3rd and below
    assert np.all(full_load_schedule(PS, _constant(20.0)) == 3.0)
    stop = Cycle("s", np.arange(5.0), np.zeros(5), np.zeros(5), "test")
    assert np.all(full_load_schedule(PS, stop) == 2.0)  # at rest: the start gear


def test_a_steep_climb_needs_a_lower_gear_than_the_level_road():
    level = full_load_schedule(PS, _constant(60.0))
    t = np.arange(0.0, 21.0)
    hill = full_load_schedule(PS, Cycle("h", t, np.full(t.size, 60.0), np.full(t.size, 8.0), "test"))
    assert hill[-1] < level[-1]


def test_shift_schedule_file_errors(tmp_path):
    cycle = _constant(30.0, 10)
    good = tmp_path / "g.csv"
    good.write_text("time_s,gear\n0,2\n4.5,3\n")
    gears = read_shift_schedule(good, PS, cycle)
    assert list(gears) == [2, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3]  # held from each row to the next
    bad = tmp_path / "b.csv"
    bad.write_text("time_s,gear\n0,2\n5,7\n")
    with pytest.raises(HdhilsError, match=r"b.csv:3: gear 7 is not a forward gear of the vehicle"):
        read_shift_schedule(bad, PS, cycle)
    bad.write_text("time_s,gear\n0,2\n0,3\n")
    with pytest.raises(HdhilsError, match=r"b.csv:3: time 0 s does not follow 0 s"):
        read_shift_schedule(bad, PS, cycle)
    bad.write_text("time_s,gear\n3,2\n")
    with pytest.raises(HdhilsError, match=r"b.csv:2: the schedule starts at 3 s, after the mode's start at 0 s"):
        read_shift_schedule(bad, PS, cycle)


def test_the_closed_loop_follows_a_gear_schedule():
    t = np.arange(0.0, 31.0)
    v = np.minimum(t, 15.0) * 2.0  # to 30 km/h
    gears = np.where(t < 12.0, 2.0, 4.0)
    run = simulate(PS, t, v, gear_schedule=gears)
    shift = run.channels["shift_p"]
    assert np.all(shift[run.time_s < 12.0] == 2.0) and np.all(shift[run.time_s > 12.1] == 4.0)
    with pytest.raises(HdhilsError, match="a gear for every sample"):
        simulate(PS, t, v, gear_schedule=gears[:-1])


def test_fuel_economy_at_with_a_schedule_file_end_to_end(tmp_path):
    from hdhils.cycles import load_cycle

    city = load_cycle("je05")
    schedule = tmp_path / "je05_gears.csv"
    gears = full_load_schedule(PS, city)
    schedule.write_text("time_s,gear\n" + "".join(f"{t:g},{g:g}\n" for t, g in zip(city.time_s, gears)))
    out = tmp_path / "fe.json"
    r = hdhils("fuel-economy", "--transmission", "AT", "--shift-schedule", schedule, "--json", out)
    assert r.returncode == 3, r.stderr  # hdhils's own model fails the operation check (Ch.3 §3-1): never PASS
    doc = json.loads(out.read_text())
    assert not doc["pass"] and [p["status"] for p in doc["prerequisites"]] == ["FAIL", "not shown", "not shown"]
    assert doc["transmission"] == "AT"
    for mode, factor in (("city", 0.91), ("intercity", 0.96), ("urban", 0.91)):  # Ch.3 §3-5
        m = doc["modes"][mode]
        assert m["km_per_l"] == pytest.approx(m["distance_km"] / m["fuel_l"] * factor, rel=1e-3)
    report = tmp_path / "report"
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,gear\n0,2\n100,9\n")
    assert_user_error(hdhils("fuel-economy", "--transmission", "MT", "--shift-schedule", bad, "--report", report),
                      "gear 9 is not a forward gear")
    assert_user_error(hdhils("fuel-economy", "series", "--shift-schedule", schedule, "--report", report),
                      "a series HEV has no transmission")
    assert not report.exists()
