"""The parallel plant kernel: hand-worked dynamics, invariants over the replay of Attached
Sheet 3, the NaN stop, and the replay figures of the operation check as a regression guard."""
import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.maps import Table
from hdhils.params import reference
from hdhils.plant import parallel as P
from hdhils.procedures.operation_check import check_results
from hdhils.procedures.replay import run_parallel_replay

PS = reference("parallel")


def _run(p, x, u, seconds, log_every=200):
    n = int(round(seconds / p.drive.dt))
    log = np.zeros((n // log_every + 1, P.N_OUTPUT))
    pos, status, _ = P.advance(p, x, u, u, n, log_every, log, 0)
    assert status == 0
    return log[:pos]


def _inputs(engine_nm=0.0, motor_nm=0.0, shift=2.0, clutch_pct=0.0, brake_n=0.0, slope_pct=0.0):
    u = np.zeros(P.N_INPUT)
    u[[P.IN_ENGINE_TQ, P.IN_MOTOR_TQ, P.IN_SHIFT, P.IN_CLUTCH_PCT, P.IN_BRAKE_N, P.IN_SLOPE_PCT]] = \
        engine_nm, motor_nm, shift, clutch_pct, brake_n, slope_pct
    return u


def test_constant_motor_torque_without_resistance_by_hand():
    plant = P.compile_parallel(PS)
    p = plant._replace(drive=plant.drive._replace(la=0.0, lb=0.0, lc=0.0, static_friction_nm=0.0))
    x = P.initial_state(p, 60.0, 2.0)
    log = _run(p, x, _inputs(motor_nm=50.0), 1.0)
    # 2nd gear: ratio n2 * nf = 4.0 * 4.9 = 19.6, efficiency 0.95 * 0.95; motor torque at the input
    # 50 * 2.88 * 0.9 = 129.6 Nm. Inertia of the differential side, the input side reflected through the
    # gear: j2 + gear_j(2) nf^2 + 19.6^2 * eff * (j4 + jt + (reduce_j + motor_j) * 2.88^2); the drive shaft
    # passes torque to the wheel (j1) without storing momentum, so the angular momentum at the wheel side
    # grows at exactly 19.6 * eff * 129.6 Nm: J_d * w_d + j1 * w_w = 19.6 * eff * 129.6 * t
    eff = 0.95 * 0.95
    j_d = 0.4 + 0.27 * 4.9 ** 2 + 19.6 ** 2 * eff * (0.15 + 0.02 + (0.04 + 0.00007) * 2.88 ** 2)
    rpm = 60.0 / (2.0 * np.pi)
    w_w = log[-1, P.OUTPUTS.index("Speed_Out")] / 3.6 / 0.4
    w_d = log[-1, P.OUTPUTS.index("No_rpm")] / 4.9 / rpm
    assert j_d * w_d + 984.0 * w_w == pytest.approx(19.6 * eff * 129.6 * 1.0, rel=1e-9)
    ni = log[-1, P.OUTPUTS.index("Ni_rpm")]
    assert log[-1, P.OUTPUTS.index("Motor_Rev")] == pytest.approx(2.88 * ni, rel=1e-12)
    assert ni == pytest.approx(19.6 * w_d * rpm, rel=1e-12)


def test_load_torque_on_the_engine_by_hand():
    """Eg_Fuka_Nm, the torque the clutch takes from the engine: engine torque less j5 x its
    acceleration while the clutch is locked, the clutch's capacity while it slips, 0 when open."""
    plant = P.compile_parallel(PS)
    x = P.initial_state(plant, 60.0, 2.0, speed_kmh=20.0)  # rolling in 2nd, clutch closed
    log = _run(plant, x, _inputs(engine_nm=150.0, clutch_pct=100.0), 0.5, log_every=1)
    rpm = 60.0 / (2.0 * np.pi)
    w = log[:, P.OUTPUTS.index("Ne_rpm_Out")] / rpm
    alpha = (w[-1] - w[-2]) / plant.drive.dt  # the last step's engine acceleration
    assert log[-1, P.OUTPUTS.index("Eg_Fuka_Nm")] == pytest.approx(150.0 - PS["j5"] * alpha, rel=1e-9)
    assert 0.0 < log[-1, P.OUTPUTS.index("Eg_Fuka_Nm")] < 150.0
    # at 10 % stroke the capacity 0.1 x cl_TQ_MAX is less than 150 Nm: the clutch slips at its capacity
    x = P.initial_state(plant, 60.0, 2.0, speed_kmh=20.0)
    x[P.W_ENGINE] *= 1.2  # faster than the input shaft, the clutch slipping
    x[P.CLUTCH_LOCKED] = 0.0
    log = _run(plant, x, _inputs(engine_nm=150.0, clutch_pct=10.0), 0.01, log_every=1)
    assert log[0, P.OUTPUTS.index("Eg_Fuka_Nm")] == pytest.approx(0.1 * PS["cl_TQ_MAX"], rel=1e-12)
    log = _run(plant, P.initial_state(plant, 60.0, 2.0), _inputs(engine_nm=50.0), 0.01, log_every=1)
    assert np.all(log[:, P.OUTPUTS.index("Eg_Fuka_Nm")] == 0.0)


def test_derived_outputs_by_hand():
    ch = {"Ne_rpm_Out": np.array([800.0]), "Ni_rpm": np.array([1100.0]), "Motor_Tq": np.array([50.0, -50.0])}
    d = P.derived_outputs(PS, ch)
    assert d["Nc_rpm"][0] == pytest.approx(1100.0 / (40.0 / 22.0))  # counter gear nc = 40/22: 605 r/min
    assert d["Nt_rpm"][0] == 1100.0 and d["Ne_out"][0] == 800.0
    # speed-up gear 1.6 x 1.8 = 2.88, reduce_efficiency 0.9 (divided when the motor regenerates)
    assert d["Motor_Tq_fb"] == pytest.approx([50.0 * 2.88 * 0.9, -50.0 * 2.88 / 0.9])


def test_vehicle_at_rest_is_held_by_static_friction():
    p = P.compile_parallel(PS)
    x = P.initial_state(p, 60.0, 2.0)
    # 1.0 Nm of motor torque gives 1 * 2.88 * 0.9 * 19.6 * 0.9025 = 45.8 Nm at the wheel, below the
    # static friction SEISHI_masatu_tq = 155.3 Nm
    log = _run(p, x, _inputs(motor_nm=1.0), 0.5)
    assert np.all(log[:, P.OUTPUTS.index("Speed_Out")] == 0.0)


def test_soc_is_the_coulomb_count_of_the_battery_current():
    p = P.compile_parallel(PS)
    x = P.initial_state(p, 60.0, 2.0)
    log = _run(p, x, _inputs(motor_nm=80.0), 3.0, log_every=1)
    charge_ah = np.sum(log[:, P.OUTPUTS.index("RESS_Current")]) * p.drive.dt / 3600.0  # Ch.1 §6-3, rectangle rule
    assert x[P.AH_OUT] == pytest.approx(charge_ah, rel=1e-12)
    assert x[P.SOC] == pytest.approx(60.0 - charge_ah / 6.0 * 100.0, abs=1e-10)
    assert charge_ah > 0.05  # the motor drew current


def test_replay_invariants():
    t, ch = run_parallel_replay()
    # terminal voltage = Vo(SOC) - R*I at every row (the SOC moves by < 1e-4 % within a step)
    vo = np.where(ch["RESS Current"] >= 0, Table.from_parameters(PS, "disch_open_voltage")(ch["RESS SOC"]),
                  Table.from_parameters(PS, "ch_open_voltage")(ch["RESS SOC"]))
    assert np.abs(vo - 0.001 * ch["RESS Current"] - ch["RESS Voltage"]).max() < 1e-3
    # with the clutch engaged and a gear in, the engine turns with the input shaft: motor = 2.88 x engine
    moving = (ch["Ne_rpm Out"] > 800) & (np.abs(ch["Motor Rev"] - 2.88 * ch["Ne_rpm Out"]) < 1.0)
    assert moving.sum() > 200


def test_replay_figures_do_not_regress():
    """Achieved by the plant of this version (docs/parallel_model_notes.md): the recorded torques
    pass trivially; the other items fail Table 1 by the margins below, which a change may only shrink
    (the clutch torsion spring, session 4, shrank five and grew the vehicle speed's from 0.0269 to
    0.0282, and raised every r2)."""
    t, ch = run_parallel_replay()
    items = {i.item: i for i in check_results("parallel", t, ch).items}
    assert items["motor torque"].passed and items["engine torque"].passed
    worst_slope = {"vehicle speed": 0.029, "motor speed": 0.0035, "RESS voltage": 0.024, "RESS current": 0.016,
                   "RESS SOC": 0.026, "engine speed": 0.060}
    for item, bound in worst_slope.items():
        assert abs(items[item].regression.slope - 1.0) <= bound, item
    assert items["vehicle speed"].regression.r2 >= 0.9975 and items["RESS SOC"].regression.r2 >= 0.9993
    assert items["motor speed"].regression.r2 >= 0.901 and items["engine speed"].regression.r2 >= 0.879


def test_nan_stops_the_run_with_time_and_component():
    p = P.compile_parallel(PS)
    x = P.initial_state(p, 60.0, 2.0)
    u = _inputs(motor_nm=np.nan)  # a NaN motor torque: the transmission input speed becomes NaN
    log = np.zeros((2, P.N_OUTPUT))
    pos, status, done = P.advance(p, x, u, u, 10, 5, log, 0)
    assert status == 1 + P.W_INPUT and done == 1 and pos == 0
    with pytest.raises(HdhilsError, match=r"simulation stopped at t = 12.0005 s: the transmission input speed state became NaN or Inf"):
        P.check_status(status, 12.0 + done * p.drive.dt)


def test_clutch_torsion_spring_oscillates_at_its_frequency_by_hand():
    """Neutral gear, clutch locked, no torques, the spring k4 = 2000 Nm/rad twisted by 0.01 rad
    without damping: engine (j5 = 1.1) and input side swing against each other at
    w = sqrt(k4 (1/j5 + 1/j_input)); the spring's torque is the clutch torque, within its capacity."""
    plant = P.compile_parallel(PS)
    p = plant._replace(drive=plant.drive._replace(c_clutch_spring=0.0))
    x = P.initial_state(p, 60.0, 0.0)  # shift_p 0: neutral
    x[P.CLUTCH_LOCKED] = 1.0
    x[P.TWIST_CLUTCH] = 0.01
    x[P.W_ENGINE] = x[P.W_INPUT] = 100.0  # turning, so that the engine's speed stays above zero
    log = _run(p, x, _inputs(shift=0.0, clutch_pct=100.0), 1.0, log_every=1)
    torque = log[:, P.OUTPUTS.index("Eg_Fuka_Nm")]
    j_b = p.drive.j_input
    period = 2.0 * np.pi / np.sqrt(2000.0 * (1.0 / 1.1 + 1.0 / j_b))
    crossings = np.flatnonzero(np.diff(np.sign(torque)) != 0)
    measured = 2.0 * np.mean(np.diff(crossings)) * p.drive.dt
    assert measured == pytest.approx(period, rel=0.01)  # zero crossings at the 0.5 ms step: <1 % of ~80 ms
    assert np.abs(torque).max() == pytest.approx(2000.0 * 0.01, rel=0.01)  # the amplitude is kept (no damping)
    assert x[P.CLUTCH_LOCKED] == 1.0
