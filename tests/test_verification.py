"""HILS verification against the actual vehicle (Ch.5): ``hdhils verify`` on the example vehicle
test, on records whose verdicts are known, and on bad input."""
import json

import numpy as np
import pytest

from conftest import ROOT
from hdhils import provenance
from hdhils.csvio import columns_csv
from hdhils.fileio import write_files_atomically
from hdhils.params import reference
from hdhils.procedures import verification as vf
from hdhils.records import read_record
from test_cli import assert_user_error, hdhils

EXAMPLE = ROOT / "examples" / "verification"
ONE_HEAP, FULL = EXAMPLE / "one_heap.csv", EXAMPLE / "full.csv"


def hil_run(ecu="can", valid=True, mode="real time", ps=None):
    """The provenance ``hdhils hil`` gives a run (:mod:`hdhils.provenance`): by default a valid
    real-time run of the embedded parallel set against an actual ECU over CAN."""
    ps = ps or reference("parallel")
    return provenance.record("hil-run", command="hdhils hil --can-interface socketcan --channel can0 ...",
                             model=provenance.model_identity(ps.model), ecu=provenance.ecu(ecu, bus="socketcan can0"),
                             ps=ps, valid=valid, reasons=[] if valid else ["overruns: 8 (limit 0)"], mode=mode)


def as_hils(path, out, model="parallel", torque_scale=1.0, shift_s=0.0, stride=1, from_zero=False, made="hil"):
    """A measured record written as a HILS run in hdhils simulate's names (the record read at
    t - ``shift_s``: a HILS that leads the record by that), every ``stride``-th sample; its clock
    from 0 s with ``from_zero``; with the provenance ``made`` ("hil": :func:`hil_run`'s; None: none,
    a table of one's own)."""
    r = read_record(path)
    t = r.time_s[::stride]
    columns = {theirs: np.interp(t + shift_s, r.time_s, r.columns[ours])
               for ours, theirs in vf.HILS_NAMES[model].items()}
    columns[vf.HILS_NAMES[model]["engine_torque_nm"]] *= torque_scale
    t = t - t[0] if from_zero else t
    if made is None:
        out.write_text(columns_csv("time_s", t, columns, ".3f"))
    else:
        write_files_atomically(provenance.columns_files(out, t, columns, hil_run() if made == "hil" else made))
    return out


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    folder = tmp_path_factory.mktemp("verify")
    out, report = folder / "v.json", folder / "report"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--max-lag-s", "0.5", "--json", out,
               "--report", report)
    return r, json.loads(out.read_text()), report


def test_the_example_meets_the_criteria_but_hdhils_model_is_not_a_hils(example):
    """The example vehicle (the embedded set with 5 Nm more accessory load, a 0.2 s sensor lag and
    noise) against hdhils's own runs: every criterion of §6-1 and §6-2 holds, the lag is found;
    the HILS side is hdhils's SILS model, so the verdict is not PASS."""
    r, doc, report = example
    assert r.returncode == 3, r.stderr
    assert ("overall: NOT VALID FOR APPROVAL (Ch.5 §6-1, §6-2 met; not met: HILS side not shown, further "
            "verification not shown)") in r.stdout
    assert doc["criteria_met"] is True and doc["pass"] is False
    assert doc["one_heap"]["lag_s"] == pytest.approx(0.2) and doc["one_heap"]["pass"] is True
    # the lag moved the items: their r² at lag 0 beside, in the JSON and the text
    assert doc["one_heap"]["items_at_zero_lag"]["motor_torque"]["r2"] < 0.88 < doc["one_heap"]["items"][
        "motor_torque"]["r2"]
    assert "lag +0.2 s found (--max-lag-s" in r.stdout and "(at lag 0: " in r.stdout
    assert doc["full"]["items_at_zero_lag"] is None or doc["full"]["lag_s"] != 0.0
    assert set(doc["one_heap"]["items"]) == {"vehicle_speed", "engine_speed", "motor_torque", "motor_output",
                                             "engine_torque", "engine_output", "storage_output"}
    assert all(i["r2"] > 0.95 for i in doc["one_heap"]["items"].values())
    full = doc["full"]
    assert full["items"]["vehicle_speed"]["r2"] > 0.999 and full["items"]["engine_torque"]["judged"] is False
    assert 0.97 <= full["work_ratio"] and full["fe_ratio"] <= 1.03 and full["balance"] < 0.003
    assert full["fe_ratio"] == pytest.approx(full["fe_hils_km_per_l"] / full["fe_vehicle_km_per_l"])
    manifest = json.loads((report / "manifest.json").read_text())
    assert manifest["criteria_met"] is True and str(FULL) in manifest["inputs"]
    page = (report / "index.html").read_text()
    assert "Ch.5 §6-2-3" in page
    # the warning stderr gives (Sheet 1's regeneration map, tests/test_plausibility.py) on the page too
    assert "WARNING, the figures rest on a physically impossible map: motor_tq_reduction" in page


def test_for_the_emission_test_the_engine_torque_is_judged(tmp_path):
    out = tmp_path / "e.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--purpose", "emission", "--reference-speed",
               "measured", "--json", out)
    doc = json.loads(out.read_text())
    torque = doc["full"]["items"]["engine_torque"]
    assert torque["judged"] is True and torque["r2"] < 0.88  # the driver model on a lagged, noisy speed
    assert r.returncode == 3 and "overall: FAIL" in r.stdout and doc["full"]["pass"] is False


def test_a_hils_that_is_the_record_itself_passes(tmp_path):
    """Given HILS runs equal to the records (§6: r² 1, ratios 1, no lag): PASS, exit 0. The one
    heap's run starts at 0 s, its record at JE05's 1 s: placed on the record's clock."""
    one, full = as_hils(ONE_HEAP, tmp_path / "h1.csv", from_zero=True), as_hils(FULL, tmp_path / "h2.csv")
    out = tmp_path / "same.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", full,
               "--purpose", "emission", "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 0 and "overall: PASS" in r.stdout, r.stdout + r.stderr
    assert all(i["r2"] == pytest.approx(1.0, abs=1e-6) for c in ("one_heap", "full") for i in doc[c]["items"].values())
    assert doc["full"]["work_ratio"] == pytest.approx(1.0, abs=1e-4) and doc["full"]["balance"] < 1e-5
    assert doc["one_heap"]["lag_s"] == 0.0 and doc["prerequisites"][0]["status"] == "pass"


def test_known_scale_and_lag_give_the_known_verdict(tmp_path):
    """A HILS whose engine torque is 0.9 of the vehicle's: W ratio 0.9 < 0.97 fails, r² unchanged;
    a HILS that leads the record by 0.6 s: the lag is found."""
    one = as_hils(ONE_HEAP, tmp_path / "h1.csv", shift_s=0.6)
    full = as_hils(FULL, tmp_path / "h2.csv", torque_scale=0.9)
    out = tmp_path / "k.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", full,
               "--max-lag-s", "2", "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 3 and doc["full"]["work_ratio_pass"] is False
    assert doc["full"]["work_ratio"] == pytest.approx(0.9, abs=0.005)
    assert doc["full"]["items"]["engine_torque"]["r2"] == pytest.approx(1.0, abs=1e-6)
    assert doc["one_heap"]["lag_s"] == pytest.approx(0.6) and doc["one_heap"]["pass"] is True


def test_omitting_the_gear_changes(tmp_path):
    out = tmp_path / "o.json"
    hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--omit-shifts", "--json", out)
    doc = json.loads(out.read_text())
    assert doc["one_heap"]["omitted_points"] > 50 and doc["full"]["omitted_points"] > 500


def test_engine_torque_from_the_map_when_not_measured(tmp_path):
    """§6-2-2 (1): without engine_torque_nm, the torque map at the measured speed and command."""
    ps = reference("parallel")
    r = read_record(ONE_HEAP)
    columns = {k: v for k, v in r.columns.items() if k != "engine_torque_nm"}
    columns["engine_command_pct"] = np.full(r.time_s.size, 50.0)
    path = tmp_path / "cmd.csv"
    path.write_text(columns_csv("time_s", r.time_s, columns, ".2f"))
    side = vf.read_measured(path, ps)
    from hdhils.maps import Table

    expected = Table.from_parameters(ps, "eg_tq_map")(columns["engine_speed_rpm"], columns["engine_command_pct"])
    assert np.array_equal(side.columns["engine_torque_nm"], expected)
    assert "§6-2-2 (1)" in side.notes[0]


def _record(tmp_path, drop=(), extra=None, stride=1, until=None, name="m.csv"):
    r = read_record(ONE_HEAP)
    keep = slice(None, until, stride)
    columns = {k: v[keep] for k, v in r.columns.items() if k not in drop}
    columns.update({k: v[keep] for k, v in (extra or {}).items()})
    path = tmp_path / name
    path.write_text(columns_csv("time_s", r.time_s[keep], columns, ".2f"))
    return path


@pytest.mark.parametrize("case", ["missing", "period", "short", "gear", "series gear", "one hils", "channels"])
def test_bad_input_is_one_line_exit_1_and_nothing_written(tmp_path, case):
    n = read_record(ONE_HEAP).time_s.size
    model, full = [], FULL
    if case == "missing":
        one, words = _record(tmp_path, drop=("motor_torque_nm",)), ("m.csv:1: no motor_torque_nm column",)
    elif case == "period":
        one, words = _record(tmp_path, stride=15), ("sampled every 0.3 s; expected 0.2 s or less (Ch.5 §4-3)",)
    elif case == "short":
        one, words = _record(tmp_path, until=3000), ("m.csv: the record covers 1-60.98 s; expected the one heap",)
    elif case == "gear":
        gear = read_record(ONE_HEAP).columns["gear"].copy()
        gear[7] = 11.0
        one = _record(tmp_path, extra={"gear": gear})
        words = ("m.csv:9: column 'gear': gear 11 is not one of the vehicle's",)
    elif case == "series gear":
        model, one, words = ["series"], ONE_HEAP, ("one_heap.csv:1: column 'gear': a series HEV has no gears",)
    elif case == "one hils":
        one = ONE_HEAP
        words = ("--hils-one-heap and --hils-full: give both",)
        full = FULL
        model = ["--hils-full", as_hils(FULL, tmp_path / "h2.csv", stride=10)]
    else:
        one, words = ONE_HEAP, ("--channels: expected NAME=COLUMN with NAME one of time_s",)
        model = ["--channels", "rpm=Ne"]
    assert n > 0
    out, report = tmp_path / "never.json", tmp_path / "never"
    result = hdhils("verify", *model, "--one-heap", one, "--full", full, "--json", out, "--report", report)
    assert_user_error(result, *words)
    assert not out.exists() and not report.exists()


def test_a_record_that_is_the_models_own_run_verifies_with_r2_near_1(tmp_path):
    """The series model's own runs as the vehicle test (pedals from its driver's demand, 50 Hz for
    the one heap, 5 Hz for the entire JE05, which the driver model follows on JE05's own speed):
    every r² above 0.9999 but the one heap's engine torque and output, 0.99953 (on the record's
    50 Hz samples, where the engine's start steps show; above 0.9999 on the HILS side's 10 Hz
    samples, the grid before); the entire JE05's engine torque 1.0 on the record's 5 Hz samples
    (0.9972 with the record read between them at the HILS side's 10 Hz); the ratios within 0.2 %.
    (On the 5 Hz measured speed the driver's demand differs a little and the engine starts at
    other times: engine speed r² 0.989.)"""
    from hdhils.cycles import load_cycle
    from hdhils.sim import pedal_scales_n, simulator

    ps = reference("series")
    je05 = load_cycle("je05")
    paths = {}
    for name, keep, rate in (("one", (je05.time_s >= 1) & (je05.time_s <= 121), 50.0), ("full", je05.time_s >= 0, 5.0)):
        t, v = je05.time_s[keep], je05.speed_kmh[keep]
        run = simulator("series")(ps, t - t[0], v, log_rate_hz=rate)
        full_drive_n, full_brake_n = pedal_scales_n(ps)
        force = run.channels["driver_force_N"]
        columns = {ours: run.channels[theirs] for ours, theirs in vf.HILS_NAMES["series"].items()}
        columns.update(accelerator_pct=np.clip(force / full_drive_n * 100, 0, 100) + 0.0,
                       brake_pct=np.clip(-force / full_brake_n * 100, 0, 100) + 0.0)
        paths[name] = tmp_path / f"{name}.csv"
        paths[name].write_text(columns_csv("time_s", run.time_s + t[0], columns, ".2f"))
    result = vf.verify(ps, vf.read_measured(paths["one"], ps), vf.read_measured(paths["full"], ps), purpose="emission",
                       reference_speed="je05")
    doc = result.to_json()
    r2 = {(c, k): i["r2"] for c in ("one_heap", "full") for k, i in doc[c]["items"].items()}
    assert r2.pop(("one_heap", "engine_torque")) > 0.999 and r2.pop(("one_heap", "engine_output")) > 0.999, r2
    assert all(v > 0.9999 for v in r2.values()), r2
    # the ratios: trapezoids over 10 Hz (HILS) and 5 Hz (record) samples of the same run, 0.1 % apart
    assert doc["full"]["work_ratio"] == pytest.approx(1.0, abs=2e-3) and doc["full"]["fe_ratio"] == pytest.approx(
        1.0, abs=1e-3)
    assert doc["one_heap"]["lag_s"] == 0.0 and result.criteria_met and not result.passed  # the HILS side: hdhils's


def test_a_verification_shows_the_prerequisite_of_chapters_3_and_4(tmp_path, example):
    """Ch.3 §3-2, Ch.4 §8-1-2 by the JSON of hdhils verify: PASS only from a passed verification
    of this vehicle's set whose HILS side was valid real-time runs with an actual ECU, for the
    emission test only with --purpose emission (§6-2-4)."""
    from hdhils.procedures.prerequisites import hils_verification

    ps = reference("parallel")
    one, full = as_hils(ONE_HEAP, tmp_path / "h1.csv"), as_hils(FULL, tmp_path / "h2.csv")
    docs = {}
    for purpose in ("fuel", "emission"):
        docs[purpose] = tmp_path / f"{purpose}.json"
        hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", full,
               "--purpose", purpose, "--json", docs[purpose])
    made = json.loads(docs["fuel"].read_text())["provenance"]
    assert made["artefact"] == "verification" and made["upstream"]["hils_full"]["ecu"]["kind"] == "can"
    assert made["inputs"][str(full)] == provenance.file_sha256(full)
    fuel = hils_verification(verification_file=docs["fuel"], ps=ps)  # Ch.5 §7's further verification: not shown
    assert fuel.status == "not shown" and "further verification not shown" in fuel.evidence, fuel.evidence
    assert hils_verification(verification_file=docs["emission"], ps=ps).status == "pass"
    assert hils_verification("Ch.4 §8-1-2", docs["emission"], ps, "emission").status == "pass"
    shown = hils_verification("Ch.4 §8-1-2", docs["fuel"], ps, "emission")
    assert shown.status == "not shown" and "--purpose emission" in shown.evidence
    _, _, report = example  # the criteria met on hdhils's own runs: not shown
    own = tmp_path / "own.json"
    hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--max-lag-s", "0.5", "--json", own)
    assert hils_verification(verification_file=own, ps=ps).status == "not shown"
    low = tmp_path / "low.json"
    hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full",
           as_hils(FULL, tmp_path / "h3.csv", torque_scale=0.9), "--purpose", "emission", "--json", low)
    assert hils_verification(verification_file=low, ps=ps).status == "FAIL"
    other = hils_verification(verification_file=docs["fuel"], ps=reference("series"))  # another vehicle's set
    assert other.status == "not shown" and "a verification of another parameter set" in other.evidence
    handwritten = tmp_path / "other.json"
    handwritten.write_text(json.dumps({k: v for k, v in json.loads(docs["fuel"].read_text()).items()
                                       if k != "provenance"}))
    shown = hils_verification(verification_file=handwritten, ps=ps)
    assert shown.status == "not shown" and "carries no hdhils provenance" in shown.evidence
    edited = tmp_path / "edited.json"
    doc = json.loads(low.read_text())
    edited.write_text(json.dumps({**doc, "criteria_met": True, "pass": True}))
    assert hils_verification("Ch.4 §8-1-2", docs["fuel"], ps, "emission").status == "not shown"
    assert "not what hdhils wrote" in hils_verification(verification_file=edited, ps=ps).evidence


def test_the_hils_side_counts_only_as_a_valid_real_time_run_with_an_actual_ecu(tmp_path):
    """Ch.5 §5-1: a table of one's own, a run of hdhils simulate (the reference ECU model), an
    emulator's, a lock-step's, an INVALID run's or another set's run meet the criteria as the
    record itself, but the HILS side is "not shown", each with its reason; `hdhils convert` of a
    valid run keeps its provenance."""
    cases = {"own table": (None, "carries no provenance"),
             "simulate": (provenance.record("run", command="hdhils simulate parallel --cycle je05 -o run.csv",
                                            model=provenance.model_identity("parallel"),
                                            ecu=provenance.ecu("reference"), ps=reference("parallel")),
                          "not by hdhils hil"),
             "emulator": (hil_run(ecu="emulator"), "not an actual ECU over CAN"),
             "lock-step": (hil_run(mode="lock-step"), "not in real time"),
             "invalid": (hil_run(valid=False), "the run was INVALID (overruns: 8 (limit 0))"),
             "other set": (hil_run(ps=_heavier()), "of another parameter set")}
    one = as_hils(ONE_HEAP, tmp_path / "h1.csv")
    for name, (made, reason) in cases.items():
        full = as_hils(FULL, tmp_path / f"{name}.csv", made=made)
        out = tmp_path / f"{name}.json"
        r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", full,
                   "--json", out)
        doc = json.loads(out.read_text())
        side = doc["prerequisites"][0]
        assert r.returncode == 3 and doc["criteria_met"] and side["status"] == "not shown", name
        assert side["evidence"].startswith("full: ") and reason in side["evidence"], (name, side["evidence"])
    valid = tmp_path / "valid.mf4"
    write_files_atomically(provenance.columns_files(valid, *_columns(FULL), hil_run()))
    converted = tmp_path / "valid.csv"
    assert hdhils("convert", valid, "-o", converted).returncode == 0
    out = tmp_path / "converted.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", converted,
               "--purpose", "emission", "--json", out)
    assert r.returncode == 0 and json.loads(out.read_text())["prerequisites"][0]["status"] == "pass", r.stdout


def _heavier():
    from hdhils.params.paramset import ParameterSet

    ps = reference("parallel")
    return ParameterSet(ps.model, {**dict(ps.items()), "ms": 9000.0}, "the embedded set, 9000 kg")


def _columns(path):
    r = read_record(path)
    return r.time_s, {theirs: r.columns[ours] for ours, theirs in vf.HILS_NAMES["parallel"].items()}

def test_a_gear_mismatch_fails_the_one_heap(tmp_path):
    """The one heap's record with every gear one position up (6th the highest): hdhils's HILS side,
    driven in those gears by the same pedals, no longer matches the vehicle: engine speed r² 0.82,
    motor torque 0.39 (this version), the one heap fails; vehicle speed still follows (0.99)."""
    r = read_record(ONE_HEAP)
    columns = dict(r.columns, gear=np.minimum(r.columns["gear"] + 1, 6))
    wrong = tmp_path / "wrong_gears.csv"
    wrong.write_text(columns_csv("time_s", r.time_s, columns, ".2f"))
    out = tmp_path / "g.json"
    assert hdhils("verify", "--one-heap", wrong, "--full", FULL, "--json", out).returncode == 3
    items = json.loads(out.read_text())["one_heap"]["items"]
    assert items["vehicle_speed"]["pass"] and not items["engine_speed"]["pass"]
    assert not items["motor_torque"]["pass"] and not items["storage_output"]["pass"]


def test_balance_and_positive_work_by_hand():
    """§6-2-3: dE = dAh x V_nominal x 3600 J, dAh the integral of the current; 100 A for 36 s is
    1 Ah, at 282.5 V 1017000 J. §6-2-1's positive engine work: 62.83 kW for 36 s, negative power
    not counted: 0.6283 kWh."""
    t = np.arange(0.0, 72.1, 0.1)
    first = t <= 36.0
    side = vf.Side("hand", t, {"ress_current_a": np.where(first, 100.0, 0.0),
                               "engine_speed_rpm": np.full(t.size, 1200.0),
                               "engine_torque_nm": np.where(first, 500.0, -100.0)})
    # the step at 36 s is integrated by trapezoids: half of the 0.1 s after it counts
    assert vf.delta_e_j(side, 282.5) == pytest.approx((1.0 + 100 * 0.05 / 3600) * 282.5 * 3600, rel=1e-9)
    p = 2 * np.pi * 500 * 1200 / 60000
    assert vf.positive_work_kwh(side) == pytest.approx(p * (36.0 + 0.05) / 3600, rel=1e-9)


def test_no_lag_is_searched_unless_asked(tmp_path):
    """Ch.5 is silent on a time correction: by default none (the example's 0.2 s sensor lag then
    fails the one heap's torques), and an item reported but not judged is printed "reported", not
    "pass"."""
    out = tmp_path / "d.json"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--json", out)
    doc = json.loads(out.read_text())
    assert doc["one_heap"]["lag_s"] == 0.0 and doc["one_heap"]["items_at_zero_lag"] is None
    assert doc["one_heap"]["items"]["motor_torque"]["r2"] < 0.88 and r.returncode == 3 and "overall: FAIL" in r.stdout
    assert "no lag searched (--max-lag-s S to search one)" in r.stdout
    line = next(t for t in r.stdout.splitlines() if "entire JE05: engine torque" in t)
    assert line.split()[0] == "reported" and doc["full"]["items"]["engine_torque"]["pass"] is None


def test_the_figures_do_not_depend_on_the_hils_log_rate(tmp_path):
    """The grid is the record's own samples: a HILS run logged at 5 times the record's rate and the
    same run at the record's rate give the same r² (here to 1e-9); the lag stays that of the run."""
    r = read_record(FULL)
    step = float(np.median(np.diff(r.time_s)))
    docs = []
    for name, factor in (("fast", 5), ("slow", 1)):
        t = np.arange(r.time_s[0], r.time_s[-1] + 1e-9, step / factor)
        columns = {theirs: np.interp(t - 0.3, r.time_s, r.columns[ours])  # a HILS that lags the record by 0.3 s
                   for ours, theirs in vf.HILS_NAMES["parallel"].items()}
        path = tmp_path / f"{name}.csv"
        write_files_atomically(provenance.columns_files(path, t, columns, hil_run()))
        out = tmp_path / f"{name}.json"
        hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap",
               as_hils(ONE_HEAP, tmp_path / "1.csv"), "--hils-full", path, "--json", out)
        docs.append(json.loads(out.read_text())["full"]["items"])
    for key in docs[0]:
        assert docs[0][key]["r2"] == pytest.approx(docs[1][key]["r2"], abs=1e-9), key
    assert docs[0]["vehicle_speed"]["r2"] < 0.9999  # the 0.3 s lag is there, not searched away


def test_the_models_own_run_re_driven_on_je05_reproduces_it():
    """The embedded parallel vehicle's own JE05 run as the record of the entire JE05: re-driven on
    JE05 (the default) with the record's gears at the record's rate, it reproduces the run (W
    ratio 0.9999, engine speed r² 0.999, torque 0.94; before, with the gears taken at JE05's 1 s
    points, 0.971 and 0.760). On the record's own speed, which rings at every downshift, the
    driver model chases the vehicle's transients: W 1.05 (docs/verification.md)."""
    from hdhils.cycles import load_cycle
    from hdhils.sim import simulator

    ps = reference("parallel")
    je05 = load_cycle("je05")
    run = simulator("parallel")(ps, je05.time_s, je05.speed_kmh)
    record = vf.Side("own run", run.time_s, {ours: run.channels[theirs]
                                             for ours, theirs in vf.HILS_NAMES["parallel"].items()})
    found = {}
    for speed in ("je05", "measured"):
        side = vf.run_full(ps, record, speed)
        c = vf.compare("entire JE05", side, record, vf.TABLE2_R2, False)
        found[speed] = (c.items["engine_speed"].r2, c.items["engine_torque"].r2,
                        vf.positive_work_kwh(side) / vf.positive_work_kwh(record))
    n, tq, w = found["je05"]
    assert n > 0.998 and tq > 0.93 and w == pytest.approx(1.0, abs=1e-3), found
    assert found["measured"][2] > 1.04 and found["measured"][1] < 0.85, found  # the documented limit


def test_the_hils_must_hold_the_vehicle_tests_gears(tmp_path):
    """§5-1, "the same gear positions (except ... gear change operations)": a HILS run that is the
    record but one gear up for 20 s of the entire JE05 differs there (and fails), the record itself
    does not; the gear changes' own ±1 s are not counted."""
    one = as_hils(ONE_HEAP, tmp_path / "h1.csv")
    r = read_record(FULL)
    columns = {theirs: r.columns[ours].copy() for ours, theirs in vf.HILS_NAMES["parallel"].items()}
    up = (r.time_s >= 600.0) & (r.time_s < 620.0) & (columns["shift_p"] < 5)
    columns["shift_p"][up] += 1
    wrong = tmp_path / "up.csv"
    write_files_atomically(provenance.columns_files(wrong, r.time_s, columns, hil_run()))
    docs = {}
    for name, full in (("same", as_hils(FULL, tmp_path / "same.csv")), ("up", wrong)):
        out = tmp_path / f"{name}.json"
        result = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--hils-one-heap", one, "--hils-full", full,
                        "--purpose", "emission", "--json", out)
        docs[name] = (result, json.loads(out.read_text()))
    (same, same_doc), (up_r, up_doc) = docs["same"], docs["up"]
    assert same.returncode == 0 and same_doc["full"]["gear_mismatch_points"] == 0
    assert same_doc["one_heap"]["gear_mismatch_points"] == 0
    assert up_r.returncode == 3 and up_doc["full"]["gears_pass"] is False and not up_doc["criteria_met"]
    assert 0 < up_doc["full"]["gear_mismatch_points"] <= up.sum()
    assert "the vehicle test's gear positions" in up_r.stdout
