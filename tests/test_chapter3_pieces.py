"""Kernel-independent pieces of Chapter 3: cycles, category specifications, fuel calculation."""
import json

import numpy as np
import pytest

from hdhils.cycles import load_cycle, urban_mode
from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.procedures.categories import TABLES, category_spec
from hdhils.procedures.fuel import (at_corrected, combined_km_per_l, electricity_balance_ratio,
                                    fuel_from_operating_points)
from test_cli import assert_user_error, hdhils


def test_shipped_cycles_match_their_sources_statistics():
    # shared/data/cycles/SOURCES.md: durations and trapezoidal distances
    assert load_cycle("je05").duration_s == 1829 and load_cycle("je05").distance_km == pytest.approx(13.892, abs=5e-4)
    u = urban_mode()
    assert (u.time_s[0], u.time_s[-1]) == (644.0, 1410.0) and u.distance_km == pytest.approx(2.883, abs=5e-4)
    assert load_cycle("whvc").distance_km == pytest.approx(20.072, abs=5e-4)
    assert load_cycle("hd-udds").speed_kmh.max() == pytest.approx(58.0 * 1.609344, abs=0.01)


@pytest.mark.parametrize("text, words", [
    ("time_s,speed_kmh\n0,0\n1,5\n3,6\n", ":4: a gap: time goes from 1 s to 3 s"),
    ("time_s,speed_kmh\n0,0\n1,5\n1,6\n", ":4: time 1 s does not follow 1 s"),
    ("time_s,speed_kmh\n0,0\n1,-2\n", ":3: negative speed -2 km/h"),
    ("time_s,speed\n0,0\n", ":1: missing column 'speed_kmh'"),
    ("time_s,speed_kmh\n0,0\n1,nan\n", ":3: column 'speed_kmh': expected a finite number"),
])
def test_bad_cycle_files(tmp_path, text, words):
    path = tmp_path / "c.csv"
    path.write_text(text)
    with pytest.raises(HdhilsError, match=words):
        load_cycle(path)


def test_category_t7_worked_by_hand():
    s = category_spec("T7")
    assert s.test_mass_kg == 4048 + 7483 / 2 + 55  # 7844.5 kg (Ch.1 §10-5, truck)
    assert s.mu_r == pytest.approx(0.00513 + 17.6 / 7844.5, rel=1e-12)
    assert s.mu_a_A == pytest.approx(0.00299 * 2.350 * 2.541 - 0.000832, rel=1e-12)
    assert s.intercity_ratio_pct == 10.0


def test_buses_and_tractors():
    br = category_spec("BR3")
    assert br.test_mass_kg == 7324 + 62 * 55 / 2  # 9029 kg (route bus)
    assert br.mu_r == pytest.approx(0.680 * (0.00513 + 17.6 / 9029), rel=1e-12)
    assert br.mu_a_A == pytest.approx(0.680 * (0.00299 * 2.304 * 2.949 - 0.000832), rel=1e-12)
    assert category_spec("BR3", bus_factor_on=("mu_a_A",)).mu_r == pytest.approx(0.00513 + 17.6 / 9029)
    assert br.intercity_ratio_pct == 0.0
    tt = category_spec("TT1")
    assert tt.height_m == 2.927 and tt.width_m == 2.490 and tt.intercity_ratio_pct == 20.0
    assert category_spec("TT1", width_m=2.5).mu_a_A == pytest.approx(0.00299 * 2.5 * 2.927 - 0.000832)
    assert len(TABLES) == 11 + 2 + 5 + 7


def test_category_cli_json_keys():
    doc = json.loads(hdhils("category", "T7", "--json", "-").stdout)
    assert list(doc) == ["category", "vehicle_type", "kerb_mass_kg", "max_load_kg", "riding_capacity", "height_m",
                         "width_m", "width_assumed", "test_mass_kg", "mu_r", "mu_a_A", "intercity_ratio_pct"]
    assert doc["width_assumed"] is False  # T7's width is printed (Table 1); a tractor's is not (Table 2)
    assert json.loads(hdhils("category", "TT1", "--json", "-").stdout)["width_assumed"] is True
    assert_user_error(hdhils("category", "T12"), "unknown category 'T12'")


def test_combined_and_at_and_electricity_balance_by_hand():
    # E = 1 / ((1 - 0.1)/5 + 0.1/8) = 1 / (0.18 + 0.0125) = 5.194805...
    assert combined_km_per_l(5.0, 8.0, 10.0) == pytest.approx(1 / 0.1925)
    assert at_corrected(5.0, "city", "AT") == pytest.approx(4.55) and at_corrected(5.0, "intercity", "AT") == 4.8
    assert at_corrected(5.0, "urban", "MT") == 5.0
    # 0.1 Ah at 288 V is 103680 J; 1.5 L of 0.835 kg/L at 43 MJ/kg is 53857500 J -> 0.0019251
    assert electricity_balance_ratio(0.1, 288.0, 1.5) == pytest.approx(103680 / 53857500)


def test_fuel_from_operating_points_by_hand():
    ps = reference("parallel")
    t = np.array([0.0, 10.0, 20.0])
    # at 2000 r/min and 200 Nm the map gives 12.0 L/h; constant for 20 s: 12 * 20 / 3600 = 0.0666... L
    r = fuel_from_operating_points(ps, t, np.full(3, 2000.0), np.full(3, 200.0), np.full(3, 36.0))
    assert r.fuel_l == pytest.approx(12.0 * 20 / 3600)
    assert r.distance_km == pytest.approx(0.2) and r.km_per_l == pytest.approx(0.2 / (12.0 * 20 / 3600))
    assert r.points_outside_map == 0
    r = fuel_from_operating_points(ps, t, np.full(3, 4000.0), np.full(3, 200.0))
    assert r.points_outside_map == 3 and r.fuel_l == pytest.approx(22.0 * 20 / 3600)  # held at 3200 r/min


def test_fuel_calc_cli(tmp_path):
    run = tmp_path / "run.csv"
    run.write_text("time_s,Ne_rpm_Out,Eng_Tq,Speed_Out\n0,2000,200,36\n10,2000,200,36\n20,2000,200,36\n")
    r = hdhils("fuel-calc", run, "parallel", "--json", "-")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["fuel_l"] == pytest.approx(12.0 * 20 / 3600)
    run.write_text("time_s,rpm,Eng_Tq\n0,2000,200\n10,2000,200\n")
    assert_user_error(hdhils("fuel-calc", run, "parallel"), "no engine speed column", "give --speed-col")
