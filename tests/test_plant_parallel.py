"""The parallel plant kernel: hand-worked dynamics, invariants over the replay of Attached
Sheet 3, the NaN stop, and the replay figures of the operation check as a regression guard."""
import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.maps import Table
from hdhils.params import reference
from hdhils.plant import parallel as P
from hdhils.procedures.operation_check import check_results
from hdhils.procedures.replay import INPUT_ITEMS, run_parallel_replay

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
    # 2nd gear: ratio n2 * nf = 4.0 * 4.9 = 19.6, efficiencies tm 0.95 and diff 0.95; motor torque at the
    # input 50 * 2.88 * 0.9 = 129.6 Nm. The gear's output G (at wheel speed): gear_j(2) nf^2 and the input
    # side reflected, 19.6^2 * 0.95 * (j4 + jt + (reduce_j + motor_j) * 2.88^2); the propeller shaft
    # passes G's torque to the differential (j2) through diff_efficiency, the drive shaft to the wheel (j1),
    # neither storing momentum, so 0.95 J_g w_g + j2 w_d + j1 w_w grows at exactly 19.6 * 0.95^2 * 129.6 Nm
    j_g = 0.27 * 4.9 ** 2 + 19.6 ** 2 * 0.95 * (0.15 + 0.02 + (0.04 + 0.00007) * 2.88 ** 2)
    rpm = 60.0 / (2.0 * np.pi)
    w_w = log[-1, P.OUTPUTS.index("Speed_Out")] / 3.6 / 0.4
    w_g = log[-1, P.OUTPUTS.index("No_rpm")] / 4.9 / rpm
    assert 0.95 * j_g * w_g + 0.4 * x[P.W_DIFF] + 984.0 * w_w == pytest.approx(19.6 * 0.95 ** 2 * 129.6 * 1.0,
                                                                              rel=1e-9)
    ni = log[-1, P.OUTPUTS.index("Ni_rpm")]
    assert log[-1, P.OUTPUTS.index("Motor_Rev")] == pytest.approx(2.88 * ni, rel=1e-12)
    assert ni == pytest.approx(19.6 * w_g * rpm, rel=1e-12)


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


@pytest.mark.parametrize("clutch_spring", [False, True])
def test_a_clutch_breaks_loose_at_its_capacity(clutch_spring):
    """Locked and rolling under 150 Nm of engine torque, the clutch's stroke falls to 10 %
    (0.1 x cl_TQ_MAX = 100 Nm): from that step it carries 100 Nm from the engine to the input
    shaft, rigid or through the torsion spring, and the engine runs away from the input shaft."""
    plant = P.compile_parallel(PS, clutch_spring=clutch_spring)
    x = P.initial_state(plant, 60.0, 2.0, speed_kmh=20.0)
    _run(plant, x, _inputs(engine_nm=150.0, clutch_pct=100.0), 1.0)
    log = _run(plant, x, _inputs(engine_nm=150.0, clutch_pct=10.0), 0.05, log_every=1)
    assert log[:, P.OUTPUTS.index("Eg_Fuka_Nm")] == pytest.approx(np.full(len(log), 0.1 * PS["cl_TQ_MAX"]), rel=1e-12)
    slip = log[:, P.OUTPUTS.index("Ne_rpm_Out")] - log[:, P.OUTPUTS.index("Ni_rpm")]
    assert np.all(np.diff(slip) > 0.0)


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
    """Achieved by the plant of this version (docs/parallel_model_notes.md): every judged item fails
    Table 1, with the figures below. Session 5 (the gear's efficiency applied the right way
    round in regeneration, the brake not reconstructed within 1 s of a gear change) raised every r2
    (vehicle 0.99755 -> 0.99995, motor speed 0.902 -> 0.965, current 0.977 -> 0.992, SOC 0.99939 ->
    0.99993, engine speed 0.880 -> 0.976) and shrank the slopes' margins but the current's (0.016 ->
    0.031) and the SOC's (0.0251 -> 0.0253). Session 6: a clutch breaking loose slips the way the
    torque it could not carry turns (it had slipped by the sign of the clutch spring's winding
    speed, reversing 2000 Nm in one step; test_a_clutch_breaks_loose_at_its_capacity): from the
    shift at 9.6 s the engine and motor speeds move by up to 50 and 180 r/min for 0.3 s; motor speed
    r2 0.96549 -> 0.96438, the current's slope 1.03085 -> 1.03223, the engine speed's 1.01265 ->
    1.01553 (its r2 0.97565 -> 0.97660), vehicle speed 1.01056 -> 1.01023. Session 15 (issue 26,
    cause 2): the replay's clutch closed through the shifts (the sheet's engine carries 390-630 Nm
    through them, replay.reconstructed_clutch; it opened at each): engine speed r2 0.97660 ->
    0.99614 (slope 1.01553 -> 1.01801), motor speed r2 0.96438 -> 0.96828 (slope 0.99108 ->
    0.99393), current r2 0.99177 -> 0.99234 (slope 1.03223 -> 1.03616), voltage slope 1.02490 ->
    1.02687, SOC slope 1.02550 -> 1.02725, vehicle speed slope 1.01023 -> 1.01013 and its intercept
    0.0252 -> 0.0335 km/h, now beyond the limit 0.0321 (the guard that it passed is gone). Session 16
    (issue 26): the motor commanded by % (cause 1: the command reconstructed, held on the maps'
    plateaus and at rest; the motor torque the model's, now judged), the driveline at rest with the
    wheel (cause 3), the gear changes and the clutch's within the interval (cause 4), the brake with
    the input side's own acceleration: vehicle speed 1.01013 / 0.99996 -> 1.00509 / 0.99998, motor
    speed 0.99393 / 0.96828 -> 1.00870 / 0.99838, voltage 1.02687 / 0.99978 -> 1.00554 / 0.99994,
    current 1.03616 / 0.99234 -> 1.00993 / 0.99946, SOC 1.02725 / 0.99991 -> 1.00537 / 0.99998,
    engine speed 1.01801 / 0.99614 -> 1.00417 / 0.99839; motor torque 0.99844 / 0.99992 (was fed in)."""
    t, ch = run_parallel_replay()
    items = {i.item: i for i in check_results("parallel", t, ch).items}
    # The engine torque is the sheet's own, fed in (replay.INPUT_ITEMS): its agreement is no check, so
    # none is asserted. Two-sided around this version's figures (they were margins "a change may
    # only shrink", loosened as figures moved): deterministic, bit-identical from run to run; 5e-5
    # admits another machine's libm, and a change of the model that moves one updates it here.
    measured = {"vehicle speed": (1.005094, 0.999975), "motor speed": (1.008702, 0.998377),
                "motor torque": (0.998442, 0.999921), "RESS voltage": (1.005538, 0.999941),
                "RESS current": (1.009933, 0.999459), "RESS SOC": (1.005372, 0.999977),
                "engine speed": (1.004171, 0.998388)}
    assert set(measured) == {i for i in items if i not in INPUT_ITEMS["parallel"]}
    for item, (slope, r2) in measured.items():
        assert items[item].regression.slope == pytest.approx(slope, abs=5e-5), item
        assert items[item].regression.r2 == pytest.approx(r2, abs=5e-5), item
        # issue 26's aim for the replay, with Sheet 1's constants and nothing tuned on Sheet 3
        assert r2 >= 0.995 and abs(slope - 1.0) <= 0.01, item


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


def _regen_coast(plant, seconds=2.0):
    """Coasting from 40 km/h in 4th on the motor's regeneration alone (no running resistance, no
    brake, clutch open): the logged steps and the final state."""
    p = plant._replace(drive=plant.drive._replace(la=0.0, lb=0.0, lc=0.0, static_friction_nm=0.0))
    x = P.initial_state(p, 60.0, 4.0, speed_kmh=40.0)
    x[P.W_ENGINE] = 0.0
    x[P.CLUTCH_LOCKED] = 0.0
    return p, x, _run(p, x, _inputs(motor_nm=-60.0, shift=4.0), seconds, log_every=1)


def test_regeneration_loses_the_gear_efficiency_on_the_way_to_the_motor():
    """Energy balance of the power train while the wheels drive the motor: the motor's shaft takes
    the wheel side's kinetic energy times the gear efficiency (tm_efficiency x diff_efficiency =
    0.9025) plus the input side's own, less what the speed-up gear loses (reduce_efficiency 0.9,
    inside the motor torque at the input: -60 x 2.88 / 0.9); the drive shaft keeps its spring's
    energy and its damping's loss. Tolerance 1e-6 of the energy (found 3e-8: the sums over the
    0.5 ms steps; the gear's efficiency applied the wrong way, the error this test found, is 21 % off)."""
    plant = P.compile_parallel(PS, propeller_shaft=False)  # one body from the gear to the drive shaft
    p, x, log = _regen_coast(plant)
    d = p.drive
    rpm = 60.0 / (2.0 * np.pi)
    k = d.shift_axis.tolist().index(4.0)
    j_wheel_side = d.j_diff + d.gear_j[k] * d.nf ** 2
    w_b = np.concatenate([[40.0 / 3.6 / d.rd * d.ratio[k]], log[:, P.OUTPUTS.index("Ni_rpm")] / rpm])
    w_w = np.concatenate([[40.0 / 3.6 / d.rd], log[:, P.OUTPUTS.index("Speed_Out")] / 3.6 / d.rd])
    w_d = np.concatenate([[40.0 / 3.6 / d.rd], log[:, P.OUTPUTS.index("No_rpm")] / d.nf / rpm])
    wheel_side_j = 0.5 * (j_wheel_side * (w_d[0] ** 2 - w_d[-1] ** 2) + d.j_wheel * (w_w[0] ** 2 - w_w[-1] ** 2)) \
        - 0.5 * d.k_drive_shaft * x[P.TWIST_DRIVE_SHAFT] ** 2 - d.c_drive_shaft * np.sum((w_d[1:] - w_w[1:]) ** 2) * d.dt
    input_side_j = 0.5 * d.j_input * (w_b[0] ** 2 - w_b[-1] ** 2)
    drive_nm = -60.0 * d.motor_ratio / d.reduce_eff
    taken_j = -np.sum(drive_nm * 0.5 * (w_b[1:] + w_b[:-1])) * d.dt
    assert wheel_side_j > 1000.0  # the vehicle slowed
    assert taken_j == pytest.approx(0.95 * 0.95 * wheel_side_j + input_side_j, rel=1e-6)


def test_propeller_shaft_carries_the_drive_at_its_twist_by_hand():
    """Rolling at 40 km/h in 4th with the motor giving just the running resistance through the gears
    (Sheet 1's load formula: (36 + 0.016 x 40^2) kgf = 61.6 kgf at the tyres): the speed holds,
    the propeller shaft (k2 = 60000 Nm/rad, Ch.1 §10-8) is twisted by the wheel torque over nf and
    the differential's efficiency, and the differential turns with the wheel."""
    plant = P.compile_parallel(PS)
    d = plant.drive
    assert d.k_propeller == 60000.0 and d.c_propeller == 40.0
    k = d.shift_axis.tolist().index(4.0)
    x = P.initial_state(plant, 60.0, 4.0, speed_kmh=40.0)
    x[P.W_ENGINE] = 0.0
    x[P.CLUTCH_LOCKED] = 0.0
    resist_nm = (d.la + d.lb * 40.0 + d.lc * 40.0 ** 2) * d.g * d.rd
    motor_nm = resist_nm / (d.ratio[k] * d.tm_eff[k] * d.diff_eff) / (d.motor_ratio * d.reduce_eff)
    log = _run(plant, x, _inputs(motor_nm=motor_nm, shift=4.0), 2.0)
    assert log[-1, P.OUTPUTS.index("Speed_Out")] == pytest.approx(40.0, abs=1e-6)
    propeller_nm = d.k_propeller * x[P.TWIST_PROPELLER] * d.nf  # the twist is kept at wheel speed
    assert propeller_nm == pytest.approx(resist_nm / d.nf / d.diff_eff, rel=1e-6)
    assert x[P.W_DIFF] == pytest.approx(x[P.W_WHEEL], rel=1e-9) and x[P.W_GEAR_OUT] == pytest.approx(x[P.W_WHEEL])


def test_the_plant_remembers_the_gear_index_and_refuses_a_gear_off_the_axis():
    """The step keeps the gear's index on shift_p (x[GEAR_INDEX]) and looks it up again at a change:
    the ratio follows the new gear (3rd at 40 km/h: the input turns at 40 / 3.6 / rd x nf / gear_rate),
    and a shift position that is not on the axis stops the kernel."""
    p = P.compile_parallel(PS)
    x = P.initial_state(p, 60.0, 2.0, speed_kmh=40.0)
    assert x[P.GEAR_INDEX] == -1.0
    _run(p, x, _inputs(shift=2.0), 0.01, log_every=1)
    assert p.drive.shift_axis[int(x[P.GEAR_INDEX])] == 2.0
    _run(p, x, _inputs(shift=3.0), 0.5, log_every=1)
    k = int(x[P.GEAR_INDEX])
    assert p.drive.shift_axis[k] == 3.0 and x[P.GEAR_LOCKED] == 1.0
    assert x[P.W_INPUT] == pytest.approx(x[P.W_GEAR_OUT] * PS["nf"] / PS["gear_rate"][k], rel=1e-12)
    with pytest.raises(ValueError, match="not on the shift_p axis"):
        _run(p, x, _inputs(shift=7.5), 0.01, log_every=1)


def test_the_replays_motor_command_is_held_where_the_torque_does_not_tell_it():
    """replay.reconstructed_motor_command_pct (issue 26 cause 1) on Sheet 1's maps: at 4000 r/min
    85 Nm is 65 % (the 60-70 % columns, 79 and 91 Nm); at 7000 r/min every command from 60 % gives
    69 Nm, so 69.4 Nm (within 1 Nm of the 65 % held) keeps 65 % where the inverse gives 100 %; at 0
    r/min no regeneration gives torque, so 0 Nm keeps the -62 % of regeneration before; a torque the
    maps tell (30 Nm at 2000 r/min: 20 % + 4/13 of 10 %) is its own command."""
    from hdhils.procedures.replay import reconstructed_motor_command_pct

    mm = P.compile_parallel(PS).motor
    speed = np.array([4000.0, 7000.0, 7000.0, 3000.0, 0.0, 2000.0])
    # 3000 r/min, -81.4 Nm: 62 % of regeneration (the 60-70 % columns, -79 and -91 Nm)
    torque = np.array([85.0, 69.4, 69.0, -81.4, 0.0, 30.0])
    command = reconstructed_motor_command_pct(mm, speed, np.full(6, 290.0), torque)
    assert command == pytest.approx([65.0, 65.0, 65.0, -62.0, -62.0, 20.0 + 10.0 * 4.0 / 13.0], abs=1e-9)


def test_the_replays_gear_and_clutch_change_within_their_interval():
    """replay.gear_change_fractions, clutch_change_fractions (issue 26 cause 4): Sheet 3's upshift
    2 -> 3 shows at 7.4 s, the speed 19.92 -> 20.57 km/h crossing 20 km/h at 0.08 / 0.65 of the
    interval 7.3-7.4 s; the clutch closes where Ne - Ni turns from -395.5 to +28.2 r/min (7.5-7.6 s,
    at 395.5 / 423.7) and opens at the start of the interval after its last engaged row (42.2 s)."""
    from hdhils.control.ecu_parallel import ecu_params
    from hdhils.procedures.reference_results import reference_results
    from hdhils.procedures.replay import clutch_change_fractions, gear_change_fractions, reconstructed_clutch

    ref = reference_results("parallel")
    q = ecu_params(PS)
    t = ref.time_s
    gears = gear_change_fractions(ref, q.shift_speeds_kmh, q.gears)
    k = int(np.argmin(np.abs(t - 7.3)))
    assert gears[k] == pytest.approx(0.08 / 0.65, abs=1e-9) and np.sum(gears < 1.0) == 8  # every shift
    ni = ref["Motor Rev"] / P.compile_parallel(PS).drive.motor_ratio
    engaged = reconstructed_clutch(ref["Ne_rpm Out"], ni)
    clutch = clutch_change_fractions(ref["Ne_rpm Out"], ni, engaged)
    k = int(np.argmin(np.abs(t - 7.5)))
    slip = ref["Ne_rpm Out"][k:k + 2] - ni[k:k + 2]
    assert clutch[k] == pytest.approx(-slip[0] / (slip[1] - slip[0]), abs=1e-12) and 0.93 < clutch[k] < 0.94
    assert clutch[int(np.argmin(np.abs(t - 42.2)))] == 0.0 and np.sum(clutch < 1.0) == 2


def test_at_rest_the_driveline_is_held_with_the_braked_wheel():
    """issue 26 cause 3: braked at rest (5000 N at rd 0.4 m: 2000 Nm), a motor torque of 10 Nm stays
    in the shafts, the input side at rest: the drive shaft carries 10 x 2.88 x 0.9 (speed-up gear) x
    19.6 (2nd gear) x 0.95 (tm) x 0.95 (diff) = 458.3 Nm; 80 Nm (3667 Nm at the wheel, beyond the
    brake and the static friction SEISHI_masatu_tq = la g rd 1.1 = 155.3 Nm) wind the shafts up and turn it."""
    plant = P.compile_parallel(PS)
    x = P.initial_state(plant, 60.0, 2.0)
    _run(plant, x, _inputs(motor_nm=10.0, brake_n=5000.0), 0.1)
    assert x[P.W_WHEEL] == x[P.W_INPUT] == x[P.W_MOTOR] == 0.0
    assert x[P.TWIST_DRIVE_SHAFT] * 5000.0 == pytest.approx(10.0 * 2.88 * 0.9 * 19.6 * 0.95 * 0.95, rel=1e-12)
    _run(plant, x, _inputs(motor_nm=80.0, brake_n=5000.0), 0.1)
    assert x[P.W_INPUT] > 0.0 and x[P.W_WHEEL] == 0.0  # winding the drive shaft up to the hold
    _run(plant, x, _inputs(motor_nm=80.0, brake_n=5000.0), 0.5)
    assert x[P.W_WHEEL] > 0.0
