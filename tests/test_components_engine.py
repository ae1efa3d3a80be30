"""Engine processing, Ch.2 §3: Hermite tables, friction, fuel map, the procedure's rules."""
import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from hdhils.components import process_engine, synthetic
from hdhils.components.common import RuleFailure
from hdhils.components.engine import required_max_speed_rpm
from hdhils.components.fuel_volume import thermal_expansion_coefficient, volume_correction_factor
from hdhils.errors import HdhilsError
from hdhils.params import reference

PS = reference("parallel")


def _files(tmp_path, seed=0, **noise):
    rng = np.random.default_rng(seed)
    t = tmp_path / "torque.csv"
    t.write_text(synthetic.engine_torque_csv(PS, rng, **noise.get("torque", {})))
    f = tmp_path / "friction.csv"
    f.write_text(synthetic.engine_friction_csv(PS, rng, **noise.get("friction", {})))
    u = tmp_path / "fuel.csv"
    u.write_text(synthetic.engine_fuel_csv(PS, rng, **noise.get("fuel", {})))
    return t, f, u


def _run(t, f=None, u=None, **kw):
    args = dict(idle_rpm=synthetic.FUEL_IDLE_RPM, density_15_kg_l=synthetic.DIESEL_DENSITY_15_KG_L)
    args.update(kw)
    return process_engine(t, f, u, **args)


EXACT = {"torque": {"torque_noise_nm": 0.0, "speed_jitter_rpm": 0.0},
         "friction": {"torque_noise_nm": 0.0, "speed_jitter_rpm": 0.0},
         "fuel": {"flow_noise_l_h": 0.0, "speed_jitter_rpm": 0.0}}


def test_table_is_pchip_line_by_line_as_scipy(tmp_path):
    t, _, _ = _files(tmp_path)
    res = _run(t).require()
    data = np.loadtxt(t, delimiter=",", skiprows=1)
    speeds, cmds = res.parameters["eg_rev_acc"], res.parameters["eg_tq"]
    lines = []
    for c in cmds:
        sel = data[:, 2] == c
        order = np.argsort(data[sel, 1])
        x, z = data[sel, 1][order], data[sel, 3][order]
        lines.append(PchipInterpolator(x, z)(np.clip(speeds, x[0], x[-1])))
    expected = PchipInterpolator(cmds, np.array(lines), axis=0)(cmds).T
    np.testing.assert_allclose(res.parameters["eg_tq_map"], expected, rtol=0, atol=1e-9)


def test_round_trip_reproduces_the_reference_maps_at_their_grid_points(tmp_path):
    t, f, u = _files(tmp_path, **EXACT)
    res = _run(t, f, u, zero_speed_row=True, fuel_torque_grid=PS["eg_fuel_tq"]).require()
    p = res.parameters
    rows = np.isin(p["eg_rev_acc"], PS["eg_rev_acc"])
    ref_rows = np.isin(PS["eg_rev_acc"], p["eg_rev_acc"])
    assert ref_rows.all()  # every reference speed is measured (0 r/min by the added row)
    np.testing.assert_allclose(p["eg_tq_map"][rows], PS["eg_tq_map"], atol=1e-9)
    np.testing.assert_allclose(p["eg_loss"][rows], PS["eg_loss"], atol=1e-9)
    # the sheets' exhaust-brake map is their torque map plus a per-speed offset to within 2 Nm (both maps are
    # printed rounded to whole Nm); rows 0 and 570 r/min hold no exhaust-brake torque
    np.testing.assert_allclose(p["eg_tq_exbr_map"][rows][2:], PS["eg_tq_exbr_map"][2:], atol=2.0)
    # fuel: grid points inside the measured range of each speed; volumes carry 0.0001 L resolution:
    # 0.5e-4 L over 60 s is 0.003 L/h
    fuel = p["fuel_consumption"]
    for i, n in enumerate(p["eg_fuel_rev"]):
        if n not in PS["eg_fuel_rev"] or n == synthetic.FUEL_IDLE_RPM:
            continue
        full = np.interp(n, PS["eg_rev_acc"], PS["eg_tq_map"][:, -1])
        inside = (PS["eg_fuel_tq"] > 0.06 * full) & (PS["eg_fuel_tq"] < full)
        k = int(np.flatnonzero(PS["eg_fuel_rev"] == n)[0])
        np.testing.assert_allclose(fuel[i, inside], PS["fuel_consumption"][k, inside], atol=0.003 * 1.01)


def test_round_trip_with_noise_stays_within_the_stated_noise(tmp_path):
    sigma, jitter = 0.5, 5.0  # the defaults of the examples
    t, _, _ = _files(tmp_path, seed=11)
    p = _run(t).require().parameters
    ref = PS["eg_tq_map"][1:]  # measured rows (570 .. 3400 r/min)
    got = p["eg_tq_map"][np.isin(p["eg_rev_acc"], PS["eg_rev_acc"][1:])]
    # a grid value is a measured point (noise <= 5 sigma) read back across the speed jitter, where the
    # reference (piecewise linear in speed) can change slope by at most max|d slope| over the jitter
    slopes = np.diff(PS["eg_tq_map"], axis=0) / np.diff(PS["eg_rev_acc"])[:, None]
    bound = 5 * sigma + 2 * np.abs(slopes).max() * jitter
    assert np.abs(got - ref).max() <= bound


def test_fuel_volume_correction_worked_by_hand():
    # 0.835 kg/L lies in the 787.5 .. 838.5 kg/m3 range of Table 54B: a15 = 594.5418 / 835^2
    a15 = 594.5418 / 835.0 ** 2
    assert thermal_expansion_coefficient(835.0) == pytest.approx(a15, rel=1e-12)
    expected = math.exp(-a15 * 10.0 * (1 + 0.8 * a15 * 10.0))  # 25 degC
    assert float(volume_correction_factor(25.0, 0.835)) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(0.99145, abs=5e-5)
    assert thermal_expansion_coefficient(850.0) == pytest.approx(186.9696 / 850 ** 2 + 0.4862 / 850, rel=1e-12)
    assert float(volume_correction_factor(15.0, 0.84)) == 1.0
    with pytest.raises(HdhilsError, match="in kg/L"):
        volume_correction_factor(20.0, 835.0)


def test_required_max_speed_rules_by_hand():
    n = np.array([1000.0, 1500.0, 2000.0, 2500.0, 3000.0])
    # governor: min(unloaded maximum 3200, speed where full-command torque reaches zero 3000)
    need, _ = required_max_speed_rpm(n, [500, 500, 400, 200, 0], governor=True, unloaded_max_rpm=3200)
    assert need == pytest.approx(3000.0)
    # no governor, constant torque: power peaks at 3000 and never drops 3 %, so 105 % of 3000
    need, _ = required_max_speed_rpm(n, [500.0] * 5, governor=False)
    assert need == pytest.approx(3150.0)


def test_too_few_points_and_speeds_name_the_rule(tmp_path):
    t, _, _ = _files(tmp_path)
    lines = t.read_text().splitlines()
    drop = ("1100,", "1800,", "2200,", "2600,")
    t.write_text("\n".join([lines[0]] + [ln for ln in lines[1:] if not ln.startswith(drop)]) + "\n")
    with pytest.raises(RuleFailure) as e:
        _run(t).require()
    text = str(e.value)
    assert "Ch.2 §3-5-2 (3): 80 or more torque measurements — 66 points" in text
    assert "Ch.2 §3-5-2 (3): 10 or more engine speeds — 6 speeds" in text
    assert "Ch.2 §3-5-2 (4): table of 10 or more speeds x 10 or more command values — 6 x 11" in text


def test_fuel_rules(tmp_path):
    t, f, u = _files(tmp_path)
    lines = u.read_text().splitlines()
    bad = lines[:]
    first = bad[5].split(",")
    first[1] = str(float(first[0]) + 25.0)  # 25 r/min off its set value
    first[3] = "30"  # accumulated 30 s only
    bad[5] = ",".join(first)
    u.write_text("\n".join(bad) + "\n")
    with pytest.raises(RuleFailure) as e:
        _run(t, f, u).require()
    text = str(e.value)
    assert "Ch.2 §3-7-2 (2): each speed within +-10 r/min of its set value — 1 outside" in text
    assert "Ch.2 §3-7-2 (3): each point accumulated for 40 s or more — 1 shorter" in text
    assert "fuel.csv:6" in text


def test_fuel_volume_resolution_rule(tmp_path):
    t, f, u = _files(tmp_path)
    text = u.read_text().splitlines()
    cells = text[3].split(",")
    cells[4] = f"{float(cells[4]):.2f}"
    text[3] = ",".join(cells)
    u.write_text("\n".join(text) + "\n")
    with pytest.raises(RuleFailure, match=r"fuel volume recorded to 0.0001 L — 1 coarser, first .*fuel.csv:4"):
        _run(t, f, u).require()


def test_missing_column_and_mixed_units(tmp_path):
    t, _, _ = _files(tmp_path)
    t.write_text(t.read_text().replace("torque_nm", "torque_kgfm"))
    with pytest.raises(HdhilsError, match=r"torque.csv:1: column 'torque_kgfm': unit not accepted for torque; "
                                          r"use torque_nm"):
        _run(t)
    t.write_text(t.read_text().replace("command_pct,torque_kgfm", "load,torque_kgfm"))
    with pytest.raises(HdhilsError, match=r"torque.csv:1: missing column command_pct"):
        _run(t)
    t, _, _ = _files(tmp_path)
    u = tmp_path / "fuel_mixed.csv"
    u.write_text("speed_target_rpm,speed_rpm,torque_nm,duration_s,volume_l,volume_ml\n600,600,0,60,0.1,100\n")
    with pytest.raises(HdhilsError, match=r"fuel_mixed.csv:1: mixed units: volume_l and volume_ml"):
        _run(t, None, u)


def test_transmission_readings_are_converted_to_the_engine(tmp_path):
    t, _, _ = _files(tmp_path, **EXACT)
    data = np.loadtxt(t, delimiter=",", skiprows=1)
    ratio, eff = 2.0, 0.95
    out = tmp_path / "via_gearbox.csv"
    rows = [f"{a / ratio:g},{float(b / ratio)!r},{c:g},{float(d * eff * ratio)!r}" for a, b, c, d in data]
    out.write_text("speed_target_rpm,speed_rpm,command_pct,torque_nm\n" + "\n".join(rows) + "\n")
    direct = _run(t).require().parameters["eg_tq_map"]
    geared = _run(out, gear_ratio=ratio, gear_efficiency=eff).require().parameters["eg_tq_map"]
    np.testing.assert_allclose(geared, direct, atol=1e-9)


def test_below_the_lowest_measured_torque_the_fuel_follows_its_line_worked_by_hand():
    """One speed measured at 50, 100 and 200 Nm (3, 5, 9 L/h: 0.04 L/h per Nm): at 0 Nm the line of
    the two lowest gives 3 - 0.04 x 50 = 1 L/h (the clamp held 3), at -100 Nm it would be -3: 0;
    the idle (one point) keeps its flow."""
    from hdhils.components.engine import _willans_below

    grid = np.array([-100.0, 0.0, 50.0, 100.0, 200.0])
    held = np.array([[3.0, 3.0, 3.0, 5.0, 9.0], [0.5, 0.5, 0.5, 0.5, 0.5]])
    target = np.array([1000.0, 1000.0, 1000.0, 600.0])
    torque, flow = np.array([50.0, 100.0, 200.0, 0.0]), np.array([3.0, 5.0, 9.0, 0.5])
    got = _willans_below(held, np.array([1000.0, 600.0]), grid, target, torque, flow)
    np.testing.assert_allclose(got, [[0.0, 1.0, 3.0, 5.0, 9.0], [0.5] * 5])


def test_the_fuel_map_cuts_the_fuel_of_the_motored_engine(tmp_path):
    """As Attached Sheet 1's map (a column of zeros at -160 Nm): a column at the friction curve's
    lowest torque rounded down to 10 Nm (-153.9 -> -160), fuel 0; --motored-fuel hold leaves it out."""
    t, f, u = _files(tmp_path, **EXACT)
    cut = _run(t, f, u).parameters
    assert cut["eg_fuel_tq"][0] == -160.0 and cut["eg_fuel_tq"][1] == 0.0
    assert np.all(cut["fuel_consumption"][:, 0] == 0.0)
    held = _run(t, f, u, motored_fuel="hold").parameters
    assert held["eg_fuel_tq"][0] == 0.0 and np.array_equal(held["fuel_consumption"], cut["fuel_consumption"][:, 1:])


def test_the_examples_round_trip_gives_the_embedded_vehicles_figures(tmp_path):
    """The engine maps rebuilt from examples/components as its README runs them, then fuel-economy
    --category T5: city and urban km/L within 3 % of the embedded set's (the issue's limit; measured
    6.653 and 5.355 against 6.665 and 5.389, session 16; 6.706 and 5.460 against 6.712 and 5.440
    before; before the motored column and the low-load line, 6.019
    and 4.600: the fuel map read 5 %-load flows while motored and down to 0 Nm)."""
    import json

    from conftest import ROOT
    from test_cli import hdhils

    ex = ROOT / "examples" / "components"
    vehicle = tmp_path / "vehicle.toml"
    assert hdhils("components", "engine", "--torque", ex / "engine_torque.csv", "--friction", ex / "engine_friction.csv",
                  "--fuel", ex / "engine_fuel.csv", "--idle-rpm", "600", "--density-15", "0.835", "--zero-speed-row",
                  "--merge", "parallel", "-o", vehicle).returncode == 0
    figures = {}
    for name, source in (("rebuilt", vehicle), ("embedded", "parallel")):
        hdhils("fuel-economy", source, "--category", "T5", "--json", tmp_path / f"{name}.json")
        figures[name] = json.loads((tmp_path / f"{name}.json").read_text())["modes"]
    for mode in ("city", "urban"):
        rebuilt, embedded = figures["rebuilt"][mode]["km_per_l"], figures["embedded"][mode]["km_per_l"]
        assert abs(rebuilt / embedded - 1.0) <= 0.03, (mode, rebuilt, embedded)
