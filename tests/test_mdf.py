"""ASAM MDF4 wherever measured data goes: ``simulate -o run.mf4`` and one reader for every file a
run or a test cell writes (``check --results``, ``fuel-calc``, ``emission-validate``)."""
import json

import numpy as np
import pytest

from hdhils.csvio import columns_mdf
from hdhils.errors import HdhilsError
from hdhils.procedures.operation_check import read_results
from hdhils.records import read_record
from test_cli import assert_user_error, hdhils


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mdf")
    cycle = folder / "short.csv"
    t = np.arange(0.0, 31.0)
    cycle.write_text("time_s,speed_kmh\n" + "".join(f"{x:g},{min(x, 20.0) * 1.5:g}\n" for x in t))
    out = {}
    for suffix in (".csv", ".mf4"):
        out[suffix] = folder / f"run{suffix}"
        r = hdhils("simulate", "parallel", "--cycle", cycle, "-o", out[suffix])
        assert r.returncode == 0, r.stderr
    return out


def test_a_run_as_mdf4_has_the_csvs_channels_with_their_units(runs):
    from asammdf import MDF

    csv, mdf = read_record(runs[".csv"]), read_record(runs[".mf4"])
    assert list(mdf.columns) == list(csv.columns) and np.allclose(mdf.time_s, csv.time_s)
    for name in csv.columns:  # the CSV holds 6 significant digits, the MDF file the float64 values
        assert np.allclose(mdf.columns[name], csv.columns[name], rtol=1e-5, atol=1e-9), name
    with MDF(runs[".mf4"]) as f:
        assert f.get("Speed_Out").unit == "km/h" and f.get("Motor_Tq").unit == "Nm"
    from hdhils import provenance

    for path in runs.values():  # each format carries it, sealed by its content
        made, why = provenance.read(path)
        assert made is not None and made["model"]["name"] == "parallel" and made["ecu"]["kind"] == "reference", why


def test_fuel_calc_and_check_read_mdf4_as_they_read_csv(runs):
    docs = [json.loads(hdhils("fuel-calc", runs[s], "parallel", "--json", "-").stdout) for s in (".csv", ".mf4")]
    assert docs[1]["fuel_l"] == pytest.approx(docs[0]["fuel_l"], rel=1e-5) and docs[1]["points"] == docs[0]["points"]
    t, channels = read_results(runs[".mf4"], "parallel")
    assert t.size == docs[0]["points"] and "Speed Out" in channels  # the sheet's names, as from a CSV


def test_mdf_problems_are_named(tmp_path):
    not_mdf = tmp_path / "x.mf4"
    not_mdf.write_text("time_s,a\n0,1\n")
    with pytest.raises(HdhilsError, match=r"x.mf4: expected an ASAM MDF file"):
        read_record(not_mdf)
    with pytest.raises(HdhilsError, match=r"none.mf4: cannot read \(No such file or directory\)"):
        read_record(tmp_path / "none.mf4")
    nan = tmp_path / "nan.mf4"
    nan.write_bytes(columns_mdf(np.arange(3.0), {"a": np.array([1.0, np.nan, 2.0])}))
    with pytest.raises(HdhilsError, match=r"nan.mf4: channel 'a', sample 2: expected a finite number, found nan"):
        read_record(nan)
    assert_user_error(hdhils("fuel-calc", nan, "parallel"), "nan.mf4: channel 'a', sample 2")


def test_channels_on_another_raster_are_named_not_resampled(tmp_path):
    from asammdf import MDF, Signal

    path = tmp_path / "two.mf4"
    with MDF(version="4.10") as f:
        t1, t2 = np.arange(0.0, 10.0, 0.1), np.arange(0.0, 10.0, 0.5)
        f.append([Signal(t1 * 100, t1, name="engine_speed_rpm"), Signal(t1, t1, name="x")])
        f.append([Signal(t2 * 10, t2, name="engine_torque_nm")])
        f.save(path)
    record = read_record(path)
    assert list(record.columns) == ["engine_speed_rpm", "x"] and record.elsewhere == ("engine_torque_nm",)
    with pytest.raises(HdhilsError, match=r"channel 'engine_torque_nm' \(torque\) is sampled on another time raster"):
        record.column("torque", ["engine_torque_nm"])


def test_convert_between_the_formats(runs, tmp_path):
    """hdhils convert: MDF4 -> CSV -> Parquet -> MDF4 keeps every channel (CSV: 6 digits)."""
    csv, parquet, back = tmp_path / "r.csv", tmp_path / "r.parquet", tmp_path / "r.mf4"
    r = hdhils("convert", runs[".mf4"], "-o", csv)
    assert r.returncode == 0 and "rows" in r.stdout, r.stderr
    assert hdhils("convert", csv, "-o", parquet).returncode == 0
    assert hdhils("convert", parquet, "-o", back).returncode == 0
    a, b = read_record(runs[".mf4"]), read_record(back)
    assert list(a.columns) == list(b.columns)
    assert all(np.allclose(a.columns[k], b.columns[k], rtol=1e-5, atol=1e-9) for k in a.columns)
    assert_user_error(hdhils("convert", runs[".mf4"], "-o", tmp_path / "r.xlsx"), "expected a .csv, .parquet or .mf4")
    assert_user_error(hdhils("convert", back, "-o", back), "given as input and as --output; an output must be a "
                                                           "path of its own")
