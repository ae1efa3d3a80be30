"""The engine-bench validation (Ch.4 §9-3, §11) on bench records made from a cycle with known scale,
time shift, noise and sign changes: ``hdhils emission-validate`` and the library behind it."""
import json
import math

import numpy as np
import pytest
from scipy import stats

from hdhils import provenance
from hdhils.csvio import columns_file
from hdhils.errors import HdhilsError
from hdhils.procedures import emission_validation as ev
from hdhils.procedures.measurement_cycle import CYCLE_COLUMNS, FLAGS
from hdhils.records import Record
from test_cli import assert_user_error, hdhils

N = 600  # s: a short cycle, the figures worked on its own arrays


def synthetic_cycle():
    """A 1 Hz cycle: speed 800-2000 r/min, torque 0-500 Nm with motoring stretches at -60 Nm, a
    full-load stretch, idle stretches; system work 1.1 x the engine's."""
    t = np.arange(float(N))
    speed = 1400.0 + 600.0 * np.sin(t / 37.0)
    torque = 250.0 + 250.0 * np.sin(t / 11.0)
    torque[(t % 97) < 12] = -60.0
    columns = {"engine_speed_rpm": speed, "engine_torque_nm": torque}
    flags = {k: np.zeros(N) for k in FLAGS}
    flags["motoring"] = (torque < 0).astype(float)
    flags["full_load"][100:110] = 1.0
    idle = (t % 150) >= 140
    speed[idle], torque[idle] = 570.0, 0.0
    flags["idle"][idle] = flags["closed_throttle"][idle] = 1.0
    columns.update(flags)
    columns["system_work_kwh"] = np.concatenate(([0.0], np.cumsum(np.maximum(ev.power_kw(speed, torque), 0)[1:]))) \
        / 3600.0 * 1.1
    return t, {k: columns[k] for k in CYCLE_COLUMNS}


def bench(t, cycle, *, shift_s=0.0, f_hz=10.0, speed_scale=1.0, torque_scale=1.0, noise=0.0, seed=0, pad_s=6.0):
    """A bench record at ``f_hz`` that lags the cycle by ``shift_s``."""
    tb = np.arange(t[0] - pad_s, t[-1] + pad_s + 1e-9, 1.0 / f_hz)
    rng = np.random.default_rng(seed)
    speed = np.interp(tb - shift_s, t, cycle["engine_speed_rpm"]) * speed_scale + rng.normal(0, noise, tb.size)
    torque = np.interp(tb - shift_s, t, cycle["engine_torque_nm"]) * torque_scale + rng.normal(0, noise, tb.size)
    return tb, speed, torque


def write(path, t, columns, made=None):
    """The columns as ``path``'s format; with the provenance ``made`` (:func:`cycle_made`) as hdhils
    writes it."""
    if made is not None:
        from hdhils.fileio import write_files_atomically

        write_files_atomically(provenance.columns_files(path, t, columns, made))
        return path
    data = columns_file(path, t, columns)
    (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
    return path


def cycle_made(valid=True, criteria_met=True, reasons=()):
    """The provenance of an emission cycle as ``hdhils emission-cycle`` gives it: by default one
    that passed (made on a HILS that met every prerequisite)."""
    from hdhils.params import reference

    return provenance.record("emission-cycle", command="hdhils emission-cycle -o cycle.csv",
                             model=provenance.model_identity("parallel"), ecu=provenance.ecu("can"),
                             ps=reference("parallel"), valid=valid, reasons=reasons, criteria_met=criteria_met)


@pytest.fixture
def files(tmp_path):
    t, cycle = synthetic_cycle()
    tb, speed, torque = bench(t, cycle, shift_s=1.3, torque_scale=0.97, noise=2.0)
    return (write(tmp_path / "cycle.csv", t, cycle, cycle_made()),
            write(tmp_path / "bench.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque}), tmp_path)


def test_a_good_run_passes_with_its_shift_found(files):
    cycle, measured, tmp = files
    out = tmp / "v.json"
    r = hdhils("emission-validate", cycle, measured, "--max-torque-nm", 600, "--max-power-kw", 150, "--json", out,
               "--report", tmp / "report")
    doc = json.loads(out.read_text())
    assert r.returncode == 0 and "overall: PASS" in r.stdout, r.stdout + r.stderr
    assert doc["time_shift_s"] == pytest.approx(1.3) and doc["f_hz"] == pytest.approx(10.0)
    assert set(doc) >= {"time_shift_s", "f_hz", "w_eng_act_kwh", "w_eng_ref_kwh", "work_difference_pct", "work_ok",
                        "w_sys_ref_kwh", "w_sys_kwh", "regression", "exclusions", "emissions_g_per_kwh", "pass"}
    assert doc["regression"]["torque"]["a"] == pytest.approx(0.97, abs=0.002)
    assert doc["regression"]["speed"]["a"] == pytest.approx(1.0, abs=0.001)
    # §9-3-2-2: 100 (W_act - W_ref) / W_ref; W_ref the positive part of the 1 Hz cycle (§9-3-2 (2)); the
    # record's torque is 0.97 of the cycle's, its work a little less again (its 10 Hz ramps into motoring)
    t, c = synthetic_cycle()
    w_ref = np.sum(np.maximum(2 * math.pi * c["engine_speed_rpm"] * c["engine_torque_nm"] / 60000, 0)) / 3600
    assert doc["w_eng_ref_kwh"] == pytest.approx(w_ref, rel=1e-5)
    assert doc["work_difference_pct"] == pytest.approx(100 * (doc["w_eng_act_kwh"] - w_ref) / w_ref, rel=1e-4)
    assert -4.0 < doc["work_difference_pct"] < -3.0 and doc["work_ok"] is True
    # §11 (1): W_act < W_ref, so W_sys = W_sys_ref x W_act / W_ref
    assert doc["w_sys_kwh"] == pytest.approx(doc["w_sys_ref_kwh"] * doc["w_eng_act_kwh"] / doc["w_eng_ref_kwh"])
    manifest = json.loads((tmp / "report" / "manifest.json").read_text())
    assert manifest["pass"] is True and str(measured) in manifest["inputs"]
    assert doc["prerequisites"][0]["status"] == "pass" and doc["provenance"]["upstream"]["cycle"]["valid"] is True
    assert "Ch.4 §9-3-4 Table 3" in (tmp / "report" / "index.html").read_text()


def test_the_regression_and_exclusions_against_an_independent_computation():
    t, cycle = synthetic_cycle()
    tb, speed, torque = bench(t, cycle, shift_s=2.0, speed_scale=1.01, torque_scale=0.95, noise=5.0, seed=3)
    record = ev.bench_record(Record("b.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque}))
    v = ev.validate(t, cycle, record, max_torque_nm=600.0, max_power_kw=150.0, time_shift_s=2.0)
    # the measured 1 s values are the record's samples at t + 2 s (10 Hz: on its grid)
    at = np.round((t + 2.0 - tb[0]) * 10).astype(int)
    ms, mt = speed[at], torque[at]
    negative = cycle["engine_torque_nm"] < 0
    full = (cycle["full_load"] > 0.5) & (mt != cycle["engine_torque_nm"])
    closed = (cycle["closed_throttle"] > 0.5) & (cycle["idle"] < 0.5) & (mt > cycle["engine_torque_nm"])
    idle = (cycle["idle"] > 0.5) & (cycle["closed_throttle"] > 0.5) & (ms > cycle["engine_speed_rpm"])
    assert v.exclusion_counts() == {"negative test torque": negative.sum(),
                                    "full load, torque not the test torque": full.sum(),
                                    "closed throttle, torque above the test torque": closed.sum(),
                                    "idle, speed above the test speed": idle.sum(), "fixed-point generation": 0,
                                    ev.UNCOVERED: 0}
    assert negative.sum() > 50 and full.sum() == 10 and idle.sum() > 5
    keep = {"speed": ~idle, "torque": ~(negative | full | closed), "power": ~(negative | full | closed | idle)}
    x = {"speed": cycle["engine_speed_rpm"], "torque": cycle["engine_torque_nm"],
         "power": 2 * math.pi * cycle["engine_speed_rpm"] * cycle["engine_torque_nm"] / 60000}
    y = {"speed": ms, "torque": mt, "power": 2 * math.pi * ms * mt / 60000}
    for item in ("speed", "torque", "power"):
        ref = stats.linregress(x[item][keep[item]], y[item][keep[item]])
        fit = v.fits[item]
        n = keep[item].sum()
        assert fit.n == n and fit.slope == pytest.approx(ref.slope, rel=1e-9)
        assert fit.intercept == pytest.approx(ref.intercept, rel=1e-7, abs=1e-9)
        assert fit.r2 == pytest.approx(ref.rvalue ** 2, rel=1e-9)
        residual = y[item][keep[item]] - (ref.slope * x[item][keep[item]] + ref.intercept)
        assert fit.see == pytest.approx(math.sqrt(np.sum(residual ** 2) / (n - 2)), rel=1e-9)
    # W_eng_act (10 Hz, >= 5 Hz: negative samples as zero) over the cycle's period, shifted
    inside = (tb >= t[0] + 2.0 - 0.05) & (tb <= t[-1] + 2.0 + 0.05)
    p = 2 * math.pi * speed[inside] * np.maximum(torque[inside], 0) / 60000
    assert v.w_eng_act_kwh == pytest.approx(np.sum(p) / 10.0 / 3600.0, rel=1e-12)


def test_a_bad_run_fails_by_the_criteria_it_misses(files):
    """Torque 0.8 of the test torque: slope below 0.83, and the work 20 % short (below -15 %)."""
    cycle_path, _, tmp = files
    t, cycle = synthetic_cycle()
    tb, speed, torque = bench(t, cycle, torque_scale=0.8)
    measured = write(tmp / "low.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque})
    out = tmp / "low.json"
    r = hdhils("emission-validate", cycle_path, measured, "--max-torque-nm", 600, "--max-power-kw", 150,
               "--time-shift", "0", "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 3 and "overall: FAIL" in r.stdout
    assert doc["work_ok"] is False and doc["work_difference_pct"] == pytest.approx(-20.0, abs=0.5)
    torque_checks = doc["regression"]["torque"]["checks"]
    assert torque_checks["slope"] is False and doc["regression"]["speed"]["pass"] is True


def test_below_5_hz_the_sign_change_rule_counts_the_positive_part():
    """2 Hz, the torque's sign alternating at every sample: each interval counts the triangle of its
    power above zero (power linear between samples, the crossing interpolated)."""
    t = np.arange(0.0, 20.0)
    cycle = {"engine_speed_rpm": 1000.0 + 10.0 * t, "engine_torque_nm": 100.0 + t,
             **{k: np.zeros(20) for k in FLAGS}, "system_work_kwh": np.zeros(20)}
    tb = np.arange(0.0, 19.0 + 1e-9, 0.5)
    speed = np.interp(tb, t, cycle["engine_speed_rpm"])
    torque = np.interp(tb, t, cycle["engine_torque_nm"]) * np.where(np.arange(tb.size) % 2 == 0, 1.0, -1.0)
    record = ev.bench_record(Record("b.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque}))
    v = ev.validate(t, cycle, record, max_torque_nm=600.0, max_power_kw=150.0, time_shift_s=0.0)
    p = 2 * math.pi * speed * torque / 60000
    expected = 0.0
    for a, b in zip(p[:-1], p[1:]):  # one positive and one negative end in every interval of 0.5 s
        up = max(a, b)
        expected += 0.5 * up * (0.5 * up / (abs(a) + abs(b)))
    assert v.f_hz == 2.0 and v.w_eng_act_kwh == pytest.approx(expected / 3600, rel=1e-12)


def test_table2_exclusions_off_leaves_only_the_negative_torque_out(files):
    cycle, measured, tmp = files
    on, off = tmp / "on.json", tmp / "off.json"
    for option, out in (("on", on), ("off", off)):
        hdhils("emission-validate", cycle, measured, "--max-torque-nm", 600, "--max-power-kw", 150,
               "--table2-exclusions", option, "--json", out)
    a, b = json.loads(on.read_text()), json.loads(off.read_text())
    assert list(b["exclusions"]) == ["negative test torque", ev.UNCOVERED]
    assert b["exclusions"]["negative test torque"] == a["exclusions"]["negative test torque"]
    assert b["regression"]["speed"]["n"] == N and a["regression"]["speed"]["n"] < N


def test_the_same_record_as_csv_parquet_and_mdf4_gives_the_same_figures(files):
    cycle, measured, tmp = files
    from hdhils.records import read_record

    r = read_record(measured)
    docs = []
    for suffix in (".csv", ".parquet", ".mf4"):
        path = write(tmp / f"bench2{suffix}", r.time_s, r.columns) if suffix != ".csv" else measured
        out = tmp / f"{suffix[1:]}.json"
        assert hdhils("emission-validate", cycle, path, "--vehicle", "parallel", "--json", out).returncode == 0
        docs.append({k: v for k, v in json.loads(out.read_text()).items() if k != "provenance"})  # its inputs differ
    assert docs[1] == docs[2]  # binary formats: the same float64 values
    assert docs[0]["regression"]["torque"]["a"] == pytest.approx(docs[2]["regression"]["torque"]["a"], rel=1e-6)
    assert docs[0]["max_torque_nm"] == 630.0  # the vehicle's full-load curve
    # the cycle itself as MDF4: read as the CSV is
    t, columns = synthetic_cycle()
    cycle_mdf = write(tmp / "cycle.mf4", t, columns, cycle_made())
    out = tmp / "mdf_cycle.json"
    assert hdhils("emission-validate", cycle_mdf, measured, "--vehicle", "parallel", "--json", out).returncode == 0
    assert json.loads(out.read_text())["w_eng_ref_kwh"] == pytest.approx(docs[0]["w_eng_ref_kwh"], rel=1e-5)


def test_other_channel_names_and_emissions_per_kwh(files):
    cycle, measured, tmp = files
    from hdhils.records import read_record

    r = read_record(measured)
    renamed = write(tmp / "cell.mf4", r.time_s, {"Ne": r.columns["engine_speed_rpm"], "Tq": r.columns["engine_torque_nm"]})
    masses = tmp / "masses.csv"
    masses.write_text("component,mass_g\nNOx,12.5\nco2,4000\nPM,0.05\n")
    out = tmp / "e.json"
    r = hdhils("emission-validate", cycle, renamed, "--channels", "engine_speed_rpm=Ne,engine_torque_nm=Tq",
               "--max-torque-nm", 600, "--max-power-kw", 150, "--emissions", masses, "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 0, r.stderr
    assert doc["emissions_g_per_kwh"] == {"NOx": pytest.approx(12.5 / doc["w_sys_kwh"]),
                                          "CO2": pytest.approx(4000 / doc["w_sys_kwh"]),
                                          "PM": pytest.approx(0.05 / doc["w_sys_kwh"])}
    assert "g/kWh" in r.stdout


@pytest.mark.parametrize("case", ["missing column", "not constant", "not increasing", "nan", "short",
                                  "not a cycle", "mdf channel", "zero torque", "no maxima", "component", "shift"])
def test_bad_input_is_one_line_exit_1_and_nothing_written(files, case):
    cycle, measured, tmp = files
    t, c = synthetic_cycle()
    tb, speed, torque = bench(t, c)
    limits = ["--max-torque-nm", "600", "--max-power-kw", "150"]
    args, words = None, ()
    if case == "missing column":
        path = write(tmp / "m.csv", tb, {"engine_speed_rpm": speed})
        words = ("m.csv:1: no measured engine torque column (engine_torque_nm)", "--channels")
    elif case == "not constant":
        tb2 = tb.copy()
        tb2[50:] += 0.05
        path, words = write(tmp / "m.csv", tb2, {"engine_speed_rpm": speed, "engine_torque_nm": torque}), \
            ("m.csv:52: the time step is 0.15 s; expected a constant sampling rate",)
    elif case == "not increasing":
        tb2 = tb.copy()
        tb2[10] = tb2[9]
        path, words = write(tmp / "m.csv", tb2, {"engine_speed_rpm": speed, "engine_torque_nm": torque}), \
            ("m.csv:12: the time does not increase",)
    elif case == "nan":
        path = write(tmp / "m.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque})
        lines = path.read_text().splitlines()
        lines[5] = lines[5].rsplit(",", 1)[0] + ",nan"
        path.write_text("\n".join(lines) + "\n")
        words = ("m.csv:6: column 'engine_torque_nm': expected a finite number, found 'nan'",)
    elif case == "short":
        keep = tb < 500
        path = write(tmp / "m.csv", tb[keep], {"engine_speed_rpm": speed[keep], "engine_torque_nm": torque[keep]})
        words = ("m.csv", "expected the whole cycle, 0-599 s")
    elif case == "not a cycle":
        args = ["emission-validate", measured, measured, *limits]
        words = ("bench.csv: not a cycle that 'hdhils emission-cycle' wrote: no column 'gear_change'",)
    elif case == "mdf channel":
        path = write(tmp / "m.mf4", tb, {"Ne": speed, "engine_torque_nm": torque})
        words = ("m.mf4: no measured engine speed channel (engine_speed_rpm); the channels are Ne, engine_torque_nm",)
    elif case == "zero torque":
        args = ["emission-validate", cycle, measured, "--max-torque-nm", "0", "--max-power-kw", "150"]
        words = ("--max-torque-nm", "expected a number > 0, found '0'")
    elif case == "no maxima":
        args = ["emission-validate", cycle, measured]
        words = ("give --vehicle FILE",)
    elif case == "component":
        masses = tmp / "masses.csv"
        masses.write_text("component,mass_g\nNOx,12.5\nSO2,1\n")
        args = ["emission-validate", cycle, measured, *limits, "--emissions", masses]
        words = ("masses.csv:3: column 'component': expected one of CO, THC, NMHC, CH4, NOx, CO2, PM, found 'so2'",)
    else:
        args = ["emission-validate", cycle, measured, *limits, "--time-shift", "soon"]
        words = ("--time-shift: expected 'auto' or a number of seconds, found 'soon'",)
    if args is None:
        args = ["emission-validate", cycle, path, *limits]
    out, report = tmp / "never.json", tmp / "never"
    result = hdhils(*args, "--json", out, "--report", report)
    assert_user_error(result, *words)
    assert len(result.stderr.strip().splitlines()) <= 2  # the error (and argparse's hint)
    assert not out.exists() and not report.exists()


def test_a_shift_beyond_the_record_leaves_its_seconds_out_and_a_short_record_is_refused():
    """A shift may uncover seconds at an end (counted, left out); a record that does not cover the
    cycle itself, or covers less than half of it at the shift given, is refused by name."""
    t, cycle = synthetic_cycle()
    tb, speed, torque = bench(t, cycle, pad_s=1.0)
    record = ev.bench_record(Record("b.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": torque}))
    v = ev.validate(t, cycle, record, max_torque_nm=600.0, max_power_kw=150.0, time_shift_s=3.0)
    assert v.exclusion_counts()[ev.UNCOVERED] == 2  # the cycle's 598 and 599 s, read at 601 and 602 s
    with pytest.raises(HdhilsError, match=r"b.csv: at the time shift \+400 s the record covers less than half"):
        ev.validate(t, cycle, record, max_torque_nm=600.0, max_power_kw=150.0, time_shift_s=400.0)
    short = ev.bench_record(Record("s.csv", tb[tb < 500], {"engine_speed_rpm": speed[tb < 500],
                                                           "engine_torque_nm": torque[tb < 500]}))
    with pytest.raises(HdhilsError, match=r"s.csv: the record covers -1-\S+ s; expected the whole cycle, 0-599 s"):
        ev.validate(t, cycle, short, max_torque_nm=600.0, max_power_kw=150.0, time_shift_s=0.0)


def test_the_shipped_example_validates(tmp_path):
    """examples/emissions: the bench record (MDF4, 10 Hz, 1.2 s late, torque 2 % short) passes §9-3
    against the shipped cycle, its lag found; the g/kWh of the example masses over W_sys."""
    from conftest import ROOT

    folder = ROOT / "examples" / "emissions"
    out = tmp_path / "e.json"
    r = hdhils("emission-validate", folder / "cycle.csv", folder / "bench.mf4", "--vehicle", "parallel",
               "--emissions", folder / "masses.csv", "--json", out)
    doc = json.loads(out.read_text())
    # the bench criteria hold; the shipped cycle is hdhils's SILS cycle, NOT VALID FOR APPROVAL: so is this
    assert r.returncode == 3 and doc["criteria_met"] is True and doc["pass"] is False, r.stdout + r.stderr
    cycle = doc["prerequisites"][0]
    assert cycle["status"] == "not shown" and "NOT VALID FOR APPROVAL" in cycle["evidence"]
    assert "overall: NOT VALID FOR APPROVAL (Ch.4 §9-3-2-2, §9-3-4 met; not met: cycle not shown)" in r.stdout
    assert doc["time_shift_s"] == pytest.approx(1.2) and doc["f_hz"] == pytest.approx(10.0)
    assert doc["regression"]["torque"]["a"] == pytest.approx(0.98, abs=0.005)
    assert doc["emissions_g_per_kwh"]["NOx"] == pytest.approx(12.5 / doc["w_sys_kwh"])


def test_the_verdict_includes_the_cycles(files):
    """A bench run that meets §9-3 is PASS only against a cycle that was valid for approval, as its
    provenance shows: a cycle of one's own (no provenance), an edited one, one NOT VALID FOR
    APPROVAL and one whose own criteria failed give no PASS, each with its reason."""
    from hdhils.records import read_record

    cycle, measured, tmp = files
    r = read_record(cycle)
    cases = {"own.csv": (None, "not shown", "carries no provenance"),
             "unapproved.csv": (cycle_made(False, True, ["HILS running not shown"]), "not shown",
                                "NOT VALID FOR APPROVAL (HILS running not shown)"),
             "failed.csv": (cycle_made(False, False, ["the procedure's own criteria not met"]), "FAIL",
                            "own criteria not met")}
    for name, (made, status, words) in cases.items():
        path = write(tmp / name, r.time_s, r.columns, made)
        out = tmp / f"{name}.json"
        result = hdhils("emission-validate", path, measured, "--vehicle", "parallel", "--json", out)
        doc = json.loads(out.read_text())
        assert result.returncode == 3 and doc["criteria_met"] and not doc["pass"], name
        assert doc["prerequisites"][0]["status"] == status and words in doc["prerequisites"][0]["evidence"], name
    edited = tmp / "edited.csv"
    lines = cycle.read_text().splitlines()
    fields = lines[3].split(",")
    fields[2] = f"{float(fields[2]) + 1.0:g}"  # one torque 1 Nm more
    edited.write_text("\n".join(lines[:3] + [",".join(fields)] + lines[4:]) + "\n")
    (tmp / "edited.csv.provenance.json").write_text((tmp / "cycle.csv.provenance.json").read_text())
    out = tmp / "edited.json"
    assert hdhils("emission-validate", edited, measured, "--vehicle", "parallel", "--json", out).returncode == 3
    assert "not what hdhils wrote" in json.loads(out.read_text())["prerequisites"][0]["evidence"]


def test_a_record_that_covers_exactly_the_cycle_finds_its_shift():
    """§9-3-1 on a 10 Hz record 0.6 s late that starts and ends with the cycle, as a bench records
    it: the shift is found (it was 0.0, since only shifts at which the record covered the whole
    cycle were tried, and speed r² 0.963), the one cycle second the shift uncovers is left out and
    counted; a record 6 s late finds +5 s, the edge of the ±5 s window, and says so."""
    t, cycle = synthetic_cycle()
    tb, speed, torque = bench(t, cycle, shift_s=0.6, pad_s=0.0)
    v = ev.validate(t, cycle, ev.BenchRecord("late.csv", tb, speed, torque, 10.0), max_torque_nm=600,
                    max_power_kw=150)
    assert v.time_shift_s == pytest.approx(0.6) and v.fits["speed"].r2 > 0.9999 and not v.shift_at_edge
    assert v.exclusion_counts()[ev.UNCOVERED] == 1 and v.fits["speed"].n == N - 1
    tb, speed, torque = bench(t, cycle, shift_s=6.0, pad_s=0.0)
    v = ev.validate(t, cycle, ev.BenchRecord("later.csv", tb, speed, torque, 10.0), max_torque_nm=600,
                    max_power_kw=150)
    assert v.time_shift_s == pytest.approx(5.0) and v.shift_at_edge
    from hdhils.report.emission_validation import shift_notes

    assert any("at the edge of the search window" in n for n in shift_notes(v))


def test_a_constant_record_has_no_r2(tmp_path, files):
    """A record of zero torque: its torque regression has no r² (the document's formula divides by
    n Σy² - (Σy)² = 0); before, r² 1.0 printed "pass". Undefined meets no limit."""
    cycle, measured, tmp = files
    t, c = synthetic_cycle()
    tb, speed, _ = bench(t, c)
    zero = write(tmp / "zero.csv", tb, {"engine_speed_rpm": speed, "engine_torque_nm": np.zeros(tb.size)})
    out = tmp / "zero.json"
    r = hdhils("emission-validate", cycle, zero, "--max-torque-nm", 600, "--max-power-kw", 150, "--json", out)
    doc = json.loads(out.read_text())
    assert r.returncode == 3 and doc["regression"]["torque"]["r2"] is None
    assert doc["regression"]["torque"]["checks"]["r2"] is False
    assert "r² >= 0.8800" in r.stdout and "undefined (constant)" in r.stdout


def test_engine_stopped_seconds_count_or_are_left_out():
    """A cycle with the engine stopped for two thirds of it (a series bus's): the (0, 0) seconds
    count by default (§9-3-3 (1): every second) and are counted; --engine-stopped exclude leaves
    them out, and the regressions are judged on the running engine alone."""
    t, cycle = synthetic_cycle()
    stopped = (t % 90) < 60
    cycle = {**cycle, "engine_speed_rpm": np.where(stopped, 0.0, cycle["engine_speed_rpm"]),
             "engine_torque_nm": np.where(stopped, 0.0, cycle["engine_torque_nm"])}
    tb, speed, torque = bench(t, cycle, noise=30.0)
    record = ev.BenchRecord("b.csv", tb, speed, torque, 10.0)
    counted = ev.validate(t, cycle, record, max_torque_nm=600, max_power_kw=150, time_shift_s=0.0)
    left = ev.validate(t, cycle, record, max_torque_nm=600, max_power_kw=150, time_shift_s=0.0,
                       engine_stopped="exclude")
    n_stopped = int(np.sum(counted.excluded[ev.ENGINE_STOPPED]))
    assert 0.6 * N - 30 < n_stopped <= np.sum(stopped)  # noise lifts a few measured speeds above 50 r/min
    assert ev.ENGINE_STOPPED not in counted.exclusion_counts()
    assert left.exclusion_counts()[ev.ENGINE_STOPPED] == n_stopped
    alone = int(np.sum(counted.excluded[ev.ENGINE_STOPPED] & ~counted.excluded["speed"]))  # not idle seconds too
    assert counted.fits["speed"].n - left.fits["speed"].n == alone > 0.5 * n_stopped
    assert left.fits["speed"].r2 < counted.fits["speed"].r2  # the stops made the regression look better
    with pytest.raises(HdhilsError, match="engine_stopped: expected one of count, exclude"):
        ev.validate(t, cycle, record, max_torque_nm=600, max_power_kw=150, engine_stopped="drop")
