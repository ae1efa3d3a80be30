"""Component relations of Ch.1 §6 against numbers worked by hand and from the Attached Sheets."""
import math

import pytest

from hdhils.constants import GRAVITY_M_S2 as G
from hdhils.params import reference
from hdhils.plant.battery import current_for_power_a, soc_step_pct, terminal_voltage_v
from hdhils.plant.shaft import shaft_torque_nm
from hdhils.plant.vehicle import gradient_rad, gradient_sine, running_resistance_n, sheet_load_n
from hdhils.procedures.reference_results import reference_results


def test_running_resistance_by_hand():
    # Attached Sheet 1 vehicle: mu_r = 0.006, m = 6000 kg, mu_a*A = 0.016 kg/(km/h)^2, 60 km/h, level:
    # 0.006*6000*9.80665 = 353.0394 N; 0.016*3600*9.80665 = 564.8630 N; total 917.9024 N
    r = running_resistance_n(60.0, 6000.0, 0.006, 0.016, 0.0, G)
    assert r == pytest.approx(917.90244, rel=1e-9)
    # the sheet's form (la + lc*V^2) * g: la = 36 kgf, lc = 0.016 kgf/(km/h)^2 -> the same force
    ps = reference("parallel")
    assert sheet_load_n(60.0, ps["la"], ps["lb"], ps["lc"], ps["ms"], 0.0, G) == pytest.approx(r, rel=1e-12)
    # a 2 % slope adds m*g*sin(atan(0.02)) = 6000*9.80665*0.0199960 = 1176.56 N
    theta = gradient_rad(2.0)
    assert theta == pytest.approx(math.atan(0.02))
    assert running_resistance_n(0.0, 6000.0, 0.0, 0.0, theta, G) == pytest.approx(1176.563, rel=1e-6)
    # the kernel's form takes sin(theta) = s / sqrt(1 + s^2) for the slope s = 0.02
    assert gradient_sine(2.0) == pytest.approx(math.sin(math.atan(0.02)), rel=1e-15)
    assert gradient_sine(0.0) == 0.0 and gradient_sine(-2.0) == -gradient_sine(2.0)
    assert sheet_load_n(0.0, 0.0, 0.0, 0.0, 6000.0, gradient_sine(2.0), G) == pytest.approx(1176.563, rel=1e-6)


def test_battery_current_for_power_matches_attached_sheet_3():
    # at 5.0 s: SOC 59.29 % -> Vo = 280 + 5*19.29/20 = 284.8225 V; R = 0.001 Ohm; the sheet's 132.00 A at
    # 284.69 V is P = 37.579 kW; solving (Vo - R*I)*I = P gives the current back
    vo, r = 280.0 + 5.0 * 19.29 / 20.0, 0.001
    p = 132.0 * 284.69
    i, limited = current_for_power_a(p, vo, r)
    assert not limited
    assert (vo - r * i) * i == pytest.approx(p, rel=1e-12)
    assert i == pytest.approx(132.0, abs=0.05)  # the sheet prints voltage to 0.01 V
    assert terminal_voltage_v(vo, r, i) == pytest.approx(284.69, abs=0.01)


def test_battery_power_limit_and_charge_and_zero_resistance():
    i, limited = current_for_power_a(1e9, 300.0, 0.1)
    assert limited and i == pytest.approx(300.0 / 0.2)  # Vo / (2 R), at the maximum power Vo^2 / (4 R)
    i, _ = current_for_power_a(-30000.0, 300.0, 0.01)  # charging: negative power, negative current
    assert i < 0 and (300.0 - 0.01 * i) * i == pytest.approx(-30000.0, rel=1e-12)
    assert current_for_power_a(3000.0, 300.0, 0.0) == (10.0, False)
    assert current_for_power_a(0.0, 0.0, 0.1) == (0.0, False)  # an empty capacitor at rest


def test_soc_is_the_coulomb_count_of_attached_sheet_3():
    ref = reference_results("parallel")
    soc = ref["RESS SOC"][0]
    i = ref["RESS Current"]
    for k in range(1, len(i)):  # trapezoid of the 0.1 s samples, in 0.5 ms steps
        current = (i[k - 1] + i[k]) / 2.0
        for _ in range(200):
            soc = soc_step_pct(soc, current, 0.0005, 6.0)
    assert soc == pytest.approx(ref["RESS SOC"][-1], abs=0.02)  # the sheet prints SOC to 0.01 %
    # by hand: 6 Ah discharged at 36 A for 60 s is 0.6 Ah = 10 % of SOC
    assert soc_step_pct(60.0, 36.0, 60.0, 6.0) == pytest.approx(50.0)


def test_shaft_torque_by_hand():
    # drive shaft of Ch.1 §10-8: k = 5000 Nm/rad, c = 300 Nms/rad; twist 0.01 rad, slip 0.2 rad/s -> 110 Nm
    assert shaft_torque_nm(0.01, 10.2, 10.0, 5000.0, 300.0) == pytest.approx(110.0)


def test_motor_fast_operating_point_matches_the_readable_pair():
    import numpy as np
    from numba import njit

    from hdhils.plant.motor import command_for_torque_pct, electric_power, operating_point

    @njit
    def both(s, c, v, tq, pw, speed, volt, torque):
        cmd = command_for_torque_pct(s, c, v, tq, speed, volt, torque)
        p, _ = electric_power(s, c, v, pw, speed, cmd, volt)
        fast_cmd, fast_p, _ = operating_point(s, c, v, tq, pw, speed, volt, torque)
        return cmd, p, fast_cmd, fast_p

    ps = reference("parallel")
    args = [np.ascontiguousarray(ps[n]) for n in ("motor_speed", "motor_ref", "motor_vol")]
    rng = np.random.default_rng(4)
    for tq_name, p_name, sign in (("motor_tq_drive", "motor_elepower_drive", 1), ("motor_tq_reduction",
                                                                                  "motor_elepower_reduction", -1)):
        tq, pw = np.ascontiguousarray(ps[tq_name]), np.ascontiguousarray(ps[p_name])
        for _ in range(300):
            speed, volt, torque = rng.uniform(-500, 9500), rng.uniform(200, 360), sign * rng.uniform(0, 130)
            cmd, p, fast_cmd, fast_p = both(*args, tq, pw, speed, volt, torque)
            assert fast_cmd == pytest.approx(cmd, abs=1e-9) and fast_p == pytest.approx(p, abs=1e-6)


def test_the_reference_motor_maps_are_read_without_their_flat_voltage_axis():
    """Attached Sheet 1's motor maps do not vary with the voltage: the kernel's records keep one
    voltage point (hdhils.maps.without_flat_axis) and read the same numbers, to the bit, as the
    maps on their three voltages; a set whose maps do vary keeps the axis and reads between the
    voltages (by hand: half-way between 210 and 290 V, the mean of the two power columns)."""
    import numpy as np
    from hdhils.params.paramset import ParameterSet
    from hdhils.plant.motor import (MotorLimits, MotorMaps, compile_motor_limits, compile_motor_maps, motor_limits_nm,
                                    motor_power_w)

    ps = reference("parallel")
    a = lambda name: np.ascontiguousarray(ps[name], dtype=float)  # noqa: E731
    mm, m = compile_motor_maps(ps, 1.0), compile_motor_limits(ps)
    assert mm.voltage_axis.tolist() == [210.0] and m.voltage_axis.tolist() == [210.0]
    full = MotorMaps(a("motor_speed"), a("motor_ref"), a("motor_vol"), a("motor_tq_drive"), a("motor_tq_reduction"),
                     a("motor_elepower_drive"), a("motor_elepower_reduction"), a("reiji"))
    rep = lambda t: np.ascontiguousarray(np.repeat(t, 3, axis=-1))  # noqa: E731
    full_limits = MotorLimits(m.speed_axis, a("motor_vol"), *(rep(t) for t in m[2:]))
    power, limits = motor_power_w, motor_limits_nm
    rng = np.random.default_rng(11)
    for _ in range(300):
        speed, volt, torque = rng.uniform(-500, 9500), rng.uniform(200, 360), rng.uniform(-130, 130)
        assert power(mm, speed, volt, torque, True) == power(full, speed, volt, torque, True)
        assert limits(m, speed, volt) == limits(full_limits, speed, volt)

    volts = a("motor_vol")
    values = dict(ps.items())
    values["motor_elepower_drive"] = a("motor_elepower_drive") * volts / 290.0
    varying = compile_motor_maps(ParameterSet("parallel", values, "varying.toml"), 1.0)
    assert varying.voltage_axis.tolist() == volts.tolist()
    i, j = 2, 5  # 2000 r/min, a 50 % command: the torque there gives that command exactly
    torque = float(varying.tq_drive[i, j, 0])
    by_hand = 0.5 * (varying.p_drive_w[i, j, 0] + varying.p_drive_w[i, j, 1])
    assert power(varying, 2000.0, 250.0, torque, True) == pytest.approx(by_hand, rel=1e-12)
