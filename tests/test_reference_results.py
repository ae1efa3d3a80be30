"""Attached Sheets 3 and 4: the corrections hold against their evidence; the sheets' own
relations (shared/seed/ERRATA.md "Checks that hold") hold on the corrected data."""
import numpy as np
import pytest

from hdhils.maps import Table
from hdhils.params import reference
from hdhils.procedures.reference_results import CORRECTIONS, reference_results

DT_S = 0.1


def _row(res, t):
    return int(np.flatnonzero(np.isclose(res.time_s, t))[0])


def _coulomb_soc(res, capacity_ah):
    i = res["RESS Current"]
    soc = res["RESS SOC"]
    # SOC = SOC0 - integral(I dt) / (C * 3600) * 100 (Ch.1 §6-3), trapezoid over the 0.1 s samples
    charge = np.concatenate([[0.0], np.cumsum((i[1:] + i[:-1]) / 2 * DT_S)])
    return soc[0] - charge / (capacity_ah * 3600) * 100


def _terminal_voltage(model, res):
    ps = reference(model)
    vo = Table.from_parameters(ps, "disch_open_voltage")(res["RESS SOC"])
    return vo - ps["disch_inside_resi"][0] * res["RESS Current"]


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_battery_relations_hold_on_the_corrected_sheets(model):
    res = reference_results(model)
    # V = Vo(SOC) - R*I with R = 0.001 Ohm: within 0.11 V, the sheets' 0.01 V print plus SOC rounding
    assert np.abs(_terminal_voltage(model, res) - res["RESS Voltage"]).max() <= 0.11
    # SOC is the coulomb count of the current over 6 Ah: within 0.03 %, the 0.01 % print accumulating
    assert np.abs(_coulomb_soc(res, reference(model)["batt_capacity"]) - res["RESS SOC"]).max() <= 0.03


def test_uncorrected_sheets_fail_those_relations():
    for model in ("parallel", "series"):
        res = reference_results(model, corrected=False)
        assert np.abs(_coulomb_soc(res, 6.0) - res["RESS SOC"]).max() > 0.09


def test_r2_motor_speed_over_transmission_input_is_2_88():
    res = reference_results("parallel")
    k = _row(res, 21.8)
    assert res["Motor Rev"][k] / res["Ne_rpm Out"][k] == pytest.approx(1.6 * 1.8, abs=0.01)


def test_r3_motor_speed_over_wheel_speed_is_6_2_times_6_1():
    res = reference_results("series")
    k = _row(res, 54.5)
    wheel_rpm = res["Vehicle Speed"][k] / 3.6 / 0.47 * 60 / (2 * np.pi)
    assert res["Motor Speed"][k] / wheel_rpm == pytest.approx(6.2 * 6.1, rel=0.01)


def test_r4_generator_torque_ramp_steps_by_12_nm():
    res = reference_results("series")
    k = _row(res, 35.7)
    assert np.diff(res["Gen_Tq Nm"][k - 2:k + 3]) == pytest.approx([12.0] * 4)


def test_initial_row_and_every_correction_applied():
    for model in ("parallel", "series"):
        full = reference_results(model, include_initial_row=True)
        assert full.time_s[0] == 0.0 and all(full[n][0] == 0.0 for n in full.names)
        res = reference_results(model)
        assert res.time_s[0] == pytest.approx(0.1)
        assert res.corrections == tuple(c for c in CORRECTIONS if c.model == model)
    assert reference_results("series")["RESS Current"][0] == pytest.approx(3.0)  # 1.0 A + 2.0 A accessories
