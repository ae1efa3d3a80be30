"""The exhaust-gas measurement cycle (Ch.4 §8): ``hdhils emission-cycle`` on the embedded vehicles,
and its pieces by hand."""
import json
import math

import numpy as np
import pytest

from hdhils.params import reference
from hdhils.procedures import emission_cycle as ec
from hdhils.procedures.emission_validation import full_load_maxima, power_kw
from hdhils.procedures.measurement_cycle import CYCLE_COLUMNS, FLAGS, read_cycle
from test_cli import assert_user_error, hdhils

JSON_KEYS = ("initial_soc_pct", "delta_ah", "dE_over_W", "speed_violations", "w_eng_ref_kwh", "w_sys_ref_kwh",
             "max_torque_nm", "max_power_kw", "n", "duration_s", "valid", "pass")


@pytest.fixture(scope="module", params=["parallel", "series"])
def made(request, tmp_path_factory):
    """``hdhils emission-cycle MODEL`` with every output: (model, result, cycle, JSON, report folder)."""
    folder = tmp_path_factory.mktemp(f"cycle_{request.param}")
    out, doc, report = folder / "cycle.csv", folder / "cycle.json", folder / "report"
    r = hdhils("emission-cycle", request.param, "-o", out, "--json", doc, "--report", report)
    return request.param, r, read_cycle(out), json.loads(doc.read_text()), report


def test_the_cycle_is_valid_but_not_for_approval(made):
    """§8-1-3, §8-1-4 hold on the embedded sets; the prerequisites do not (hdhils's own model fails
    the operation check, no Chapter 5 verification is given): exit 3 and the verdict says which."""
    model, r, cycle, doc, report = made
    assert r.returncode == 3, r.stderr
    assert all(k in doc for k in JSON_KEYS)
    assert doc["valid"] is True and doc["pass"] is False and doc["speed_violations"] == []
    assert "overall: NOT VALID FOR APPROVAL (Ch.4 §8-1-3, §8-1-4 met; not met: operation check FAIL, HILS " \
           "verification not shown, HILS running not shown)" in r.stdout
    assert [p["clause"] for p in doc["prerequisites"]] == ["Ch.4 §8-1-1, Ch.1 §8 Table 1", "Ch.4 §8-1-2, Ch.5",
                                                           "Ch.4 §8-1-3, Ch.1 §3-4"]
    assert doc["provenance"]["artefact"] == "emission-cycle" and doc["provenance"]["valid"] is False
    manifest = json.loads((report / "manifest.json").read_text())
    assert manifest["pass"] is False and manifest["verdict"].startswith("NOT VALID FOR APPROVAL")
    assert "Ch.4 §8-1-4" in (report / "index.html").read_text()


def test_the_electricity_balance_is_chapter_4s(made):
    """§8-1-4: dE = dAh x V_nominal in kWh over the cycle's positive engine work, below 0.03."""
    model, r, cycle, doc, _ = made
    v = doc["electricity_balance"]["nominal_voltage_v"]
    ps = reference(model)  # Ch.3's default: the discharge map's open voltage at 50 % SOC
    assert v == pytest.approx(np.interp(50.0, ps["SOC"], ps["disch_open_voltage"]), rel=1e-12)
    assert v == {"parallel": 282.5, "series": 305.0}[model]
    assert doc["dE_over_W"] == pytest.approx(doc["delta_ah"] * v / 1000.0 / doc["w_eng_ref_kwh"], rel=1e-12)
    assert abs(doc["dE_over_W"]) < 0.03 and doc["electricity_balance"]["limit"] == 0.03
    assert "not Ch.3's |dE/C| < 0.003" in r.stdout
    last = doc["soc_iterations"][-1]
    assert last["initial_soc_pct"] == doc["initial_soc_pct"] and last["dE_over_W"] == doc["dE_over_W"]


def test_the_file_is_the_1_hz_cycle_with_its_flags(made):
    model, _, cycle, doc, _ = made
    assert list(cycle.columns) == list(CYCLE_COLUMNS)
    assert np.array_equal(cycle.time_s, np.arange(1830.0)) and doc["n"] == 1830 and doc["duration_s"] == 1829.0
    speed, torque = cycle.columns["engine_speed_rpm"], cycle.columns["engine_torque_nm"]
    # W_eng_ref: the positive part of the 1 Hz cycle (§9-3-2 (2)), the file's values to 6 digits
    assert doc["w_eng_ref_kwh"] == pytest.approx(np.sum(np.maximum(power_kw(speed, torque), 0)) / 3600, rel=1e-5)
    work = cycle.columns["system_work_kwh"]
    assert np.all(np.diff(work) >= 0) and work[-1] == pytest.approx(doc["w_sys_ref_kwh"], rel=1e-5)
    # §8-2: where the torque was negative it is the friction curve eg_loss at that speed
    ps = reference(model)
    motoring = cycle.columns["motoring"] > 0.5
    assert motoring.sum() > 100
    assert np.allclose(torque[motoring], np.interp(speed[motoring], ps["eg_rev"], ps["eg_loss"]), rtol=1e-5,
                       atol=1e-3)
    assert np.all(torque[~motoring] >= 0.0)
    assert doc["flags"] == {k: int(np.sum(cycle.columns[k] > 0.5)) for k in FLAGS}
    idle = cycle.columns["idle"] > 0.5
    assert np.all(np.abs(speed[idle] - 570.0) <= 50.0) and np.all(cycle.columns["closed_throttle"][idle] > 0.5)
    if model == "series":  # no clutch, no gears; the reference ECU generates at 1500 r/min, 120 Nm
        assert doc["flags"]["gear_change"] == 0 and doc["flags"]["generation_fixed_point"] > 300
        fixed = cycle.columns["generation_fixed_point"] > 0.5
        assert np.all(np.abs(speed[fixed] - 1500.0) <= 15.0)
        assert doc["transmission"] == "none"
    else:
        assert doc["flags"]["gear_change"] > 10 and doc["flags"]["generation_fixed_point"] == 0
    assert doc["max_torque_nm"] == 630.0 and doc["max_power_kw"] == pytest.approx(2 * math.pi * 3000 * 630 / 60000)


def test_full_load_maxima_by_hand():
    ps = reference("parallel")  # eg_max_trq 630 Nm at 3000 r/min, 540 at 3200: the power peaks at 3000
    assert full_load_maxima(ps) == (630.0, pytest.approx(2 * math.pi * 3000 * 630 / 60000, rel=1e-12))
    # a falling segment T = 1000 - n / 2: n T peaks inside it, at 1000 r/min and 500 Nm
    assert full_load_maxima({"eg_rev": [0.0, 2000.0], "eg_max_trq": [1000.0, 0.0]}) == (
        1000.0, pytest.approx(2 * math.pi * 1000 * 500 / 60000, rel=1e-12))


def test_system_power_by_hand():
    """§11's shaft (the module's reading): the clutch's and the motor's power at the parallel
    model's transmission input; the traction motor's at the series model's."""
    ch = {"Ni_rpm": np.array([1000.0]), "Eg_Fuka_Nm": np.array([300.0]), "Motor_Rev": np.array([3000.0]),
          "Motor_Tq": np.array([-50.0]), "Motor_Speed": np.array([3000.0])}
    assert ec.system_power_kw("parallel", ch)[0] == pytest.approx(2 * math.pi * (300e3 - 150e3) / 60000)
    assert ec.system_power_kw("series", ch)[0] == pytest.approx(2 * math.pi * -150e3 / 60000)


def test_gear_change_periods_are_clutch_open_while_moving_with_a_new_gear():
    # samples: engaged in 2, open with 2 -> 3 (a change), engaged, open at rest (a stop), open moving, same gear
    clutch = np.array([100, 0, 0, 100, 100, 0, 0, 100, 0, 0, 100], float)
    gear = np.array([2, 2, 3, 3, 3, 3, 3, 3, 3, 3, 3], float)
    speed = np.array([10, 10, 10, 10, 5, 0, 0, 3, 8, 8, 8], float)
    mask = ec.gear_change_mask(np.arange(11.0), clutch, gear, speed)
    assert mask.tolist() == [False, True, True] + [False] * 8


def test_hold_shifts_takes_the_row_before_the_period():
    columns = {"engine_speed_rpm": np.array([1000.0, 1100, 900, 950, 1200]),
               "engine_torque_nm": np.array([100.0, 200, -50, 60, 300]),
               "gear_change": np.array([0.0, 0, 1, 1, 0]), "motoring": np.array([0.0, 0, 1, 0, 0]),
               "system_work_kwh": np.array([0.0, 1, 2, 3, 4])}
    held = ec.hold_gear_changes(columns)
    assert held["engine_speed_rpm"].tolist() == [1000, 1100, 1100, 1100, 1200]
    assert held["engine_torque_nm"].tolist() == [100, 200, 200, 200, 300]
    assert held["motoring"].tolist() == [0, 0, 0, 0, 0]
    assert held["gear_change"].tolist() == [0, 0, 1, 1, 0] and held["system_work_kwh"].tolist() == [0, 1, 2, 3, 4]


def test_hold_shifts_on_the_embedded_vehicle(made, tmp_path):
    """A series HEV has no gear changes: --hold-shifts leaves its cycle as it is."""
    model, _, cycle, doc, _ = made
    out = tmp_path / "held.csv"
    assert hdhils("emission-cycle", model, "-o", out, "--hold-shifts").returncode == 3
    held = read_cycle(out)
    shifting = held.columns["gear_change"] > 0.5
    if model == "series":
        assert not shifting.any()
        assert all(np.array_equal(held.columns[k], cycle.columns[k]) for k in CYCLE_COLUMNS)
        return
    first = int(np.flatnonzero(shifting)[0])
    assert held.columns["engine_speed_rpm"][first] == cycle.columns["engine_speed_rpm"][first - 1]
    assert np.array_equal(held.columns["engine_speed_rpm"][~shifting], cycle.columns["engine_speed_rpm"][~shifting])


def test_bad_emission_cycle_input_is_refused_before_the_work(tmp_path):
    assert_user_error(hdhils("emission-cycle", "-o", tmp_path / "no" / "c.csv"), "does not exist")
    assert_user_error(hdhils("emission-cycle", "-o", tmp_path / "c.xlsx"), "expected a .csv, .parquet or .mf4")
    assert_user_error(hdhils("emission-cycle", "series", "--transmission", "MT", "-o", tmp_path / "c.csv"),
                      "transmission must be one of none")
    assert_user_error(hdhils("emission-cycle", "--operation-check", tmp_path / "none.csv", "-o", tmp_path / "c.csv"),
                      "none.csv: cannot read")
    assert_user_error(hdhils("emission-cycle", "--nominal-voltage", "-5", "-o", tmp_path / "c.csv"), "expected a number")
    assert_user_error(hdhils("emission-cycle", "--verification", tmp_path / "v.json", "-o", tmp_path / "c.csv"),
                      "v.json: cannot read")
    assert list(tmp_path.iterdir()) == []


def test_the_shipped_example_cycle_is_what_emission_cycle_writes(made):
    """examples/emissions/cycle.csv stays the embedded parallel vehicle's cycle of this version
    (regenerate it with examples/emissions/make_bench_record.py when the model changes)."""
    from conftest import ROOT

    model, _, cycle, _, _ = made
    shipped = read_cycle(ROOT / "examples" / "emissions" / "cycle.csv")
    same = all(np.array_equal(shipped.columns[k], cycle.columns[k]) for k in CYCLE_COLUMNS)
    assert same == (model == "parallel")  # the example is the parallel vehicle's, not the series one's
