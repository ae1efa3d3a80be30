"""The fuel consumption rate procedure (Ch.3 §3): category applied to the vehicle, the initial SOC
search of §3-4 (on a stand-in simulator with a known balance), and the whole command."""
import json

import numpy as np
import pytest

from hdhils.cycles.cycle import Cycle
from hdhils.errors import HdhilsError
from hdhils.params import reference
from hdhils.procedures.categories import category_spec
from hdhils.procedures.fuel import electricity_balance_ratio
from hdhils.procedures.fuel_economy import (Mode, apply_category, intercity_standin, nominal_voltage_v,
                                            run_mode)
from hdhils.sim.parallel_sils import CHANNELS, Run
from test_cli import assert_user_error, hdhils

PS = reference("parallel")


def test_category_t5_into_the_embedded_vehicle_by_hand():
    ps, notes = apply_category(PS, category_spec("T5"), "AMT")
    w = 3543 + 4275 / 2 + 55  # Ch.1 §10-5, truck: kerb + load / 2 + 55 kg
    assert ps["ms"] == pytest.approx(w) == pytest.approx(5735.5)
    assert ps["la"] == pytest.approx(0.00513 * w + 17.6)  # mu_r W in kgf
    assert ps["lb"] == 0.0
    assert ps["lc"] == pytest.approx(0.00299 * 2.235 * 2.454 - 0.000832)  # 0.0155672 kgf/(km/h)^2
    # §10-6 (2): driven side = 7 % of the kerb mass; j1 gets it less j2 + gear_j(direct) nf^2
    assert ps["j1"] == pytest.approx((w + 0.07 * 3543) * 0.4 ** 2 - (0.4 + 0.11 * 4.9 ** 2))
    assert list(ps["tm_efficiency"]) == [0.95] * 6 + [0.98] + [0.95] * 2  # 0.98 in the direct gear (§10-4)
    assert ps["ch_time_tm_MT"] == PS["ch_time_tm_MT"]  # the ECU shifts an AMT
    assert any(n.startswith("ms: 6000 -> 5735.5") for n in notes)
    mt, _ = apply_category(PS, category_spec("T5"), "MT")
    assert mt["ch_time_tm_MT"] == 1.0  # §10-10


def test_nominal_voltage_is_the_open_voltage_at_half_charge():
    assert nominal_voltage_v(PS) == pytest.approx((280.0 + 285.0) / 2)  # SOC axis 40, 60 %


def _fake_simulate(delta_ah_of_soc):
    """A run of 100 s at 1400 r/min, 50 Nm (3 L/h on the embedded fuel map) on the reference speed."""
    def simulate(ps, t, v, grade_pct=None, soc_pct=None, progress=None):
        time = np.arange(0.0, t[-1] + 0.05, 0.1)
        ch = {name: np.zeros(time.size) for name in CHANNELS}
        ch["Ne_rpm_Out"][:] = 1400.0
        ch["Eng_Tq"][:] = 50.0
        ch["Speed_Out"][:] = ch["v_ref_kmh"][:] = np.interp(time, t, v)
        ch["shift_p"][:] = 6.0
        return Run(time, ch, 0.0, delta_ah_of_soc(soc_pct))
    return simulate


def test_soc_search_finds_the_balance_with_a_root_finder():
    t = np.arange(0.0, 101.0)
    mode = Mode("city", Cycle("c", t, np.full(t.size, 50.0), np.zeros(t.size), "test"), False)
    fuel_l = 3.0 * 100.0 / 3600.0
    kw = dict(nominal_v=282.5, density_kg_l=0.835, lower_heating_value_j_kg=43e6)
    r = run_mode(PS, mode, "AMT", simulate=_fake_simulate(lambda soc: 0.004 * (soc - 37.3)), **kw)
    assert r.balanced and abs(r.dE_over_C) < 0.003 and r.trace.passed and r.valid
    assert r.fuel_l == pytest.approx(fuel_l, rel=1e-3) and r.km_per_l == pytest.approx(100 / 72 / fuel_l, rel=1e-3)
    assert r.dE_over_C == pytest.approx(electricity_balance_ratio(r.delta_ah, 282.5, r.fuel_l))
    assert [i.initial_soc_pct for i in r.iterations][:2] == [60.0, 40.0] and len(r.iterations) <= 6
    always_out = run_mode(PS, mode, "AMT", simulate=_fake_simulate(lambda soc: 0.5), **kw)
    assert not always_out.balanced and not always_out.valid and "no initial SOC within 20-90 %" in \
        always_out.balance_failure


def test_intercity_standin_is_20_km_at_80_kmh():
    c = intercity_standin()
    assert c.distance_km == pytest.approx(20.0) and set(c.speed_kmh) == {80.0}


def test_fuel_economy_of_the_embedded_parallel_vehicle(tmp_path):
    """The main job, end to end: every criterion of Ch.3 §3-3 to §3-5 holds (figures of this version
    in the docstring of hdhils.procedures.fuel_economy and docs/fuel_economy.md), but not the
    prerequisites: hdhils's own model fails the operation check (Ch.3 §3-1), there is no
    Chapter 5 verification (§3-2) and the modes ran in SILS, not on the HILS system with the actual
    ECU (§3-3), so the verdict is not PASS and the exit code 3."""
    out, report = tmp_path / "fe.json", tmp_path / "report"
    r = hdhils("fuel-economy", "--json", out, "--report", report)
    assert r.returncode == 3, r.stdout + r.stderr
    doc = json.loads(out.read_text())
    assert doc["category"] == "T5" and doc["criteria_met"] and doc["provisional"]
    assert doc["pass"] is False and doc["valid_for_approval"] is False
    assert [(p["short"], p["status"]) for p in doc["prerequisites"]] == [("operation check", "FAIL"),
                                                                          ("HILS verification", "not shown"),
                                                                          ("HILS running", "not shown")]
    made = doc["provenance"]
    assert made["artefact"] == "fuel-economy" and made["ecu"]["kind"] == "reference" and made["valid"] is False
    assert made["parameters_sha256"] == reference("parallel").sha256() and len(made["reasons"]) == 3
    assert "0 of 8 Table 1 items pass" in doc["prerequisites"][0]["evidence"]  # matched_shifts=True, the figures'
    # Sheet 1's regeneration map gives more than it takes (tests/test_plausibility.py): said beside the figures
    assert len(doc["warnings"]) == 1 and doc["warnings"][0].startswith("motor_tq_reduction / motor_elepower_reduction")
    assert "hdhils: warning: motor_tq_reduction" in r.stderr and "warning: the set has 1 map(s)" in r.stdout
    assert "'--shifts sheet', the default): 0 of 8 Table 1 items pass" in doc["prerequisites"][0]["evidence"]
    for name, m in doc["modes"].items():
        assert m["valid"] and abs(m["dE_over_C"]) < 0.003, name
        assert m["speed_cumulative_s"] <= 2.0 and m["speed_longest_s"] <= 1.0
        assert 20.0 <= m["initial_soc_pct"] <= 90.0
    assert doc["modes"]["city"]["distance_km"] == pytest.approx(13.89, abs=0.02)
    assert doc["modes"]["intercity"]["distance_km"] == pytest.approx(20.0, abs=0.01)
    # km/L of this version, two-sided (was a floor, 6.61 / 7.42): 6.665 city and 7.566 intercity since
    # the reference ECU's motor levels in % and the driveline at rest of session 16 (6.712 and 7.574 since the
    # driver's tuning of session 6); rel 1e-3 is far above the run's reproducibility (bit-identical
    # here) and leaves room for another machine's libm, far below any change of the model
    assert doc["modes"]["city"]["km_per_l"] == pytest.approx(6.665, rel=1e-3)
    assert doc["modes"]["intercity"]["km_per_l"] == pytest.approx(7.566, rel=1e-3)
    e_u, e_h = doc["modes"]["city"]["km_per_l"], doc["modes"]["intercity"]["km_per_l"]
    assert doc["combined_km_per_l"] == pytest.approx(1 / (0.9 / e_u + 0.1 / e_h))
    assert "provisional" in r.stdout and "overall: PASS" not in r.stdout
    assert ("overall: NOT VALID FOR APPROVAL (Ch.3 §3-3 to §3-5 met; not met: operation check FAIL, HILS "
            "verification not shown, HILS running not shown)") in r.stdout
    html = (report / "index.html").read_text()
    assert "Ch.3 §3-4" in html and "Ch.3 §3-1" in html and html.count("data:image/png") == 4
    assert html.count("<figcaption>Figure ") == 4
    assert "<figcaption>Figure 1: the city mode&#x27;s simulated speed" in html
    assert "NOT VALID FOR APPROVAL" in html and ">PASS<" not in html
    assert f"the parameter set's content <code>sha256 {reference('parallel').sha256()}" in html  # as params show
    assert "WARNING, the km/L rest on a physically impossible map" in html
    assert "The reference ECU&#x27;s constants not from the vehicle&#x27;s set" in html
    assert doc["reference_ecu_constants"]["shift_speeds_kmh"] == [20.0, 30.0, 40.0, 50.0]
    manifest = json.loads((report / "manifest.json").read_text())
    assert manifest["pass"] is False and manifest["verdict"].startswith("NOT VALID FOR APPROVAL")
    assert manifest["provenance"]["artefact"] == "fuel-economy"


def test_fuel_economy_bad_input(tmp_path):
    report = tmp_path / "report"
    assert_user_error(hdhils("fuel-economy", "--category", "T99", "--report", report), "unknown category 'T99'")
    assert_user_error(hdhils("fuel-economy", "series", "--transmission", "AMT", "--report", report),
                      "a series HEV has no transmission")
    bad = tmp_path / "intercity.csv"
    bad.write_text("time_s,speed_kmh\n0,80\n1,-3\n")
    assert_user_error(hdhils("fuel-economy", "--intercity", bad, "--report", report), "negative speed")
    bad.write_text("time_s,speed_kmh\n0,80\n1,500\n")  # gave intercity inf km/L and a combined figure
    assert_user_error(hdhils("fuel-economy", "--intercity", bad, "--report", report),
                      "intercity.csv:3: speed 500 km/h; expected a heavy-duty vehicle's trace, at most 150 km/h")
    from importlib import resources
    user_file = resources.files("hdhils.params.data") / "parallel.toml"
    assert_user_error(hdhils("fuel-economy", user_file, "--report", report), "give the vehicle's fuel-economy category")
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(user_file.read_text().replace('model = "parallel"', 'model = "mild-hybrid"', 1))
    assert_user_error(hdhils("fuel-economy", wrong, "--category", "T5", "--report", report),
                      "wrong.toml:3: meta.model: expected one of 'parallel', 'series', found 'mild-hybrid'")
    assert_user_error(hdhils("fuel-economy", "--jobs", "0", "--report", report), "--jobs: expected a whole number >= 1")
    assert not report.exists()


def test_no_combined_figure_of_a_mode_that_is_not_valid():
    """Ch.3 §3-5's combined figure only of valid modes: one of a mode the vehicle did not run (a
    trace not followed, no finite km/L) is none, said with the mode."""
    from types import SimpleNamespace

    from hdhils.report.fuel_economy import combined_text

    modes = {"city": SimpleNamespace(valid=True), "intercity": SimpleNamespace(valid=False)}
    assert combined_text(SimpleNamespace(combined_km_per_l=float("nan"), modes=modes, provisional=False)) == \
        "none: the intercity mode not valid"
    assert combined_text(SimpleNamespace(combined_km_per_l=6.8, modes=modes, provisional=True)) == \
        "6.800 km/L (provisional)"


def test_fuel_economy_series_route_bus_end_to_end(tmp_path):
    out, report = tmp_path / "fe.json", tmp_path / "report"
    r = hdhils("fuel-economy", "series", "--json", out, "--report", report)
    assert r.returncode == 3, r.stdout + r.stderr  # the criteria hold; the prerequisites do not (as parallel)
    doc = json.loads(out.read_text())
    assert doc["criteria_met"] and not doc["pass"] and doc["prerequisites"][0]["status"] == "FAIL"
    assert doc["category"] == "BR5" and doc["transmission"] == "none" and doc["intercity_ratio_pct"] == 0
    assert set(doc["modes"]) == {"city", "urban"} and doc["provisional"] is False  # no intercity mode at 0 %
    city = doc["modes"]["city"]
    assert abs(city["dE_over_C"]) < 0.003 and city["valid"]
    assert doc["combined_km_per_l"] == city["km_per_l"]
    # JE05 above 61 km/h: Sheet 2's motor stops at 13000 r/min; the time below the band there is
    # the accelerator-fully-depressed case of Ch.3 §3-3, reported and not counted
    assert city["speed_below_band_exempt_s"] > 150.0 and city["speed_cumulative_s"] <= 2.0
    assert "intercity mode not run" in r.stdout
    # the exemption said with its cost: JE05's 13.892 km (its speed trace) are not all run
    assert f"it covers {city['distance_km']:.3f} km of the mode's 13.892 km" in r.stdout
    assert (report / "index.html").read_text().count("data:image/png") == 3


def test_modes_run_in_processes_give_the_results_of_a_run_one_after_another():
    from hdhils.procedures.fuel_economy import _run_modes

    modes = []
    for name, length in (("urban", 61.0), ("city", 121.0), ("intercity", 81.0)):
        t = np.arange(0.0, length)
        modes.append(Mode(name, Cycle(name, t, np.full(t.size, 40.0), np.zeros(t.size), "test"), False))
    settings = dict(simulate=_fake_simulate(lambda soc: 0.004 * (soc - 37.3)), nominal_v=282.5, density_kg_l=0.835,
                    lower_heating_value_j_kg=43e6)
    seen = []
    one_by_one = _run_modes(PS, modes, "AMT", settings, {}, None, 1)
    side_by_side = _run_modes(PS, modes, "AMT", settings, {}, lambda *item: seen.append(item), 2)
    assert list(side_by_side) == ["urban", "city", "intercity"]  # the order of the modes, not of completion
    for name, r in one_by_one.items():
        s = side_by_side[name]
        assert (s.km_per_l, s.initial_soc_pct, s.dE_over_C, len(s.iterations)) == \
            (r.km_per_l, r.initial_soc_pct, r.dE_over_C, len(r.iterations))


def test_intercity_file_against_distance(tmp_path):
    from hdhils.cycles import load_cycle

    path = tmp_path / "intercity_d.csv"
    # 1 km at 60 km/h (60 s), then 1 km rising linearly to 90 km/h (mean 75 km/h: 48 s) up a 2 % grade
    path.write_text("distance_m,speed_kmh,grade_pct\n0,60,0\n1000,60,0\n2000,90,2\n")
    c = load_cycle(path)
    assert c.duration_s == pytest.approx(108.0, abs=1.0) and c.time_s[1] - c.time_s[0] == 1.0
    assert c.distance_km == pytest.approx(2.0, rel=2e-3)
    assert c.speed_kmh[30] == pytest.approx(60.0) and c.grade_pct[30] == 0.0 and c.grade_pct[-1] > 1.9
    path.write_text("distance_m,speed_kmh\n0,60\n500,0\n")
    with pytest.raises(HdhilsError, match=r"intercity_d.csv:3: speed 0 km/h; a distance-based mode needs"):
        load_cycle(path)
    path.write_text("distance_m,speed_kmh\n0,60\n0,60\n")
    with pytest.raises(HdhilsError, match=r"intercity_d.csv:3: distance 0 m does not follow 0 m"):
        load_cycle(path)


def test_an_operation_check_counts_only_on_its_provenance(tmp_path):
    """--operation-check FILE (Ch.3 §3-1): a copy of Attached Sheet 3's own columns (it would pass
    Table 1) carries no provenance and shows nothing; the check JSON of hdhils's model (the same
    model, the SILS reference parameters and ECU) shows its FAIL; that JSON edited to pass, or made
    by a replay, shows nothing; the same record sealed as hdhils writes it with pass true shows
    PASS (the positive control of the rule). The file is listed among the report's inputs."""
    from hdhils import provenance
    from hdhils.procedures import prerequisites
    from hdhils.procedures.operation_check import ITEMS
    from hdhils.procedures.reference_results import TIME, reference_results

    ref = reference_results("parallel")
    copy = tmp_path / "sheet3_copy.csv"
    cols = list(ITEMS["parallel"].values())
    copy.write_text(f"{TIME}," + ",".join(cols) + "\n" + "".join(
        f"{t:.1f}," + ",".join(f"{ref[c][k]:.10g}" for c in cols) + "\n" for k, t in enumerate(ref.time_s)))
    shown = prerequisites.operation_check("parallel", copy)
    assert shown.status == "not shown" and "carries no provenance" in shown.evidence
    sils = tmp_path / "sils.json"
    assert hdhils("check", "parallel", "--mode", "sils", "--json", sils).returncode == 3
    failed = prerequisites.operation_check("parallel", sils)
    assert failed.status == "FAIL" and "0 of 8 Table 1 items pass" in failed.evidence, failed.evidence
    doc = json.loads(sils.read_text())
    forged = tmp_path / "forged.json"
    forged.write_text(json.dumps({**doc, "pass": True}))
    assert "not what hdhils wrote" in prerequisites.operation_check("parallel", forged).evidence
    replayed = tmp_path / "replay.json"
    hdhils("check", "parallel", "--mode", "replay", "--json", replayed)
    assert "not the reference ECU model" in prerequisites.operation_check("parallel", replayed).evidence
    series = tmp_path / "series.json"  # a check of the other model
    series.write_text(json.dumps(provenance.with_json(doc, {**doc["provenance"],
                                                           "model": provenance.model_identity("series")})))
    assert "is not the one behind these figures" in prerequisites.operation_check("parallel", series).evidence
    passing = tmp_path / "passing.json"
    body = {k: v for k, v in doc.items() if k != "provenance"}
    body.update(items=[{**i, "pass": True} for i in body["items"]], **{"pass": True})
    passing.write_text(json.dumps(provenance.with_json(body, doc["provenance"])))
    assert prerequisites.operation_check("parallel", passing).status == "pass"
    out, report = tmp_path / "fe.json", tmp_path / "report"
    r = hdhils("fuel-economy", "--operation-check", copy, "--json", out, "--report", report)
    doc = json.loads(out.read_text())
    assert r.returncode == 3 and doc["prerequisites"][0]["status"] == "not shown"
    assert "not met: operation check not shown, HILS verification not shown" in r.stdout
    assert str(copy) in json.loads((report / "manifest.json").read_text())["inputs"]
    assert_user_error(hdhils("fuel-economy", "--operation-check", tmp_path / "none.csv"), "none.csv: cannot read")


def test_every_stand_in_is_named_with_how_to_give_the_real_thing():
    from types import SimpleNamespace

    from hdhils.procedures.fuel_economy import stand_ins

    official = {"city": SimpleNamespace(provisional=False), "intercity": SimpleNamespace(provisional=False)}
    standin = {"city": SimpleNamespace(provisional=False), "intercity": SimpleNamespace(provisional=True)}
    t5, tt1 = category_spec("T5"), category_spec("TT1")
    assert stand_ins(official, t5, "AMT", False, None) == []
    assert stand_ins(standin, t5, "AMT", False, None) == [
        "intercity mode: the stand-in (80 km/h, level road, 900 s), not the official table; give --intercity FILE"]
    (mt,) = stand_ins(official, t5, "MT", False, None)
    assert mt.startswith("gear positions of every mode: hdhils's full-load strategy") and "--shift-schedule" in mt
    (mt_file,) = stand_ins(official, t5, "MT", True, None)
    assert mt_file.startswith("gear positions of the intercity mode")  # a file covers city and urban only
    assert tt1.width_assumed and tt1.width_m == 2.490 and not category_spec("TT1", width_m=2.5).width_assumed
    assert stand_ins(official, tt1, "AMT", False, None) == [
        "width 2.49 m assumed (Ch.3 Attached Sheet 1 Table 2 prints no tractor width); give --width-m"]


def test_the_reference_ecus_fitted_constants_are_listed():
    from hdhils.control import ecu_parallel, ecu_series
    from hdhils.control.ecu_constants import used as fitted_constants

    parallel = fitted_constants(reference("parallel"))
    assert parallel["throttle_pct"] == ecu_parallel.THROTTLE_PCT == 50.0  # Attached Sheet 3's 50 %
    assert (parallel["soc_min_pct"], parallel["soc_max_pct"]) == ecu_parallel.SOC_WINDOW_PCT
    assert "idle_rpm" not in parallel and "shift_open_s" not in parallel  # from the set: not fitted
    series = fitted_constants(reference("series"))
    assert series["generation_rpm"] == ecu_series.GENERATION_RPM and series["gen_torque_nm"] == 120.0
    assert series["generator_j_unused_kgm2"] == reference("series")["generator_j"]  # said, not silently unused
