"""The reference ECU's fitted constants as options (hdhils.control.ecu_constants, docs/reference_ecu.md)."""
import json

import numpy as np
import pytest

from conftest import ROOT
from hdhils.control import ecu_constants as ec
from hdhils.cycles import load_cycle
from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.sim import simulator
from test_cli import assert_user_error, hdhils


def test_every_constant_is_documented():
    text = (ROOT / "docs" / "reference_ecu.md").read_text()
    for model in ("parallel", "series"):
        for name in ec.names(reference(model)):
            assert f"`{name}`" in text, (model, name)


def test_a_constants_file_is_read_and_checked(tmp_path):
    ps = reference("parallel")
    path = tmp_path / "c.toml"
    path.write_text("shift_speeds_kmh = [18.0, 28, 38, 48]\nassist_pct = 70\n")
    given = ec.read_constants(path, ps)
    assert np.array_equal(given["shift_speeds_kmh"], [18, 28, 38, 48]) and given["assist_pct"] == 70.0
    q = ec.applied(ec.defaults(ps), given)
    assert q.assist_pct == 70.0 and q.throttle_pct == 50.0 and q.shift_speeds_kmh.dtype == np.float64
    assert ec.used(ps, given)["assist_pct"] == 70.0
    bad = {"idle_rpm = 600": "'idle_rpm' is not a constant of the parallel reference ECU",
           "assist_pct = [1, 2]": "assist_pct: expected a number >= 0",
           "throttle_pct = 120": "throttle_pct: expected 0-100 %",
           "shift_speeds_kmh = [20, 30, 40]": "shift_speeds_kmh: expected 4 increasing speeds",
           "gears = [2, 3, 4, 5, 11]": "gears: expected increasing positions of the set's shift_p",
           "soc_min_pct = 95": "soc_min_pct 95 must be below soc_max_pct 90",
           "generator_inertia = true": "'generator_inertia' is not a constant of the parallel reference ECU",
           "assist_pct = ": "expected TOML"}
    for text, words in bad.items():
        path.write_text(text + "\n")
        with pytest.raises(HdhilsError, match=words.replace("(", r"\(").replace("[", r"\[")):
            ec.read_constants(path, ps)
    series = reference("series")
    path.write_text("generator_inertia = 1\n")
    with pytest.raises(HdhilsError, match="generator_inertia: expected true or false"):
        ec.read_constants(path, series)


def test_the_constants_given_change_the_run():
    """Lower shift speeds put the parallel vehicle in a higher gear at the same speed; the series
    generator's inertia, added, changes the engine's run-up (and is no longer listed as unused)."""
    cycle = load_cycle("je05")
    t, v = cycle.time_s[:200], cycle.speed_kmh[:200]
    ps = reference("parallel")
    default = simulator("parallel")(ps, t, v)
    low = simulator("parallel")(ps, t, v, ecu_constants={"shift_speeds_kmh": np.array([10.0, 15.0, 20.0, 25.0])})
    band = lambda run: (run.channels["Speed_Out"] > 26.0) & (run.channels["Speed_Out"] < 29.0)  # noqa: E731
    fast = band(default) & band(low)  # 3rd by default (20-30 km/h), 6th above 25 km/h here (5th in a dwell)
    assert fast.sum() > 20
    assert np.all(default.channels["shift_p"][fast] == 3) and np.all(low.channels["shift_p"][fast] >= 5)  # 5: dwell
    series = reference("series")
    base = simulator("series")(series, t, v, soc_pct=50.0)
    heavy = simulator("series")(series, t, v, soc_pct=50.0, ecu_constants={"generator_inertia": True})
    assert not np.allclose(base.channels["Eng_Ne"], heavy.channels["Eng_Ne"])
    assert "generator_j_unused_kgm2" not in ec.used(series, {"generator_inertia": True})
    assert ec.used(series)["generator_j_unused_kgm2"] == series["generator_j"]


def test_the_check_and_the_figures_rest_on_the_same_constants(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("assist_pct = 40.0\n")
    out = tmp_path / "e.json"
    r = hdhils("emission-cycle", "--fitted-constants", path, "-o", tmp_path / "c.csv", "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 3 and doc["reference_ecu_constants"]["assist_pct"] == 40.0
    assert doc["reference_ecu_constants_given"] == ["assist_pct"]
    assert "with the reference ECU constants given: assist_pct" in doc["prerequisites"][0]["evidence"]
    check = tmp_path / "check.json"
    hdhils("check", "parallel", "--mode", "sils", "--shifts", "matched", "--fitted-constants", path, "--json", check)
    assert json.loads(check.read_text()) != {}
    path.write_text("assist_pct = -1\n")
    assert_user_error(hdhils("simulate", "parallel", "--cycle", "je05", "--fitted-constants", path, "-o",
                             tmp_path / "r.csv"), "c.toml: assist_pct: expected a number >= 0, found -1")
    assert not (tmp_path / "r.csv").exists()


def test_the_series_body_inertia_is_an_option_read_off_sheet_4(tmp_path):
    """body_inertia_kgm2 (issue 26 cause 8): Attached Sheet 4 accelerates as 1325.4 kgm2 (Sheet 1's
    6000 kg on Sheet 2's tyre) would, not as Sheet 2's j1 = 800: the replay's vehicle speed slope
    1.39083 -> 1.00514 with it; refused where it is not an inertia, and in the replay an ECU
    constant is refused (the replay runs no ECU)."""
    series = reference("series")
    path = tmp_path / "j.toml"
    path.write_text(f"body_inertia_kgm2 = {ec.SHEET_4_BODY_INERTIA_KGM2}\n")
    given = ec.read_constants(path, series)
    assert given == {"body_inertia_kgm2": 1325.4} and ec.used(series, given)["body_inertia_kgm2"] == 1325.4
    assert ec.used(series)["body_inertia_kgm2"] == series["j1"]
    out = tmp_path / "c.json"
    assert hdhils("check", "series", "--mode", "replay", "--fitted-constants", path, "--json", out).returncode == 3
    speed = next(i for i in json.loads(out.read_text())["items"] if i["item"] == "vehicle speed")
    assert speed["slope"] == pytest.approx(1.00514, abs=5e-5)
    for text, words in {"body_inertia_kgm2 = 0": "expected an inertia > 0 kgm2, found 0",
                        "body_inertia_kgm2 = true": "expected an inertia > 0 kgm2, found True"}.items():
        path.write_text(text + "\n")
        with pytest.raises(HdhilsError, match=words):
            ec.read_constants(path, series)
    path.write_text("gen_torque_nm = 100\n")
    assert_user_error(hdhils("check", "series", "--mode", "replay", "--fitted-constants", path),
                      "j.toml: gen_torque_nm: a reference ECU constant, and the replay runs no ECU")
