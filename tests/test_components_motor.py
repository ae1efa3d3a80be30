"""Motor and generator processing, Ch.2 §4."""
import numpy as np
import pytest

from hdhils.components import process_motor, synthetic
from hdhils.components.common import RuleFailure
from hdhils.components.common import shaft_output_kw
from hdhils.errors import HdhilsError
from hdhils.params import reference


def _motor_file(tmp_path, ps, **kw):
    path = tmp_path / "motor.csv"
    path.write_text(synthetic.motor_csv(ps, np.random.default_rng(5), **kw))
    return path


def test_shaft_output_worked_by_hand():
    # P = 2*pi*T*N / (60*1000): 100 Nm at 3000 r/min is 31.4159 kW (Ch.2 §4-4-3)
    assert float(shaft_output_kw(100.0, 3000.0)) == pytest.approx(31.41592653589793, rel=1e-15)


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_round_trip_reproduces_the_reference_maps_exactly_without_noise(tmp_path, model):
    ps = reference(model)
    path = _motor_file(tmp_path, ps, torque_noise_nm=0.0, power_noise_kw=0.0, speed_jitter_pct=0.0)
    res = process_motor([path], max_speed_rpm=ps["motor_speed"][-1], model=model).require()
    p = res.parameters
    for name in ("motor_speed", "motor_ref", "motor_vol", "motor_tq_drive", "motor_tq_reduction",
                 "motor_elepower_drive", "motor_elepower_reduction"):
        np.testing.assert_allclose(p[name], ps[name], rtol=0, atol=1e-9 * max(1.0, np.abs(ps[name]).max()),
                                   err_msg=name)
    # the limit curves are the full-command torques (the sheets' flat limits are looser than their maps)
    np.testing.assert_allclose(p["motor_max_mtr_tq_lim"], ps["motor_tq_drive"][:, -1, :], atol=1e-9)
    np.testing.assert_allclose(p["motor_max_reg_tq"], -ps["motor_tq_reduction"][:, -1, :], atol=1e-9)


def test_round_trip_with_noise_stays_within_the_stated_noise(tmp_path):
    ps = reference("parallel")
    res = process_motor([_motor_file(tmp_path, ps, speed_jitter_pct=0.0)], max_speed_rpm=9000).require()
    # no speed jitter: each grid value is one measured point, off by its noise only (<= 5 sigma)
    assert np.abs(res.parameters["motor_tq_drive"] - ps["motor_tq_drive"]).max() <= 5 * 0.2
    assert np.abs(res.parameters["motor_elepower_drive"] - ps["motor_elepower_drive"]).max() <= 5 * 50.0  # W


def test_speed_outside_tolerance_names_the_rule(tmp_path):
    ps = reference("parallel")
    path = _motor_file(tmp_path, ps)
    lines = path.read_text().splitlines()
    cells = lines[40].split(",")
    cells[4] = str(float(cells[3]) * 1.02 + 20)  # 2 % + 20 r/min off its target
    lines[40] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RuleFailure) as e:
        process_motor([path], max_speed_rpm=9000).require()
    assert "Ch.2 §4-4-1 (2): each speed within +-1 % or +-10 r/min (the larger) of its target — 1 outside, " \
           f"first {path}:41" in str(e.value)


def test_too_few_commands_and_speeds(tmp_path):
    ps = reference("parallel")
    path = _motor_file(tmp_path, ps)
    lines = path.read_text().splitlines()
    keep = [lines[0]] + [ln for ln in lines[1:] if ln.split(",")[2] in ("0", "50", "100")]
    path.write_text("\n".join(keep) + "\n")
    with pytest.raises(RuleFailure, match=r"Ch.2 §4-4-1 \(1\): 6 or more drive command levels from 0 % to 100 % "
                                          r"at 210 V — 3 levels"):
        process_motor([path], max_speed_rpm=9000).require()
    with pytest.raises(RuleFailure, match=r"maximum design speed 12000 r/min — 0 .. 9000 r/min"):
        process_motor([_motor_file(tmp_path, ps)], max_speed_rpm=12000).require()


def test_power_from_voltage_and_current_and_mixed_units(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("voltage_v,mode,command_pct,speed_target_rpm,speed_rpm,torque_nm,current_a\n"
                    "300,drive,0,0,0,0,1\n")
    with pytest.raises(RuleFailure):  # one point is far too few, but the power column was accepted
        process_motor([path], max_speed_rpm=9000).require()
    path.write_text("voltage_v,mode,command_pct,speed_target_rpm,speed_rpm,torque_nm,power_kw,power_w\n"
                    "300,drive,0,0,0,0,1,1000\n")
    with pytest.raises(HdhilsError, match=r"m.csv:1: mixed units: power_kw and power_w"):
        process_motor([path], max_speed_rpm=9000)
    path.write_text("voltage_v,mode,command_pct,speed_target_rpm,speed_rpm,torque_nm,power_kw\n"
                    "300,motoring,0,0,0,0,1\n")
    with pytest.raises(HdhilsError, match=r"m.csv:2: column 'mode': expected drive or regen, found 'motoring'"):
        process_motor([path], max_speed_rpm=9000)


def test_generator_maps_belong_to_the_series_model(tmp_path):
    with pytest.raises(HdhilsError, match="series HEV model"):
        process_motor([tmp_path / "x.csv"], max_speed_rpm=1, kind="generator", model="parallel")
    ps = reference("series")
    path = _motor_file(tmp_path, ps, torque_noise_nm=0.0, power_noise_kw=0.0, speed_jitter_pct=0.0)
    res = process_motor([path], max_speed_rpm=13000, kind="generator", model="series").require()
    assert set(res.parameters) == {"gen_rpm", "gen_trq", "gen_vol", "gen_tq_drive", "gen_tq_reduction",
                                   "gen_elepower_drive", "gen_elepower_reduction"}
