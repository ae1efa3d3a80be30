"""The motor model's input block (Table 2 motor inputs, Table 4 switch settings;
hdhils.plant.motor_control): modes 0-3, signed/unsigned command, regeneration switch."""
import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.maps import Table
from hdhils.params import reference
from hdhils.plant.motor import compile_motor_maps, motor_power_w
from hdhils.plant.motor_control import M_TORQUE, motor_command_nm, motor_control, motor_control_state, motor_torque_nm

PS = reference("parallel")
DT = 0.0005


def _command(tq_ref, speed_rpm=1000.0, ref_rpm=0.0, **switches):
    c = motor_control(PS, **switches)
    return motor_command_nm(c, c.mode, motor_control_state(), tq_ref, ref_rpm, speed_rpm, DT)


def test_table_4_sample_settings_pass_the_signed_command():
    assert _command(-42.0) == -42.0 and _command(17.0) == 17.0  # mode 2, signed, automatic switching


@pytest.mark.parametrize("mode, command_change, reduction_switch, tq_ref, expected", [
    (1, 1, 1, -30.0, 30.0),   # unsigned: the magnitude, power running in mode 1
    (2, 1, 1, 30.0, -30.0),   # unsigned: regeneration in mode 2
    (1, 0, 0, -30.0, 30.0),   # the regeneration switch signal decides: mode 1 drives
    (2, 0, 0, 30.0, -30.0),   # ... mode 2 regenerates
    (1, 0, 1, -30.0, -30.0),  # signed and automatic: the sign decides whatever the mode
    (0, 0, 1, 30.0, 0.0),     # off
])
def test_mode_and_switches(mode, command_change, reduction_switch, tq_ref, expected):
    assert _command(tq_ref, mode=mode, command_change=command_change, reduction_switch=reduction_switch) == expected


def test_revolution_control_by_hand():
    # adj_MotorASR_PID_P = 0.06 Nm per r/min, I = 0, Motor_Tq_Max = 100 Nm (Attached Sheet 1)
    assert _command(0.0, speed_rpm=1000.0, ref_rpm=1500.0, mode=3) == pytest.approx(30.0)
    assert _command(0.0, speed_rpm=1000.0, ref_rpm=900.0, mode=3) == pytest.approx(-6.0)
    assert _command(0.0, speed_rpm=1000.0, ref_rpm=9000.0, mode=3) == 100.0  # held at Motor_Tq_Max
    c = motor_control(PS, mode=3)._replace(asr_i=0.01)
    s = motor_control_state()
    motor_command_nm(c, c.mode, s, 0.0, 1100.0, 1000.0, DT)  # 100 r/min for one step: integral 0.05 r/min s
    assert s[0] == pytest.approx(100.0 * DT)
    assert motor_command_nm(c, c.mode, s, 0.0, 9000.0, 1000.0, DT) == 100.0 and s[0] == pytest.approx(100.0 * DT)  # held


def test_a_command_beyond_the_motors_maps_gives_the_maps_torque():
    """An ECU's 500 Nm with 300 Nm drivable (MotorDriveTqMax) gives 300 Nm behind tcm1; -500 Nm with
    200 Nm regeneratable gives -200 Nm; above the series motor's upper_rev the kernel passes 0 Nm
    drivable: no drive torque."""
    c = motor_control(PS)
    for command, expected, drive in ((500.0, 300.0, 300.0), (-500.0, -200.0, 300.0), (500.0, 0.0, 0.0)):
        s = motor_control_state()
        torques = [motor_torque_nm(c, c.mode, s, command, 0.0, 1000.0, 200.0, drive, DT) for _ in range(400)]
        assert torques[0] == pytest.approx(0.05 * expected) and torques[-1] == pytest.approx(expected, rel=1e-6)


def test_the_generated_torque_follows_the_command_behind_tcm1():
    # tcm1 = 0.01 s at a 0.5 ms step: each step closes 5 % of the gap, 50 (1 - 0.95^k) Nm after k steps
    c, s = motor_control(PS), motor_control_state()
    torques = [motor_torque_nm(c, c.mode, s, 50.0, 0.0, 1000.0, 400.0, 400.0, DT) for _ in range(20)]
    assert torques[0] == pytest.approx(2.5) and torques[-1] == pytest.approx(50.0 * (1.0 - 0.95 ** 20), rel=1e-12)



def test_a_torque_decaying_to_no_command_ends_at_zero_below_denormal_number():
    # from 1 Nm toward 0 Nm each step keeps 95 %: 0.95^k < 1e-15 (denormalNumber) from k = 674 on
    # (ln 1e-15 / ln 0.95 = 673.4); without the threshold it would go on into subnormal numbers
    c, s = motor_control(PS), motor_control_state()
    assert c.denormal == 1e-15
    s[M_TORQUE] = 1.0
    torques = [motor_torque_nm(c, c.mode, s, 0.0, 0.0, 1000.0, 400.0, 400.0, DT) for _ in range(700)]
    assert torques[672] == pytest.approx(0.95 ** 673, rel=1e-9) and torques[672] > 1e-15
    assert torques[673] == 0.0 and torques[-1] == 0.0

def test_the_motor_off_draws_its_excitation_current():
    mm = compile_motor_maps(PS, 1.0)
    # reiji over motor_speed: 1.5 A at 3000 r/min, 3.0 at 4000 -> 2.25 A at 3500 r/min; at 300 V 675 W
    assert motor_power_w(mm, 3500.0, 300.0, 50.0, False) == pytest.approx(675.0)
    assert motor_power_w(mm, 3500.0, 300.0, 50.0, True) > 10000.0  # on: the map's power for 50 Nm


def test_bad_settings_are_refused():
    with pytest.raises(HdhilsError, match="Motor_cont_mode: expected one of 0, 1, 2, 3, found 4"):
        motor_control(PS, mode=4)
    with pytest.raises(HdhilsError, match="needs adj_MotorASR_PID_P.*the series set does not have"):
        motor_control(reference("series"), mode=3)


def test_a_closed_loop_run_with_the_motor_off():
    from hdhils.sim.parallel_sils import simulate

    t = np.arange(0.0, 11.0)
    run = simulate(PS, t, np.full(t.size, 40.0), motor_switches={"mode": 0})  # rolling on the engine
    ch = run.channels
    assert np.all(ch["Motor_Tq"] == 0.0) and ch["Motor_Rev"].min() > 1000.0
    # the battery gives the excitation current only (Sheet 1 has no accessory current)
    excitation = Table.from_parameters(PS, "reiji")(ch["Motor_Rev"][1:])
    np.testing.assert_allclose(ch["RESS_Current"][1:], excitation, rtol=2e-3)


def test_a_command_in_percent_reads_both_maps_at_it_by_hand():
    """Tq_Ref in % (Table 2 "also %", issue 26 cause 1): Sheet 1's maps at 4000 r/min and 65 %
    (between the 60 and 70 % columns, 79 and 91 Nm, 37 and 43 kW): 85 Nm, 40 kW; regeneration at
    -78 % (between the 70 and 80 % columns, -91 and -105 Nm, -43 and -50 kW): -102.2 Nm, -48.6 kW;
    the side follows the command's sign (0 % drives: 1 Nm, 3 kW)."""
    from hdhils.plant.motor import at_command

    mm = compile_motor_maps(PS, 1.0)
    assert at_command(mm, 4000.0, 290.0, 65.0) == pytest.approx((85.0, 40000.0), rel=1e-12)
    assert at_command(mm, 4000.0, 290.0, -78.0) == pytest.approx((-91.0 - 0.8 * 14.0, -43000.0 - 0.8 * 7000.0),
                                                                 rel=1e-12)
    assert at_command(mm, 4000.0, 290.0, 0.0) == pytest.approx((1.0, 3000.0), rel=1e-12)
    assert at_command(mm, -50.0, 290.0, 65.0) == at_command(mm, 0.0, 290.0, 65.0)  # a negative speed reads 0 r/min
