"""Battery processing, Ch.2 §5-1: Table 1 currents, least squares per depth, pack scaling."""
import numpy as np
import pytest

from hdhils.components import process_battery, synthetic
from hdhils.components.battery import pack_values, table1_currents_a
from hdhils.components.common import RuleFailure
from hdhils.params import reference
from hdhils.procedures.stats import linear_regression


def _write(tmp_path, text, name="battery.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _process(path, **kw):
    args = dict(capacity_ah=6.0, hour_rate_h=3.0, chemistry="nimh", v_min=5.0, v_max=20.0, units=25,
                connection_ohm=0.0002)
    args.update(kw)
    return process_battery(path, **args)


def test_table1_currents_worked_by_hand():
    # n x In = n x Cn/n = Cn; < 20 Ah: 1/3, 1, 5, 10 x Cn; >= 20 Ah: 1/3, 1, 2, 5 x Cn; capped at 200 A
    assert table1_currents_a(6.0, 3.0)[0] == "small"
    np.testing.assert_allclose(table1_currents_a(6.0, 3.0)[1], [2.0, 6.0, 30.0, 60.0])
    np.testing.assert_allclose(table1_currents_a(30.0, 1.0)[1], [10.0, 30.0, 60.0, 150.0])
    np.testing.assert_allclose(table1_currents_a(50.0, 3.0)[1], [50 / 3, 50.0, 100.0, 200.0])  # 250 -> 200


def test_least_squares_matches_numpy_polyfit_on_noisy_data():
    rng = np.random.default_rng(3)
    x = rng.uniform(-60, 60, 12)
    y = 285.0 - 0.03 * x + rng.normal(0, 0.2, 12)
    line = linear_regression(x, y)  # the least squares of §5-1-5
    ref = np.polyfit(x, y, 1)
    assert line.slope == pytest.approx(ref[0], rel=1e-12) and line.intercept == pytest.approx(ref[1], rel=1e-12)


def test_noise_free_data_recovers_resistance_and_open_voltage_to_1e_9(tmp_path):
    ps = reference("parallel")
    path = _write(tmp_path, synthetic.battery_csv(ps, np.random.default_rng(0), voltage_noise_v=0.0))
    res = _process(path).require()
    soc = np.array([20.0, 40.0, 60.0, 80.0])
    assert res.parameters["SOC"].tolist() == soc.tolist()
    expect_v = np.interp(soc, ps["SOC"], ps["disch_open_voltage"])
    np.testing.assert_allclose(res.parameters["disch_open_voltage"], expect_v, rtol=1e-9)
    np.testing.assert_allclose(res.parameters["ch_open_voltage"], np.interp(soc, ps["SOC"], ps["ch_open_voltage"]),
                               rtol=1e-9)
    np.testing.assert_allclose(res.parameters["disch_inside_resi"], 0.001, rtol=1e-9)
    np.testing.assert_allclose(res.parameters["ch_inside_resi"], 0.001, rtol=1e-9)
    assert res.parameters["batt_capacity"] == 6.0


def test_pack_scaling_by_hand():
    r, v = pack_values(0.0004, 12.0, 24, 0.002)  # Ch.2 §5-1-1 (1)
    assert r == pytest.approx(0.0004 * 24 + 0.002) and v == pytest.approx(288.0)


def test_measurements_beyond_the_voltage_limits_are_discarded_and_listed(tmp_path):
    text = synthetic.battery_csv(reference("parallel"), np.random.default_rng(0), voltage_noise_v=0.0)
    path = _write(tmp_path, text)
    # at 20 % SOC the unit's open voltage is 250/25 = 10 V and R = 0.0008/25 Ohm: the 60 A pulse reads
    # 10 - 60*3.2e-5 = 9.99808 V, the 30 A pulse 9.99904 V; a lower limit of 9.9985 V rejects the first only
    res = _process(path, v_min=9.9985)
    discarded = [n for n in res.notes if n.startswith("discarded")]
    assert len(discarded) == 1 and "beyond the lower discharge limit (Ch.2 §5-1-4 (6))" in discarded[0]
    res.require()


def test_capacity_class_mismatch_names_the_rule(tmp_path):
    # measured with the >= 20 Ah levels (1/3, 1, 2, 5 x Cn) for a battery declared as 15 Ah
    rows = ["depth_pct,current_a,voltage_v"]
    for d in (20, 50, 80):
        for i in (5.0, 15.0, 30.0, 75.0):
            rows += [f"{d},{i},{300 - 0.01 * i}", f"{d},{-i},{300 + 0.01 * i}"]
    path = _write(tmp_path, "\n".join(rows) + "\n")
    with pytest.raises(RuleFailure) as e:
        process_battery(path, capacity_ah=15.0, hour_rate_h=3.0, chemistry="nimh", v_min=0, v_max=1000).require()
    assert "Ch.2 §5-1-4 (6), Table 1" in str(e.value)
    assert "capacity class mismatch: the currents are the levels of the >= 20 Ah class" in str(e.value)


@pytest.mark.parametrize("change, clause, words", [
    (dict(hour_rate_h=1.0), "Ch.2 §5-1-1 (2)", "n = 1 h"),
    (dict(chemistry="li-ion", hour_rate_h=2.0), "Ch.2 §5-1-1 (2)", "n = 2 h"),
])
def test_hour_rate_rules(tmp_path, change, clause, words):
    path = _write(tmp_path, synthetic.battery_csv(reference("parallel"), np.random.default_rng(0)))
    with pytest.raises(RuleFailure) as e:
        _process(path, **change).require()
    assert clause in str(e.value) and words in str(e.value)


def test_fewer_than_three_depths_fail(tmp_path):
    text = synthetic.battery_csv(reference("parallel"), np.random.default_rng(0), depths=(20, 60))
    with pytest.raises(RuleFailure, match=r"Ch.2 §5-1-4 \(1\): depth of discharge at 3 levels or more — 2 levels"):
        _process(_write(tmp_path, text)).require()


def test_missing_column(tmp_path):
    from hdhils.errors import HdhilsError
    path = _write(tmp_path, "depth_pct,current_a\n20,2\n")
    with pytest.raises(HdhilsError, match=r"battery.csv:1: missing column voltage_v"):
        _process(path)
