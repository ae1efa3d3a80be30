"""The motor clutch of the parallel model (Table 2 ``Motor_CL``, ``Clutch_position``; Table 4
``Motort_CL_In``): hand-worked slipping and free running, engaged equal to no clutch, the lock-up,
and the commands that work it."""
import numpy as np
import pytest

from hdhils.control.pedals import load_driver_commands
from hdhils.cycles import load_cycle
from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.plant import parallel as P
from hdhils.sim import drive
from hdhils.sim.parallel_sils import simulate
from test_cli import assert_user_error, hdhils
from test_pedals import _commands

PS = reference("parallel")
RPM = 60.0 / (2.0 * np.pi)
# Attached Sheet 1: the speed-up gear 1.6 x 1.8 = 2.88, reduce_efficiency 0.9; the motor and the
# speed-up gear at the input shaft's speed: (reduce_j + motor_j) x 2.88^2
J_MOTOR = (0.04 + 0.00007) * 2.88 ** 2


def _inputs(motor_nm, motor_clutch_pct, shift=2.0):
    u = np.zeros(P.N_INPUT)
    u[[P.IN_MOTOR_TQ, P.IN_SHIFT, P.IN_MOTOR_CLUTCH_PCT]] = motor_nm, shift, motor_clutch_pct
    return u


def _run(plant, x, u, seconds):
    n = int(round(seconds / plant.drive.dt))
    log = np.zeros((n, P.N_OUTPUT))
    pos, status, _ = P.advance(plant, x, u, u, n, 1, log, 0)
    assert status == 0
    return log[:pos]


def _column(log, name):
    return log[:, P.OUTPUTS.index(name)]


def _frictionless(plant):
    return plant._replace(drive=plant.drive._replace(la=0.0, lb=0.0, lc=0.0, static_friction_nm=0.0))


def test_open_motor_clutch_spins_the_motor_alone_by_hand():
    plant = P.compile_parallel(PS, motor_clutch_nm=300.0)
    assert plant.drive.j_motor == pytest.approx(J_MOTOR, rel=1e-12)
    log = _run(plant, P.initial_state(plant, 60.0, 2.0), _inputs(20.0, 0.0), 0.1)
    # 20 Nm x 2.88 x 0.9 = 51.84 Nm at the input shaft accelerate J_MOTOR alone for 0.1 s
    w_motor_at_input = 20.0 * 2.88 * 0.9 / J_MOTOR * 0.1
    assert _column(log, "Motor_Rev")[-1] == pytest.approx(w_motor_at_input * 2.88 * RPM, rel=1e-9)
    assert np.all(_column(log, "Speed_Out") == 0.0) and np.all(_column(log, "Ni_rpm") == 0.0)
    assert np.all(_column(log, "Motor_CL") == 0.0)


def test_slipping_motor_clutch_carries_its_capacity():
    """At a 50 % stroke of a 100 Nm clutch, 50 Nm reach the input shaft whatever the motor gives:
    the vehicle moves as a power train without the motor's inertia whose motor gives 50 Nm there."""
    plant = _frictionless(P.compile_parallel(PS, motor_clutch_nm=100.0))
    log = _run(plant, P.initial_state(plant, 60.0, 2.0), _inputs(100.0, 50.0), 0.5)
    d = plant.drive
    bare = _frictionless(P.compile_parallel(PS))
    bare = bare._replace(drive=bare.drive._replace(j_input=d.j_input - J_MOTOR))
    ref = _run(bare, P.initial_state(bare, 60.0, 2.0), _inputs(50.0 / (2.88 * 0.9), 0.0), 0.5)
    assert _column(log, "Speed_Out") == pytest.approx(_column(ref, "Speed_Out"), rel=1e-12, abs=1e-15)
    assert _column(log, "Speed_Out")[-1] > 0.5
    # the motor runs ahead of the input shaft, at its own acceleration (259.2 - 50) / J_MOTOR
    slip = _column(log, "Motor_Rev") / 2.88 - _column(log, "Ni_rpm")
    assert np.all(np.diff(slip) > 0.0)
    acc_motor = (np.diff(_column(log, "Motor_Rev"))[-1] / 2.88 / RPM) / d.dt
    assert acc_motor == pytest.approx((100.0 * 2.88 * 0.9 - 50.0) / J_MOTOR, rel=1e-9)


def test_engaged_motor_clutch_locks_when_the_speeds_meet():
    plant = P.compile_parallel(PS, motor_clutch_nm=200.0)
    x = P.initial_state(plant, 60.0, 2.0)
    x[P.W_MOTOR] = 50.0  # the motor turning (at the input shaft's speed 50 rad/s), the vehicle at rest
    x[P.MOTOR_CLUTCH_LOCKED] = 0.0
    log = _run(plant, x, _inputs(0.0, 100.0), 1.0)
    motor = _column(log, "Motor_Rev") / 2.88
    locked = np.flatnonzero(np.abs(motor - _column(log, "Ni_rpm")) < 1e-9)
    assert locked.size and np.all(np.diff(locked) == 1) and locked[-1] == len(log) - 1  # locked, for good
    # slipping, the motor slows at 200 Nm / J_MOTOR until it meets the input shaft
    assert (motor[0] - motor[1]) / RPM / plant.drive.dt == pytest.approx(200.0 / J_MOTOR, rel=1e-9)
    assert _column(log, "Speed_Out")[-1] > 0.0  # the clutch passed the motor's momentum on


def test_an_engaged_motor_clutch_changes_nothing():
    """Engaged and never above its capacity, the motor clutch gives the run without it, number for
    number (Table 4's sample has none, Clutch_position 0)."""
    cycle = load_cycle("je05")
    keep = cycle.time_s <= 120.0
    without = simulate(PS, cycle.time_s[keep], cycle.speed_kmh[keep])
    with_clutch = simulate(PS, cycle.time_s[keep], cycle.speed_kmh[keep], motor_clutch_nm=10000.0)
    assert without.fuel_l > 0.0 and with_clutch.fuel_l == without.fuel_l
    for name, values in without.channels.items():
        assert np.array_equal(with_clutch.channels[name], values), name


def test_motor_clutch_from_the_driver_file(tmp_path):
    """The motor clutch open from 5 s: the motor no longer drives; the vehicle coasts down."""
    path = _commands(tmp_path / "c.csv", [(t, 30 if t <= 10 else 0, 0, 100 if t < 5 else 0) for t in range(13)],
                     "time_s,accelerator_pct,brake_pct,motor_clutch_pct")
    commands = load_driver_commands(path, "parallel")
    c = drive("parallel", PS, commands, motor_clutch_nm=400.0).channels
    assert c["Motor_CL"][40] == 100.0 and c["Motor_CL"][60] == 0.0
    ni, motor = c["Ni_rpm"], c["Motor_Rev"] / 2.88
    assert abs(motor[40] - ni[40]) < 1e-6 and abs(motor[80] - ni[80]) > 100.0
    with pytest.raises(HdhilsError, match="motor_clutch_pct.*no motor clutch"):
        drive("parallel", PS, commands)
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", "parallel", "--driver-file", path, "-o", out), "--motor-clutch-nm")
    assert not out.exists()
    r = hdhils("simulate", "parallel", "--driver-file", path, "--motor-clutch-nm", "400", "-o", out)
    assert r.returncode == 0, r.stderr
    assert np.genfromtxt(out, delimiter=",", names=True)["Motor_CL"][60] == 0.0


@pytest.mark.parametrize("args, words", [
    (["series", "--cycle", "je05", "--motor-clutch-nm", "300"], ["series model has no motor clutch"]),
    (["parallel", "--cycle", "je05", "--motor-clutch-nm", "0"], ["argument --motor-clutch-nm", "> 0", "found '0'"]),
])
def test_bad_motor_clutch_options(tmp_path, args, words):
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", *args, "-o", out), *words)
    assert not out.exists()


def test_a_motor_clutch_needs_the_motors_inertia(tmp_path, reference_toml_text):
    text = reference_toml_text("parallel")
    vehicle = tmp_path / "no_inertia.toml"
    vehicle.write_text(text.replace("\nmotor_j = 7e-05 ", "\nmotor_j = 0.0 ").replace("\nreduce_j = 0.04 ", "\nreduce_j = 0.0 "))
    out = tmp_path / "run.csv"
    assert_user_error(hdhils("simulate", "parallel", "--vehicle", vehicle, "--cycle", "je05", "--motor-clutch-nm", "300",
                             "-o", out), "motor_j, reduce_j", "found 0 and 0")
    assert not out.exists()
