"""The capacitor model (RESS_change = 1; hdhils.plant.capacitor) against hand-worked values of the
Attached Sheet 1 capacitor: 35 F, cap_max_vol 330 V, cap_max_vol_ch 350 V, capa_r 0.095 Ohm, 93 %."""
import math

import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.plant import driveline as D
from hdhils.plant.capacitor import energy_soc_pct, open_voltage_by_energy_v

PS = reference("parallel")
DT = PS["stepsize"]


def _state(b, soc):
    return D.initial_state(b, soc, 2.0)


def _discharge_current(vo, power_w, r=0.095):
    return (vo - math.sqrt(vo * vo - 4.0 * r * power_w)) / (2.0 * r)  # the root of R I^2 - Vo I + P = 0


def test_initial_state_by_each_soc_reading():
    assert D.initial_soc_pct(PS, "capacitor") == 93.0 and D.initial_soc_pct(PS) == 60.0
    b = D.compile_storage(PS, "capacitor")
    assert _state(b, 93.0)[D.V_TERMINAL] == pytest.approx(0.93 * 330.0, rel=1e-15)  # 306.9 V
    b = D.compile_storage(PS, "capacitor", "energy")
    assert _state(b, 93.0)[D.V_TERMINAL] == pytest.approx(330.0 * math.sqrt(0.93), rel=1e-15)  # 318.24 V
    assert energy_soc_pct(open_voltage_by_energy_v(42.0, 330.0), 330.0) == pytest.approx(42.0, rel=1e-14)


def test_one_discharge_step_by_hand_voltage_reading():
    """30 kW from 306.9 V: I = (Vo - sqrt(Vo^2 - 4 R P)) / (2 R) = 100.90 A; Vs = Vo - R I; the open
    voltage falls by I dt / C, so the SOC by I dt / (C x 330 V) x 100."""
    b = D.compile_storage(PS, "capacitor", accessories=(False, False))
    x = _state(b, 93.0)
    current = D.storage_step(b, x, 30000.0)
    expected = _discharge_current(306.9, 30000.0)
    assert expected == pytest.approx(100.903, abs=1e-3)
    assert current == pytest.approx(expected, rel=1e-12)
    assert x[D.V_TERMINAL] == pytest.approx(306.9 - 0.095 * expected, rel=1e-12)
    assert x[D.SOC] == pytest.approx(93.0 - expected * DT / (35.0 * 330.0) * 100.0, rel=1e-12)
    assert x[D.STORAGE_LIMITED_S] == 0.0


def test_one_discharge_step_by_hand_energy_reading():
    b = D.compile_storage(PS, "capacitor", "energy", accessories=(False, False))
    x = _state(b, 93.0)
    vo = 330.0 * math.sqrt(0.93)
    current = D.storage_step(b, x, 30000.0)
    assert current == pytest.approx(_discharge_current(vo, 30000.0), rel=1e-12)
    assert x[D.SOC] == pytest.approx(((vo - current * DT / 35.0) / 330.0) ** 2 * 100.0, rel=1e-12)


def test_charging_is_held_at_the_charging_voltage():
    """100 kW into a full capacitor (330 V) would need -280.4 A and 356.6 V at the terminals; held at
    cap_max_vol_ch = 350 V the current is (330 - 350) / 0.095 = -210.5 A, and the step is counted."""
    b = D.compile_storage(PS, "capacitor", accessories=(False, False))
    x = _state(b, 100.0)
    current = D.storage_step(b, x, -100000.0)
    assert current == pytest.approx(-20.0 / 0.095, rel=1e-12)
    assert x[D.V_TERMINAL] == pytest.approx(350.0, rel=1e-12)
    assert x[D.STORAGE_LIMITED_S] == DT
    x = _state(b, 50.0)  # at 165 V the same charge is not limited
    current = D.storage_step(b, x, -30000.0)
    assert (165.0 - 0.095 * current) * current == pytest.approx(-30000.0, rel=1e-12)
    assert x[D.STORAGE_LIMITED_S] == 0.0


def test_a_run_on_the_capacitor_counts_its_charge():
    from hdhils.sim.parallel_sils import simulate

    t = np.arange(0.0, 31.0)
    v = np.minimum(t, 20.0) * 2.0
    run = simulate(PS, t, v, ress="capacitor")
    ch = run.channels
    assert ch["RESS_SOC"][0] == 93.0 and ch["RESS_Voltage"][0] == pytest.approx(306.9)
    # the SOC moves by the coulomb count of the current on C x 330 V (the rectangle rule of the steps)
    assert ch["RESS_SOC"][-1] == pytest.approx(93.0 - run.delta_ah * 3600.0 / (35.0 * 330.0) * 100.0, rel=1e-9)
    assert run.delta_ah > 0.0


def test_unknown_switch_settings_are_refused():
    with pytest.raises(HdhilsError, match="RESS_change: expected one of battery, capacitor, found 'flywheel'"):
        D.compile_storage(PS, "flywheel")
    with pytest.raises(HdhilsError, match="capacitor SOC reading"):
        D.compile_storage(PS, "capacitor", "charge")


def test_cli_simulate_on_the_capacitor(tmp_path):
    from test_cli import hdhils

    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{t},{min(t, 10) * 2.0}\n" for t in range(21)))
    out = tmp_path / "run.csv"
    r = hdhils("simulate", "series", "--cycle", str(cycle), "--ress", "capacitor", "-o", str(out))
    assert r.returncode == 0 and "capacitor" in r.stdout, r.stderr
    header, first = out.read_text().splitlines()[:2]
    assert float(first.split(",")[header.split(",").index("RESS_SOC")]) == 93.0


@pytest.mark.parametrize("soc, ress, message", [
    ("150", "battery", "argument --soc: expected a number >= 0 and <= 100, found '150'"),
    ("-5", "capacitor", "argument --soc: expected a number >= 0 and <= 100, found '-5'"),
    ("0", "capacitor", "the storage's terminal voltage fell to 0 V"),  # an empty capacitor: 0 V
])
def test_an_impossible_initial_charge_is_a_clear_error(tmp_path, soc, ress, message):
    from test_cli import assert_user_error, hdhils

    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n1,2\n2,4\n")
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", "parallel", "--cycle", str(cycle), "--soc", soc, "--ress", ress, "-o", str(out)),
                      message)
    assert not out.exists()
