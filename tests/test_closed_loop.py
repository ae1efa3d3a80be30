"""The closed loop of the parallel model: engine model, driver, reference ECU rules, simulate."""
import numpy as np
import pytest
from numba import njit

from hdhils.control.driver import driver_force_n, driver_params
from hdhils.control.ecu_parallel import C_GEAR, C_SHIFT_TIMER, choose_gear, ecu_params, ecu_state, rolling_start
from hdhils.params import reference
from hdhils.plant.engine import E_FUEL_L, compile_engine, engine_state, engine_step, speed_interval
from hdhils.plant.vehicle import sheet_load_n
from hdhils.procedures.operation_check import check_results
from hdhils.procedures.sils import run_parallel_sils
from hdhils.sim.parallel_sils import simulate
from test_cli import assert_user_error, hdhils

PS = reference("parallel")


@njit
def _engine_run(e, s, n, speed, throttle, firing, starter, dt):
    out = np.empty(n)
    for k in range(n):
        out[k] = engine_step(e, s, speed, speed_interval(e, speed), throttle, firing, starter, False, 0.0, dt)
    return out


def test_engine_delay_block_and_lag_by_hand():
    e = compile_engine(PS)
    assert e.delay_steps == 20 and e.lag_s == 0.01  # Ch.1 §10-9: 0.01 s dead time, 0.01 s time constant
    s = engine_state(e)
    torque = _engine_run(e, s, 400, 1400.0, 50.0, True, False, 0.0005)
    target = 208.0 - 1.0  # eg_tq_map(1400 r/min, 50 %) + accessory_loss(1400) = 208 - 1
    assert np.all(torque[:20] == 0.0)  # nothing before the dead time has passed
    # after the dead time a first-order lag: 1 - (1 - dt/tau)^k of the target after k more steps
    k = 20
    assert torque[20 + k - 1] == pytest.approx(target * (1 - (1 - 0.05) ** k), rel=1e-12)
    assert torque[-1] == pytest.approx(target, rel=1e-6)
    assert s[E_FUEL_L] > 0.0


def test_starter_torque_ramp_is_st_tq_over_1_5_s():
    e = compile_engine(PS)
    s = engine_state(e)
    torque = _engine_run(e, s, 200, 0.0, 0.0, False, True, 0.0005)  # 0.1 s, engine at rest, not firing
    assert torque[-1] == pytest.approx(200.0 / 1.5 * 0.1, rel=1e-9)  # 13.33 Nm: Attached Sheet 3 shows 13.31


def test_gear_by_vehicle_speed_thresholds():
    q = ecu_params(PS)
    c = ecu_state(2.0)
    dwell = q.gear_dwell_s  # each speed is held longer than the dwell after a change
    assert [choose_gear(q, c, v, dwell) for v in (0.0, 19.9, 20.0, 35.0, 49.9, 50.0, 80.0, 39.0)] == \
        [2.0, 2.0, 3.0, 4.0, 5.0, 6.0, 6.0, 4.0]
    assert c[C_GEAR] == 4.0 and c[C_SHIFT_TIMER] == pytest.approx(PS["ch_time_tm_MT"])


def test_a_new_gear_is_held_for_the_dwell_unless_the_vehicle_stops():
    q = ecu_params(PS)
    c = ecu_state(2.0)
    assert choose_gear(q, c, 21.0, 0.1) == 3.0
    assert choose_gear(q, c, 19.0, q.gear_dwell_s - 0.2) == 3.0  # held: 0.2 s of the dwell left
    assert choose_gear(q, c, 19.0, 0.3) == 2.0
    choose_gear(q, c, 21.0, 0.1)
    assert choose_gear(q, c, 0.0, 0.1) == 2.0  # a stop ends the hold


def test_a_further_change_the_same_way_is_not_held():
    """Attached Sheet 3's downshifts, each at its threshold: 5-4 at 37.6 s, 4-3 at 39.6 s (2.0 s
    later), 3-2 at 41.0 s (1.4 s later, within the 2 s dwell)."""
    q = ecu_params(PS)
    c = ecu_state(2.0)
    rolling_start(q, c, 45.0)
    assert c[C_GEAR] == 5.0
    assert choose_gear(q, c, 39.9, 0.1) == 4.0
    assert choose_gear(q, c, 29.9, 2.0) == 3.0
    assert choose_gear(q, c, 19.6, 1.4) == 2.0 and c[C_SHIFT_TIMER] == pytest.approx(PS["ch_time_tm_MT"])
    assert choose_gear(q, c, 21.0, 0.5) == 2.0  # back up within the dwell: held


def test_driver_feed_forward_at_constant_speed_is_the_running_resistance():
    d = driver_params(PS)
    integral = np.zeros(1)
    t = np.array([0.0, 100.0])
    v = np.array([60.0, 60.0])
    force, v_ref = driver_force_n(d, integral, 50.0, 60.0 / 3.6, t[0], t[1] - t[0], v, 0.0005)
    assert v_ref == pytest.approx(60.0)
    assert force == pytest.approx(sheet_load_n(60.0, PS["la"], PS["lb"], PS["lc"], PS["ms"], 0.0, PS["g"]))


def test_sils_check_figures_do_not_regress():
    """Achieved with the reference ECU rules and the driver of this version
    (docs/parallel_model_notes.md). Session 16 (issue 26): the reference ECU decides the motor's
    command in % as Sheet 3's (65 % of assist, 78 % of regeneration; sent as the torque it gives),
    keeps the clutch closed through the shifts with the engine at its setting, and the plant holds
    the driveline at rest with the wheel: vehicle speed 1.00011 / 0.99872 -> 1.00074 / 0.99857 (its
    slope now beyond Table 1's 1.0005: it passed before), motor speed 0.91799 / 0.87305 -> 0.92834 /
    0.86714, motor torque 0.92980 / 0.90788 -> 0.92655 / 0.91739, voltage 0.96122 / 0.99569 ->
    0.95407 / 0.99463, current 0.94307 / 0.85441 -> 0.93228 / 0.88716, SOC 0.96544 / 0.99837 ->
    0.96007 / 0.99698, engine speed 0.94286 / 0.90824 -> 0.93502 / 0.89207, engine torque 0.98579 /
    0.88591 -> 0.97125 / 0.93871. Session 17: the gear dwell holds a change back, not a further one
    the same way (Sheet 3's 4-3 and 3-2 downshifts 1.4 s apart): vehicle speed -> 0.99831 / 0.99877,
    motor speed -> 0.95218 / 0.91815, motor torque -> 0.92494 / 0.91637, voltage -> 0.95908 / 0.99642,
    current -> 0.94850 / 0.89525, SOC -> 0.96376 / 0.99835, engine speed -> 0.95935 / 0.93128, engine
    torque -> 0.98696 / 0.95038; and Sheet 3's reading adds no active damping (its command holds its
    levels through every shift): -> 0.99695 / 0.99842, 0.97439 / 0.93527, 0.92697 / 0.96485, 0.93435 /
    0.99735, 0.90969 / 0.94910, 0.93820 / 0.99839, 0.98210 / 0.94631, 1.00190 / 0.94444 in that order.
    Earlier: the driver's 0.5 s response and 0.2 s preview (session
    6), engine torque r2 0.921 before the load following, revolution control and active damping
    that real cycles need; 0.8705 before the clutch torsion spring, which the replay's figures support."""
    t, ch = run_parallel_sils()
    items = {i.item: i for i in check_results("parallel", t, ch).items}
    # Two-sided around the figures of this version (they were floors, lowered as figures got worse:
    # engine torque r2 0.92 -> 0.87 -> 0.858 -> 0.855). The run is deterministic, bit-identical from
    # run to run; 5e-5 admits another machine's libm and nothing a change of the model does: a change
    # that moves a figure updates it here, with the old and new figure in its commit.
    measured = {"vehicle speed": (0.996951, 0.998417), "motor speed": (0.974393, 0.935269),
                "motor torque": (0.926973, 0.964847), "RESS voltage": (0.934345, 0.997347),
                "RESS current": (0.909691, 0.949100), "RESS SOC": (0.938196, 0.998386),
                "engine speed": (0.982099, 0.946306), "engine torque": (1.001901, 0.944443)}
    for item, (slope, r2) in measured.items():
        assert items[item].regression.slope == pytest.approx(slope, abs=5e-5), item
        assert items[item].regression.r2 == pytest.approx(r2, abs=5e-5), item


def test_simulate_cli_on_a_short_cycle(tmp_path):
    cycle = tmp_path / "ramp.csv"
    speeds = [0] * 3 + list(range(0, 40, 4)) + [40] * 10 + list(range(40, -1, -5)) + [0] * 3
    cycle.write_text("time_s,speed_kmh\n" + "\n".join(f"{k},{v}" for k, v in enumerate(speeds)) + "\n")
    out = tmp_path / "run.csv"
    r = hdhils("simulate", "parallel", "--cycle", cycle, "-o", out)
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert len(data) == (len(speeds) - 1) * 10 + 1  # 10 Hz
    assert np.abs(data["Speed_Out"] - data["v_ref_kmh"]).max() < 4.0
    assert data["Fuel_Consumption"][-1] > 0 and np.all(np.isfinite(data["RESS_SOC"]))
    assert_user_error(hdhils("simulate", "parallel", "--cycle", cycle, "--log-rate", "3", "-o", out),
                      "argument --log-rate: expected a rate whose interval is a whole number of 0.5 ms steps")


def test_uniform_interpolation_equals_numpy_interp():
    from hdhils.control.driver import interp_uniform
    rng = np.random.default_rng(8)
    v = rng.uniform(0, 90, 50)
    t = 3.0 + 0.5 * np.arange(50)
    for q in rng.uniform(0.0, 35.0, 200):
        assert interp_uniform(3.0, 0.5, v, q) == pytest.approx(np.interp(q, t, v), abs=1e-12)


def test_a_set_that_selects_the_actual_ecu_runs_only_on_request(tmp_path, reference_toml_text):
    """ECU = 1 (Ch.1 §7: the actual ECU) is refused by the offline runs unless --ecu reference
    asks for the reference ECU model; the run is then the reference set's."""
    text = reference_toml_text("parallel")
    assert text.count("\nECU = 0 ") == 1
    vehicle = tmp_path / "actual_ecu.toml"
    vehicle.write_text(text.replace("\nECU = 0 ", "\nECU = 1 "))
    cycle = tmp_path / "short.csv"
    cycle.write_text("time_s,speed_kmh\n" + "\n".join(f"{k},{min(k, 5) * 4}" for k in range(8)) + "\n")
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", "parallel", "--vehicle", vehicle, "--cycle", cycle, "-o", out),
                      "ECU = 1 selects the actual ECU", "hdhils hil", "--ecu reference")
    assert not out.exists()
    assert_user_error(hdhils("fuel-economy", vehicle, "--category", "T5"), "ECU = 1", "--ecu reference")
    r = hdhils("simulate", "parallel", "--vehicle", vehicle, "--ecu", "reference", "--cycle", cycle, "-o", out)
    assert r.returncode == 0, r.stderr
    reference_run = tmp_path / "reference.csv"
    assert hdhils("simulate", "parallel", "--cycle", cycle, "-o", reference_run).returncode == 0
    assert out.read_text() == reference_run.read_text()


def test_the_driver_models_tuning_from_the_command_line(tmp_path):
    """--driver-response-s / --driver-preview-s reach the driver model (the run equals simulate with
    those driver_options); bad values and a driver file with them exit 1."""
    cycle = tmp_path / "short.csv"
    cycle.write_text("time_s,speed_kmh\n" + "\n".join(f"{k},{min(k, 5) * 4}" for k in range(8)) + "\n")
    out = tmp_path / "run.csv"
    r = hdhils("simulate", "parallel", "--cycle", cycle, "--driver-response-s", "1.0", "--driver-preview-s", "0.3",
               "-o", out)
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    t = np.arange(8.0)
    run = simulate(PS, t, np.minimum(t, 5) * 4, driver_options={"response_s": 1.0, "preview_s": 0.3})
    default = simulate(PS, t, np.minimum(t, 5) * 4)
    assert data["Speed_Out"] == pytest.approx(run.channels["Speed_Out"], abs=1e-4)  # the CSV's 4 decimals
    assert np.abs(run.channels["driver_force_N"] - default.channels["driver_force_N"]).max() > 100.0
    for args, words in ((["--driver-response-s", "0"], ["--driver-response-s", "> 0", "found '0'"]),
                        (["--driver-preview-s", "-1"], ["--driver-preview-s", ">= 0 and <= 5"])):
        assert_user_error(hdhils("simulate", "parallel", "--cycle", cycle, *args, "-o", tmp_path / "bad.csv"), *words)
    commands = tmp_path / "c.csv"
    commands.write_text("time_s,accelerator_pct,brake_pct\n0,10,0\n1,10,0\n")
    assert_user_error(hdhils("simulate", "parallel", "--driver-file", commands, "--driver-preview-s", "0.3", "-o",
                             tmp_path / "bad.csv"), "the driver file replaces the driver model")
    assert not (tmp_path / "bad.csv").exists()
