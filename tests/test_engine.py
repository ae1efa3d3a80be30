"""The engine model's switches, command units, governors and rate outputs (Ch.1 §6-1, Table 2),
against values worked by hand from Attached Sheet 1."""
import numpy as np
import pytest
from numba import njit

from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.params.paramset import ParameterSet
from hdhils.plant.engine import (COMMAND_MM3_ST, COMMAND_NM, COMMAND_PCT, E_ISC, E_THROTTLE, ENGINE_OUTPUTS,
                                 command_throttle_pct, compile_engine, engine_outputs, engine_state, engine_step,
                                 speed_interval)
from hdhils.sim.parallel_sils import simulate

PS = reference("parallel")
DT = 0.0005


def edited(**values) -> ParameterSet:
    return ParameterSet("parallel", {**dict(PS.items()), **values}, "test")


@njit
def _steady(e, s, speed, throttle, firing, rev_control, ref, n):
    torque = 0.0
    for _ in range(n):
        torque = engine_step(e, s, speed, speed_interval(e, speed), throttle, firing, False, rev_control, ref, DT)
    return torque


def steady_nm(e, speed=1400.0, throttle=50.0, firing=True, rev_control=False, ref=0.0, n=400):
    s = engine_state(e)
    return _steady(e, s, speed, throttle, firing, rev_control, ref, n), s


def test_exhaust_brake_reads_its_own_map():
    # Attached Sheet 1 at 1400 r/min, 50 %: eg_tq_map 208, eg_tq_exbr_map 63; accessory_loss -1
    assert steady_nm(compile_engine(PS))[0] == pytest.approx(207.0, rel=1e-6)
    assert steady_nm(compile_engine(PS, exhaust_brake=True))[0] == pytest.approx(62.0, rel=1e-6)


def test_torque_limit_needs_switch_and_demand_and_reads_the_map_at_the_rate():
    ps = edited(eg_tq_limit_map=np.tile([0.0, 300.0], (7, 1)))  # 0 Nm at rate 0, 300 Nm at rate 1
    assert steady_nm(compile_engine(ps, torque_limit_demand=True, torque_limit_rate_pct=50.0))[0] == \
        pytest.approx(150.0 - 1.0, rel=1e-6)
    assert steady_nm(compile_engine(ps, torque_limit_demand=False, torque_limit_rate_pct=50.0))[0] == \
        pytest.approx(207.0, rel=1e-6)
    assert steady_nm(compile_engine(ps, torque_limit_switch=False, torque_limit_demand=True,
                                    torque_limit_rate_pct=50.0))[0] == pytest.approx(207.0, rel=1e-6)
    # Attached Sheet 1's map (600 Nm everywhere) never binds below its 630 Nm peak torque map
    assert steady_nm(compile_engine(PS, torque_limit_demand=True))[0] == pytest.approx(207.0, rel=1e-6)
    with pytest.raises(HdhilsError, match="Tq_limit_rate: expected 0-100 %, found 120"):
        compile_engine(PS, torque_limit_rate_pct=120.0)


def test_command_units_by_hand():
    e = compile_engine(PS)
    sb = speed_interval(e, 1400.0)
    assert command_throttle_pct(e, sb, 1400.0, 130.0, COMMAND_PCT) == 100.0
    # eg_tq_map at 1400 r/min: 150 Nm at 40 %, 208 Nm at 50 %
    assert command_throttle_pct(e, sb, 1400.0, 150.0, COMMAND_NM) == pytest.approx(40.0)
    assert command_throttle_pct(e, sb, 1400.0, 200.0, COMMAND_NM) == pytest.approx(40.0 + 10.0 * 50.0 / 58.0)
    # fuel map at 1400 r/min, 200 Nm: 7 L/h; 4 cylinders: 1400/60 * 2 strokes per second
    mm3_st = 7.0 * 1e6 / 3600.0 / (1400.0 / 60.0 * 2.0)  # 41.67 mm3/st
    assert command_throttle_pct(e, sb, 1400.0, mm3_st, COMMAND_MM3_ST) == pytest.approx(40.0 + 10.0 * 50.0 / 58.0)


def test_idle_speed_control_raises_the_throttle_only_below_the_idle_speed():
    e = compile_engine(PS)
    assert e.idle_rpm == 570.0  # the lowest non-zero eg_rev
    _, s = steady_nm(e, speed=560.0, throttle=0.0, n=1)
    assert s[E_THROTTLE] == pytest.approx(0.45 * 10.0 + 0.4 * 10.0 * DT) and s[E_ISC] == s[E_THROTTLE]
    _, s = steady_nm(e, speed=580.0, throttle=0.0, n=1)
    assert s[E_THROTTLE] == 0.0 and s[E_ISC] == 0.0
    _, s = steady_nm(e, speed=560.0, throttle=30.0, n=1)  # the command is above what the ISC asks
    assert s[E_THROTTLE] == 30.0 and s[E_ISC] == 0.0
    _, s = steady_nm(compile_engine(PS, idle_adjust_rpm=100.0), speed=580.0, throttle=0.0, n=1)
    assert s[E_THROTTLE] == pytest.approx(0.45 * 90.0 + 0.4 * 90.0 * DT)
    _, s = steady_nm(e, speed=560.0, throttle=0.0, firing=False, n=1)  # fuel cut: no idle control
    assert s[E_THROTTLE] == 0.0


def test_revolution_limit_demand_caps_the_throttle_by_the_pid():
    e = compile_engine(PS, rev_limit_demand=True)
    _, s = steady_nm(e, speed=3990.0, throttle=50.0, n=1)  # Rev_limit 4000 r/min
    assert s[E_THROTTLE] == pytest.approx(0.45 * 10.0 + 0.4 * 10.0 * DT)
    _, s = steady_nm(e, speed=3000.0, throttle=50.0, n=1)
    assert s[E_THROTTLE] == 50.0
    _, s = steady_nm(compile_engine(PS), speed=3990.0, throttle=50.0, n=1)
    assert s[E_THROTTLE] == 50.0


@njit
def _outputs(e, s, speed, row):
    engine_outputs(e, s, speed, row, 0)


def test_rate_outputs_by_hand():
    e = compile_engine(PS)
    torque, s = steady_nm(e)  # 1400 r/min, 50 %
    row = np.zeros(len(ENGINE_OUTPUTS))
    _outputs(e, s, 1400.0, row)
    out = dict(zip(ENGINE_OUTPUTS, row))
    # eg_max_trq 580 Nm and eg_loss -82 Nm at 1400 r/min; the peak of eg_max_trq 630 Nm
    assert out["EgMaxTq"] == 580.0 and out["EgLossTq"] == -82.0
    assert out["Eng_Tq_rate"] == pytest.approx(207.0 / 580.0, rel=1e-6)
    assert out["Eng_Tq_rate2"] == pytest.approx(207.0 / 630.0, rel=1e-6)
    assert out["Loss_Tq_rate"] == pytest.approx(82.0 / 580.0) and out["Loss_Tq_rate2"] == pytest.approx(82.0 / 630.0)
    assert out["Driver_demand_rate"] == pytest.approx(208.0 / 580.0)
    assert out["DRV_demand_Inj"] == 0.0 and out["ISC"] == 0.0  # Sheet 1's injection maps are all zeros


def test_a_run_idles_at_the_adjusted_speed_and_reports_the_isc_injection():
    # 0.1 mm3/st per % of the idle-speed control's throttle, at every idle-speed command
    ps = edited(idle_rev_map=np.tile(0.1 * np.asarray(PS["isc"]), (5, 1)))
    t = np.arange(0.0, 70.5, 0.5)
    v = np.interp(t, [0.0, 20.0, 30.0, 45.0, 70.0], [0.0, 40.0, 40.0, 0.0, 0.0])
    c = simulate(ps, t, v, engine_switches={"idle_adjust_rpm": 100.0}).channels
    idle = c["Speed_Out"] < 0.01
    end = slice(-50, None)  # the last 5 s, at rest
    assert np.all(idle[end]) and np.abs(c["Ne_rpm_Out"][end] - 670.0).max() < 1.0
    assert np.allclose(c["ISC"][end], 0.1 * c["Eg_Tq_map_sirei"][end]) and c["ISC"][-1] > 0.0


def test_an_injection_command_needs_the_cylinder_count():
    e = compile_engine(reference("series"))
    assert e.strokes_per_rev == 0.0  # Attached Sheet 2 has no cylinder
    with pytest.raises(ValueError, match="cylinder count"):
        command_throttle_pct(e, speed_interval(e, 1400.0), 1400.0, 40.0, COMMAND_MM3_ST)


def test_a_torque_column_reads_the_map_at_its_throttle_to_the_bit():
    """torque_column (the reference ECU's reads of the map at 0 %, 50 %, 100 %) gives map_torque_nm's
    numbers exactly, at grid and mid-grid speeds and beyond the axis; by hand: Attached Sheet 1 at
    1400 r/min, 50 % is 208 Nm (the exhaust-brake map's 63 Nm with the exhaust brake)."""
    from hdhils.maps import along
    from hdhils.plant.engine import map_torque_nm, torque_column

    for e in (compile_engine(PS), compile_engine(PS, exhaust_brake=True)):
        rng = np.random.default_rng(3)
        for pct in (0.0, 35.0, 50.0, 100.0):
            column = torque_column(e, pct)
            for speed in np.concatenate([e.speed_axis, rng.uniform(-200.0, 4000.0, 200)]):
                sb = speed_interval(e, speed)
                assert along(column, sb) == map_torque_nm(e, sb, pct)
    assert along(torque_column(compile_engine(PS), 50.0), speed_interval(compile_engine(PS), 1400.0)) == 208.0
    e = compile_engine(PS, exhaust_brake=True)
    assert along(torque_column(e, 50.0), speed_interval(e, 1400.0)) == 63.0
