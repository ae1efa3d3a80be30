"""The series model: generator, engine-generator body, reference ECU rules, replay and SILS
against Attached Sheet 4, simulate and check from the command line."""
import json

import numpy as np
import pytest
from numba import njit

from hdhils.control.ecu_series import (CRANKING, GENERATING, OFF, S_GEN_NM, S_MODE, STOPPING, series_ecu_params,
                                       series_ecu_state, series_ecu_step)
from hdhils.params import reference
from hdhils.plant import series as S
from hdhils.plant.driveline import through_gear
from hdhils.plant.generator import generator_power_w, generator_torque_nm
from hdhils.plant.motor import rev_limited_nm
from hdhils.procedures.operation_check import check_results
from hdhils.procedures.reference_results import reference_results
from hdhils.procedures.replay import run_series_replay
from hdhils.procedures.sils import run_series_sils
from hdhils.sim.series_sils import simulate
from test_cli import assert_user_error, hdhils

PS = reference("series")
SP = S.compile_series(PS)


def test_generator_map_extrapolates_the_torque_axis_as_sheet_4_needs():
    # 3345 r/min, 120 Nm generating, 310 V (Sheet 4, 20-35 s). By hand from gen_elepower_reduction:
    # 2600 r/min: -60 kW at 100 Nm, -50 at 90 -> -80 at 120; 3900 r/min: -70, -60 -> -90;
    # weight (3345 - 2600) / 1300 = 0.57308 -> -85.731 kW. gen_tq_reduction is -T there.
    torque, power_w = (f(SP.gen, 3345.0, -120.0, 310.0) for f in (generator_torque_nm, generator_power_w))
    assert torque == pytest.approx(-120.0, abs=1e-9)
    assert power_w == pytest.approx(-1000.0 * (80.0 + 10.0 * 745.0 / 1300.0), rel=1e-12)
    # the battery of Sheet 4 at 30.0 s: motor 49.80 kW (maps at 8499.93 r/min, 26.20 Nm), 3 A of
    # accessories at 308.84 V, generator -85.73 kW -> -113.7 A; the sheet prints -113.49 A
    assert (49.80e3 + 3.0 * 308.84 + power_w) / 308.84 == pytest.approx(-113.49, abs=0.5)


def test_generator_maps_are_read_at_zero_torque_only_where_they_are_not_zero():
    """Sheet 2's generator maps are 0 at a 0 Nm command, so a step without torque skips them; a set
    whose map has a no-load power there reads it."""
    from hdhils.params.io import merge
    from hdhils.params.paramset import RawValue
    from hdhils.plant.generator import compile_generator

    assert SP.gen.zero_without_torque and generator_power_w(SP.gen, 3000.0, 0.0, 310.0) == 0.0
    losses = np.array(PS["gen_elepower_drive"], dtype=float)
    losses[:, 0, :] = 0.5  # 0.5 kW drawn at no torque
    ps, _ = merge(PS, {"gen_elepower_drive": RawValue(losses, "test")}, "test")
    g = compile_generator(ps)
    assert not g.zero_without_torque and generator_power_w(g, 3000.0, 0.0, 310.0) == pytest.approx(500.0)


def test_engine_generator_balance_at_sheet_4_generation_point():
    # 282.47 Nm at 1500 r/min (EgDrive Tq) holds the engine against 120 Nm at the generator through
    # 2.23 with 0.95 and the drag cf5: 120 x 2.23 / 0.95 + 0.005 x 157.08 = 282.47
    omega = 1500.0 / 60.0 * 2.0 * np.pi
    load = -through_gear(-120.0, SP.gen.ratio, SP.gen.eff) + SP.drive.cf5 * omega
    assert load == pytest.approx(282.47, abs=0.01)


def test_motor_speed_is_wheel_speed_times_reduction_and_final_gear():
    x = S.series_initial_state(SP, 60.0, speed_kmh=41.01)
    row = np.zeros(S.N_OUTPUT)
    S.initial_outputs(row, SP, x)
    motor = row[S.OUTPUTS.index("Motor_Speed")]
    assert motor == pytest.approx(8754.04, rel=2e-4)  # Sheet 4 at 35.0 s: 8754.04 r/min at 41.01 km/h


@njit
def _ecu_run(q, c, soc, ne, n, dt):
    modes = np.empty(n)
    for k in range(n):
        series_ecu_step(q, c, 1000.0, 30.0, 30.0, ne[k], ne[k] * 2.23, 0.0, 400.0, 400.0, 0.47, 37.82,
                        0.9025, 1.0, soc[k], dt)
        modes[k] = c[S_MODE]
    return modes


def test_series_ecu_starts_generates_and_stops_on_the_soc_thresholds():
    q = series_ecu_params(PS)
    c = series_ecu_state()
    dt = 0.0005
    n = 4000
    soc = np.full(n, 55.0)
    soc[1000:] = 51.9  # below 52 %: start
    soc[3000:] = 60.0  # at 60 %: stop
    ne = np.zeros(n)
    ne[2000:] = 600.0  # the engine has passed the firing speed
    modes = _ecu_run(q, c, soc, ne, n, dt)
    assert modes[999] == OFF and modes[1000] == CRANKING and modes[2000] == GENERATING
    assert modes[2999] == GENERATING and modes[3000] == STOPPING
    # from GENERATING at 2000 the torque ramps 120 Nm/s: 1000 steps = 0.5 s -> -60 Nm at the stop,
    # back to zero in another 0.5 s; the run ends there, at OFF
    assert modes[-1] == OFF and c[S_GEN_NM] == 0.0


def test_a_starter_rev_limit_below_the_firing_speed_ends_the_start_there():
    """Sheet 2's starter_rev_limit (1500 r/min) is above the 500 r/min the engine fires at; a set
    whose limit is lower ends the generator's cranking at that limit."""
    from hdhils.params.io import merge
    from hdhils.params.paramset import RawValue

    assert series_ecu_params(PS).fire_rpm == 500.0
    ps, _ = merge(PS, {"starter_rev_limit": RawValue(400.0, "test")}, "test")
    q = series_ecu_params(ps)
    assert q.fire_rpm == 400.0
    c = series_ecu_state()
    n = 300
    ne = np.concatenate([np.full(100, 0.0), np.full(100, 450.0), np.full(100, 450.0)])
    modes = _ecu_run(q, c, np.full(n, 51.0), ne, n, 0.0005)
    assert modes[99] == CRANKING and modes[100] == GENERATING  # at 450 r/min: above 400, below 500


def test_the_drivable_torque_tapers_to_none_at_upper_rev():
    # Sheet 2's upper_rev 13000 r/min, the default band 260 r/min: full below 12740, by hand
    # 100 Nm x (13000 - 12870) / 260 = 50 Nm at 12870, none at and above 13000; band 0: the hard cut.
    q = series_ecu_params(PS)
    assert (q.upper_rev_rpm, q.upper_rev_taper_rpm) == (13000.0, 260.0)
    limited = [rev_limited_nm(100.0, rpm, 13000.0, 260.0) for rpm in (12740.0, 12870.0, 13000.0, 14000.0)]
    assert limited == [100.0, pytest.approx(50.0, abs=1e-12), 0.0, 0.0]
    assert [rev_limited_nm(100.0, rpm, 13000.0, 0.0) for rpm in (12999.0, 13000.0)] == [100.0, 0.0]


def test_beyond_the_rotation_limit_the_bus_holds_a_top_speed():
    # 80 km/h asked from 40 s on, the motor's limit is reached at ~61 km/h: the drive torque meets
    # the road load at a steady top speed (the 10 Hz log's torque constant over the last 30 s),
    # where the hard cut switches between full and none from step to step (10 Hz jumps of ~14 Nm).
    t = np.arange(0.0, 91.0)
    run = simulate(PS, t, np.minimum(2.0 * t, 80.0), soc_pct=51.0)
    late = run.time_s >= 60.0
    assert 60.0 < run.channels["Vehicle_Speed"].max() < 61.0
    assert np.ptp(run.channels["Motor_Tq"][late]) < 0.01 and np.all(run.channels["full_demand"][late] == 1.0)


def test_replay_of_sheet_4_engine_generator_follows_the_recorded_speed():
    time_s, channels = run_series_replay()
    check = {i.item: i for i in check_results("series", time_s, channels).items}
    # recorded torques in, the engine-generator body's speed out: the dynamics of j5 and the
    # generator's reaction (docs/series_model_notes.md); the integration drifts 2.5 % open loop.
    # The vehicle: Sheet 2's inertias accelerate ~1.39x faster than Sheet 4 (notes: 4144 vs ~6400 kg).
    # Two-sided at this version's figures (they were bounds: r2 >= 0.999, |slope - 1| <= 0.03,
    # 1.30 <= slope <= 1.42): the replay is bit-identical from run to run; 5e-5 admits another
    # machine's libm, and a change of the model that moves one updates it here with the old figure.
    # The storage (session 15, issue 26 cause 7: the motor off where the sheet commands it no torque, at rest:
    # current slope 1.29332 -> 1.29320, r2 0.88513 -> 0.88457; voltage 1.25391 -> 1.25349, r2 0.25078 ->
    # 0.25077; SOC 1.30173 -> 1.30115, r2 0.26137 -> 0.26134): at rest the accessories' 3.00 A, as the sheet.
    # Session 16 (issue 26): the engine under its revolution control over 19.3-34.9 s (cause 5), its start
    # and firing at the reference ECU's events within their intervals (cause 4), the driveline at rest with
    # the wheel (cause 3): engine speed 1.02457 / 0.99958 -> 1.00072 / 0.99998 (generator speed alike),
    # vehicle speed 1.39087 / 0.97667 -> 1.39083 / 0.97670, current 1.29320 / 0.88457 -> 1.28803 / 0.88243,
    # voltage 1.25349 / 0.25077 -> 1.24331 / 0.24229, SOC 1.30115 / 0.26134 -> 1.29188 / 0.25305.
    for item, slope, r2 in (("engine speed", 1.000721, 0.999977), ("generator speed", 1.000719, 0.999977),
                            ("vehicle speed", 1.390832, 0.9767), ("RESS current", 1.288034, 0.882432),
                            ("RESS voltage", 1.243311, 0.242291), ("RESS SOC", 1.291875, 0.253048)):
        assert check[item].regression.slope == pytest.approx(slope, abs=5e-5), item
        assert check[item].regression.r2 == pytest.approx(r2, abs=5e-5), item
    for item in ("engine speed", "generator speed"):  # issue 26's aim for them
        assert check[item].regression.r2 >= 0.9995 and abs(check[item].regression.slope - 1.0) <= 0.001, item
    at_rest = (time_s > 0.5) & (time_s < 2.95)
    assert channels["RESS Current"][at_rest] == pytest.approx(3.0, abs=0.005)  # the map's 1 kW made it 6.23 A


def test_sils_follows_sheet_4_speed_and_keeps_the_coulomb_count():
    time_s, channels = run_series_sils()
    check = {i.item: i for i in check_results("series", time_s, channels).items}
    speed = check["vehicle speed"].regression
    # Table 1's vehicle-speed item passes: slope 0.99977, intercept 0.0052 of 0.0212, r2 0.99909;
    # motor speed r2 0.99907 (0.99939, 0.0170, 0.99799, 0.99796 with the driver's 1.0 s response and
    # 0.3 s preview before session 6)
    assert check["vehicle speed"].passed
    # two-sided at this version's figures (were floors r2 >= 0.9990), tolerance as in the replay's test
    assert (speed.slope, speed.r2) == pytest.approx((0.999769, 0.999094), abs=5e-5)
    assert check["motor speed"].regression.r2 == pytest.approx(0.999065, abs=5e-5)
    ref = reference_results("series")
    run = simulate(PS, ref.time_s, ref["Vehicle Speed"], soc_pct=60.0)
    soc = run.channels["RESS_SOC"]
    # SOC is the coulomb count of the current (Ch.1 §6-3): 6 Ah, the run's Ah out of the battery
    assert soc[-1] == pytest.approx(60.0 - run.delta_ah / 6.0 * 100.0, abs=1e-9)
    assert run.delta_ah > 0.0  # the motor drew more than the 15 s of generation gave back
    # Sheet 4's sequence: motor launch, engine start below 52 % SOC, generation at 120 Nm and
    # 1500 r/min, stop at 60 %, the engine run down, regeneration, standstill (times in the notes)
    c, t = run.channels, run.time_s
    start = np.flatnonzero(c["Engine_Start_active"] > 0.5)[0]
    assert soc[start] < 52.0 <= soc[start - 1]  # the log's 0.1 s either side of the switch
    generating = np.flatnonzero(c["Gen_Tq"] < -119.9)
    assert generating.size > 100 and np.all(np.abs(c["Eng_Ne"][generating[-50:]] - 1500.0) < 1.0)
    stop = generating[-1] + 1  # the torque ramps back from here
    assert soc[stop] >= 60.0 > soc[stop - 2] and np.all(c["Eng_Ne"][t > t[stop] + 6.0] == 0.0)
    assert c["Motor_Tq"][(t > 44.0) & (t < 52.0)].max() < 0.0  # regenerating
    assert c["Vehicle_Speed"][-1] == 0.0 and c["Gen_Tq"][-1] == 0.0  # no denormal left in the lag


def test_cli_simulate_and_check_series(tmp_path):
    cycle = tmp_path / "c.csv"
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{t},{min(t, 20) * 1.5}\n" for t in range(41)))
    out = tmp_path / "r.csv"
    r = hdhils("simulate", "series", "--cycle", cycle, "-o", out)
    assert r.returncode == 0, r.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert {"Vehicle_Speed", "Motor_Speed", "Eng_Ne", "Gen_Tq", "RESS_SOC"} <= set(header)
    import pyarrow.parquet as pq

    pq_out = tmp_path / "r.parquet"
    assert hdhils("simulate", "series", "--cycle", cycle, "-o", pq_out).returncode == 0
    table = pq.read_table(pq_out)
    csv_rows = np.genfromtxt(out, delimiter=",", names=True)
    made = json.loads(table.schema.metadata[b"hdhils_provenance"])
    assert table.num_rows == csv_rows.size and made["model"]["name"] == "series"
    assert np.allclose(table.column("Vehicle_Speed").to_numpy(), csv_rows["Vehicle_Speed"], rtol=1e-5, atol=1e-9)
    assert (pq_out.stat().st_mode & 0o777) != 0o600  # the umask's permissions, not the temporary's
    assert_user_error(hdhils("simulate", "series", "--cycle", cycle, "-o", tmp_path / "r.xlsx"),
                      "expected a .csv, .parquet or .mf4 output file")
    r = hdhils("check", "series", "--mode", "replay", "--json", tmp_path / "c.json")
    assert r.returncode == 3 and "generator torque" in r.stdout
    doc = json.loads((tmp_path / "c.json").read_text())
    assert doc["model"] == "series" and len(doc["items"]) == 10 and doc["pass"] is False


def test_cli_simulate_series_with_a_parallel_set_is_an_error(tmp_path):
    r = hdhils("simulate", "series", "--vehicle", "parallel", "--cycle", "je05", "-o", tmp_path / "r.csv")
    assert_user_error(r, "parallel parameter set, not series")
    assert not (tmp_path / "r.csv").exists()


def test_engine_outputs_of_a_run_by_hand():
    from hdhils.plant.engine import ENGINE_OUTPUTS

    ref = reference_results("series")
    run = simulate(PS, ref.time_s, ref["Vehicle Speed"], soc_pct=60.0)
    c = run.channels
    assert set(ENGINE_OUTPUTS) <= set(c)
    rpm = c["Eng_Ne"]
    # eg_loss and eg_max_trq of Attached Sheet 2 at the logged engine speed (linear on eg_rev)
    at = np.flatnonzero(c["Gen_Tq"] < -119.9)[-10]  # generating at 1500 r/min, 1 s before the stop
    assert c["EgLossTq"][at] == pytest.approx(np.interp(rpm[at], PS["eg_rev"], PS["eg_loss"]), rel=1e-3)
    assert c["EgMaxTq"][at] == pytest.approx(np.interp(rpm[at], PS["eg_rev"], PS["eg_max_trq"]), rel=1e-3)
    # without the accessory loss (-1 Nm in Sheet 2): one newton-metre more than EgDriveTq (from 0.5 s,
    # when the engine's 0.01 s lag has taken up the accessory loss of the first step)
    assert np.allclose(c["EgDriveTq_woLoss"][5:] - c["EgDriveTq"][5:], 1.0, atol=1e-6)
    assert np.all((c["Eg_Tq_map_sirei"] >= 0.0) & (c["Eg_Tq_map_sirei"] <= 100.0))
    assert c["Eg_Tq_map_sirei"][at] > 0.0 and c["Eg_Tq_map_sirei"][-1] == 0.0  # generating; fuel cut at the end


def test_the_series_replays_start_and_firing_fall_within_their_intervals():
    """replay.series_event_fractions (issue 26 cause 4): the generator starts cranking where the SOC
    falls through 52 % (52.06 -> 51.99 % at 17.3-17.4 s: at 0.06 / 0.07), the engine fires where its
    speed rises through 500 r/min (480.7 -> 519.0 r/min at 18.1-18.2 s: at 19.3 / 38.3)."""
    from hdhils.procedures.replay import series_event_fractions

    ref = reference_results("series")
    f = series_event_fractions(ref)
    at = lambda s: int(np.argmin(np.abs(ref.time_s - s)))  # noqa: E731
    assert f[at(17.3)] == pytest.approx((52.06 - 52.0) / (52.06 - 51.99), abs=1e-9)
    assert f[at(18.1)] == pytest.approx((500.0 - 480.7) / (519.0 - 480.7), abs=1e-3)  # the printed speeds
    assert np.sum(f < 1.0) == 2


def test_the_governed_engine_takes_over_bumpless():
    """replay.governed_engine_state: at 1345 r/min under the revolution control to 1500 r/min the
    engine's first step gives the torque it takes over at (its delay block full of it, the PID's
    integral where P e + I integral is the throttle of that torque on Sheet 2's map)."""
    from hdhils.plant import engine as E
    from hdhils.procedures.replay import governed_engine_state

    e = E.compile_engine(PS)
    es = governed_engine_state(e, 1345.1, 281.42, 1500.0)
    t = E.engine_step(e, es, 1345.1, E.speed_interval(e, 1345.1), 0.0, True, False, True, 1500.0, 0.0005)
    assert t == pytest.approx(281.42, abs=0.02)  # one step's integral: 0.1 x 155 r/min x 0.5 ms of throttle
