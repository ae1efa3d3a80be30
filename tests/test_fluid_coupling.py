"""The fluid coupling / torque converter (F_coup_ON; hdhils.plant.fluid_coupling) by hand."""
import numpy as np
import pytest

from hdhils.params import reference
from hdhils.plant import parallel as P
from hdhils.plant.fluid_coupling import coupling_torques_nm

PS = reference("parallel")
E = np.linspace(0.0, 1.0, 11)
CAPACITY = 4e-5 * (1.0 - E)  # Nm/(r/min)^2, falling to nothing at e = 1
RATIO = 2.0 - E  # a torque converter: 2.0 at stall, 1.0 at e = 1
RPM = 60.0 / (2.0 * np.pi)


def test_pump_and_turbine_torques_by_hand():
    # 1000 r/min pump, 500 r/min turbine: e = 0.5, C = 2e-5, T_pump = 2e-5 x 1000^2 = 20 Nm, t(0.5) = 1.5
    t_pump, t_turbine = coupling_torques_nm(E, CAPACITY, E, RATIO, 1000.0, 500.0)
    assert t_pump == pytest.approx(20.0) and t_turbine == pytest.approx(30.0)
    # coasting: 1200 r/min turbine, 600 pump: e = 0.5 the other way, both -2e-5 x 1200^2 = -28.8 Nm
    assert coupling_torques_nm(E, CAPACITY, E, RATIO, 600.0, 1200.0) == pytest.approx((-28.8, -28.8))
    assert coupling_torques_nm(E, CAPACITY, E, RATIO, 0.0, 0.0) == (0.0, 0.0)


def _plant(lockup_max=1000.0, spring=True):
    plant = P.compile_parallel(PS, fluid_coupling=True, clutch_spring=spring)
    drive = plant.drive._replace(coupling_capacity=CAPACITY, torque_ratio=RATIO, lockup_max_nm=lockup_max)
    return plant._replace(drive=drive)


def test_stall_the_engine_holds_its_speed_where_the_pump_takes_its_torque():
    """Vehicle braked, turbine at rest (e = 0): at 1000 r/min the pump takes 4e-5 x 1000^2 = 40 Nm;
    in the first step the engine giving 40 Nm keeps its speed exactly, and the turbine's 80 Nm
    (t = 2) go through the gear into the braked wheel: the driveline at rest with it (issue 26
    cause 3), the shafts carrying 80 Nm x 19.6 (2nd gear) x 0.95 (tm) x 0.95 (diff)."""
    plant = _plant()
    x = P.initial_state(plant, 60.0, 2.0)
    x[P.W_ENGINE] = 1000.0 / RPM
    x[P.CLUTCH_LOCKED] = 0.0
    u = np.zeros(P.N_INPUT)
    u[[P.IN_ENGINE_TQ, P.IN_SHIFT, P.IN_BRAKE_N]] = 40.0, 2.0, 20000.0
    log = np.zeros((1, P.N_OUTPUT))
    P.advance(plant, x, u, u, 1, 1, log, 0)
    assert x[P.W_ENGINE] * RPM == pytest.approx(1000.0, rel=1e-14)
    assert x[P.W_WHEEL] == 0.0 and x[P.W_INPUT] == 0.0
    assert x[P.TWIST_DRIVE_SHAFT] * plant.drive.k_drive_shaft == pytest.approx(80.0 * 19.6 * 0.95 * 0.95, rel=1e-12)
    assert log[0, P.OUTPUTS.index("Eg_Fuka_Nm")] == pytest.approx(40.0, rel=1e-12)  # the load on the engine


@pytest.mark.parametrize("spring", [False, True])
def test_the_lockup_clutch_joins_pump_and_turbine(spring):
    """Rigid, the lock-up clutch locks pump and turbine at one speed; through its spring (k_Lc,
    c_Lc) the two swing against each other, the swing dying out (within 0.1 rad/s after 1 s)."""
    plant = _plant(spring=spring)
    x = P.initial_state(plant, 60.0, 2.0, speed_kmh=20.0)
    x[P.W_ENGINE] *= 1.1
    x[P.CLUTCH_LOCKED] = 0.0
    u = np.zeros(P.N_INPUT)
    u[[P.IN_ENGINE_TQ, P.IN_SHIFT, P.IN_CLUTCH_PCT]] = 100.0, 2.0, 100.0  # lock-up on
    log = np.zeros((11, P.N_OUTPUT))
    P.advance(plant, x, u, u, 2000, 200, log, 0)
    assert x[P.CLUTCH_LOCKED] == 1.0
    if spring:
        assert abs(x[P.W_ENGINE] - x[P.W_INPUT]) < 0.1
    else:
        assert x[P.W_ENGINE] == x[P.W_INPUT]


def test_simulate_through_the_coupling_of_the_embedded_set():
    """The embedded set's capacity map is all zeros: through its coupling the engine reaches the
    wheels only by the lock-up clutch (Lock_Up_TQ_MAX = cl_TQ_MAX), which the ECU works as it works
    the clutch; the run follows the trace as the clutch run does."""
    from hdhils.sim.parallel_sils import simulate

    t = np.arange(0.0, 41.0)
    v = np.minimum(t, 20.0) * 2.0
    with_coupling = simulate(PS, t, v, fluid_coupling=True)
    plain = simulate(PS, t, v)
    assert with_coupling.channels["Speed_Out"] == pytest.approx(plain.channels["Speed_Out"], abs=1e-9)
