"""hdhils batch (hdhils.batch): a family's variants over a base set, validated whole before any
work, run on a Dask LocalCluster over 127.0.0.1 (or in this process); a variant that fails has its
error in its row and the others finish; rows and records written as variants finish; --resume
takes the finished ones; the figures are the single runs' to the digit."""
import json

import numpy as np
import pytest

from hdhils.batch import read_variants, run_records
from hdhils.batch.table import records_folder
from hdhils.cycles import load_cycle
from hdhils.errors import ValidationError
from hdhils.sim import simulator
from test_first_hour import assert_user_error, run

SHORT = "time_s,speed_kmh\n" + "".join(f"{t},{0 if t < 5 else min(40, (t - 5) * 2) if t < 45 else max(0, 40 - (t - 45) * 3)}\n"
                                       for t in range(71))
VARIANTS = "variant,nf,gear_rate[3],batt_capacity\nbase,,,\nshort-ratio,4.5,,\nlong-ratio,3.2,0.3,\ntiny-battery,,,0.01\n"


@pytest.fixture
def family(tmp_path):
    (tmp_path / "short.csv").write_text(SHORT)
    (tmp_path / "v.csv").write_text(VARIANTS)
    return tmp_path


def test_every_problem_of_every_variant_is_named_before_any_work(tmp_path, monkeypatch):
    (tmp_path / "bad.csv").write_text("variant,category,ms,nff,gear_rate[30],driveline.eg_tq,eg_tq_map[2]\n"
                                      "a,T5,6000,1,0.2,3,1\nb,T55,,,,,\na,,,,,,\n")
    monkeypatch.setattr("hdhils.batch.work.run_variant", lambda *a: pytest.fail("a variant ran"))
    code, _, err = run("batch", tmp_path / "bad.csv", "-o", tmp_path / "r.csv")
    bad = tmp_path / "bad.csv"
    for words in (f"{bad}:2: column ms: the fuel-economy procedure sets it from the category (Ch.3 §3-2, Ch.1 §10): "
                  "vary the category instead", f"{bad}:2: column nff: not a parameter of the parallel set (did you "
                  "mean nf?)", f"{bad}:2: column gear_rate[30]: element 30 of gear_rate, which has 9",
                  f"{bad}:2: column driveline.eg_tq: eg_tq is a parameter of engine, not driveline",
                  f"{bad}:2: column eg_tq_map[2]: eg_tq_map is a 7x11 table: set it whole (TOML) or by a fragment",
                  f"{bad}:3: column category: unknown category 'T55'", f"{bad}:4: variant 'a' is also {bad}:2's name"):
        assert words in err, err
    assert code == 1 and "Traceback" not in err and not (tmp_path / "r.csv").exists()


def test_a_toml_family_sets_whole_arrays_and_names_its_values(tmp_path):
    (tmp_path / "v.toml").write_text('[[variant]]\nvariant = "three-volts"\nmotor_vol = [220.0, 300.0, 360.0]\n'
                                     '"driveline.nf" = 4.2\n[[variant]]\nnf = -1.0\n')
    with pytest.raises(ValidationError) as e:
        read_variants(tmp_path / "v.toml", "parallel", "simulate")
    assert [str(p) for p in e.value.problems] == [f"{tmp_path / 'v.toml'}: variant[1]: column nf: nf: expected > 0 [-], "
                                                  "found -1"]
    (tmp_path / "v.toml").write_text('[[variant]]\nvariant = "three-volts"\nmotor_vol = [220.0, 300.0, 360.0]\n'
                                     '"driveline.nf" = 4.2\n')
    (variant,) = read_variants(tmp_path / "v.toml", "parallel", "simulate")
    assert variant.name == "three-volts" and variant.ps["nf"] == 4.2
    assert np.array_equal(variant.ps["motor_vol"], [220.0, 300.0, 360.0])


def test_a_family_on_a_local_cluster_gives_the_single_runs_figures(family):
    """Four variants of simulate on a short trace, two LocalCluster workers on 127.0.0.1: the fuel
    and dAh of each equal a single run of its set to the digit; the tiny battery's run stops, its
    error in its row, the others finish; exit 1; each variant's record beside the table."""
    out = family / "r.parquet"
    code, text, err = run("batch", family / "v.csv", "--procedure", "simulate", "--cycle", family / "short.csv",
                          "--workers", "2", "-o", out, "--json", family / "b.json", "--report", family / "report")
    assert code == 1 and "4 variants of simulate: 1 erred" in text, text + err
    assert "tiny-battery: error: simulation stopped at" in text and "the storage SOC left 0-100 %" in text
    import pyarrow.parquet as pq

    rows = {r["variant"]: r for r in pq.read_table(out).to_pylist()}
    cycle = load_cycle(str(family / "short.csv"))
    for variant in read_variants(family / "v.csv", "parallel", "simulate"):
        if variant.name == "tiny-battery":
            assert rows[variant.name]["error"].startswith("simulation stopped") and rows[variant.name]["fuel_l"] is None
            continue
        single = simulator("parallel")(variant.ps, cycle.time_s, cycle.speed_kmh)
        assert rows[variant.name]["fuel_l"] == single.fuel_l and rows[variant.name]["delta_ah"] == single.delta_ah
        assert rows[variant.name]["parameters_sha256"] == variant.ps.sha256()
    assert rows["short-ratio"]["set_nf"] == "4.5" and rows["short-ratio"]["fuel_l"] != rows["base"]["fuel_l"]
    records = sorted(p.name for p in records_folder(out).iterdir())
    assert records == ["base.json", "long-ratio.json", "short-ratio.json", "tiny-battery.json"]
    doc = json.loads((family / "b.json").read_text())
    assert doc["erred"] == 1 and doc["provenance"]["artefact"] == "batch" and len(doc["rows"]) == 4
    page = (family / "report" / "index.html").read_text()
    assert "3 of 4 variants ran; 1 erred" in page and page.count("<figcaption>") == 3  # nf, gear_rate[3], batt_capacity
    assert "fuel_l, delta_ah, distance_km against nf" in page and "error: simulation stopped" in page


def test_a_resumed_batch_runs_only_what_is_not_finished(family, monkeypatch):
    """A batch stopped after its first variants keeps their rows; --resume takes them (same
    inputs) and runs the others (and those that erred), in this process (--scheduler none)."""
    variants = read_variants(family / "v.csv", "parallel", "simulate")
    out = family / "r.csv"
    options = {"cycle": str(family / "short.csv")}
    first = run_records(variants[:2], procedure="simulate", options=options, scheduler="none", out=out)
    assert [r["variant"] for r in first] == ["base", "short-ratio"]
    assert out.read_text().count("\n") == 3  # the header and the two rows, written as they finished
    ran = []
    import hdhils.batch as batch

    real = batch.run_variant
    monkeypatch.setattr(batch, "run_variant", lambda v, *a: ran.append(v.name) or real(v, *a))
    code, text, err = run("batch", family / "v.csv", "--procedure", "simulate", "--cycle", family / "short.csv",
                          "--scheduler", "none", "-o", out, "--resume")
    assert ran == ["long-ratio", "tiny-battery"] and code == 1, (ran, text, err)
    assert out.read_text().count("\n") == 5
    ran.clear()
    run("batch", family / "v.csv", "--procedure", "simulate", "--cycle", family / "short.csv", "--scheduler", "none",
        "-o", out, "--resume")
    assert ran == ["tiny-battery"]  # the one that erred is made again


def test_a_fuel_economy_family_gives_the_commands_figures(family):
    """fuel-economy on two categories in this process: the combined km/L of the T5 base equals
    hdhils fuel-economy's (6.745 km/L, README), the category's own test mass used."""
    (family / "fe.csv").write_text("variant,category\nt5,T5\n")
    code, text, _ = run("batch", family / "fe.csv", "--scheduler", "none", "-o", family / "fe.csv.out.csv",
                        "--json", family / "fe.json")
    assert code == 3 and "1 variants of fuel-economy: 0 PASS, 1 not PASS, 0 erred" in text  # the prerequisites
    (row,) = json.loads((family / "fe.json").read_text())["rows"]
    single = run("fuel-economy", "--json", family / "single.json")
    figures = json.loads((family / "single.json").read_text())
    assert single[0] == 3 and row["combined_km_per_l"] == figures["combined_km_per_l"]
    assert row["modes_city_km_per_l"] == figures["modes"]["city"]["km_per_l"] and row["category"] == "T5"
    assert row["prerequisites_not_met"] and row["pass"] is False


def test_batch_user_errors(family):
    for args, words in ((["-o", family / "r.txt"], "expected a .parquet or .csv results table"),
                        (["--scheduler", "none", "--workers", "2", "-o", family / "r.csv"], "--workers: the number of"),
                        (["--cycle", "je05", "-o", family / "r.csv"], "--cycle: goes with --procedure simulate"),
                        (["--resume", "-o", family / "none.csv"], "--resume: "),
                        (["--procedure", "simulate", "--cycle", "nowhere.csv", "-o", family / "r.csv"], "nowhere.csv"),
                        (["--scheduler", "udp://x", "--procedure", "simulate", "-o", family / "r.csv"],
                         "--scheduler: expected local, none or tcp://HOST:PORT")):
        assert_user_error(run("batch", family / "v.csv", *args), words)


def test_a_running_cluster_is_used_when_its_workers_run_this_version(family, monkeypatch):
    """--scheduler tcp://: a cluster already running (here a LocalCluster on 127.0.0.1) takes the
    variants; a worker of another hdhils version is refused before any work, naming it."""
    import logging

    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        address = cluster.scheduler_address
        code, text, err = run("batch", family / "v.csv", "--procedure", "simulate", "--cycle", family / "short.csv",
                              "--scheduler", address, "-o", family / "r.csv")
        assert code == 1 and "4 variants of simulate: 1 erred" in text, text + err
        monkeypatch.setattr("hdhils.__version__", "0.0.1")
        assert_user_error(run("batch", family / "v.csv", "--procedure", "simulate", "--scheduler", address, "-o",
                              family / "r2.csv"), f"--scheduler {address}: worker tcp://127.0.0.1:", "runs hdhils ",
                          "this is 0.0.1 (1 of 1 workers differ)")
    assert not (family / "r2.csv").exists()


def test_whole_arrays_from_a_file_and_the_python_api_table(family):
    """A cell @FILE gives a whole array (here the motor's three supply voltages); hdhils.batch.run
    gives the table as pyarrow, in this process."""
    from hdhils.batch import run as run_batch

    (family / "volts.csv").write_text("220,300,360\n")
    (family / "arrays.csv").write_text("variant,motor_vol\nvolts,@volts.csv\n")
    (variant,) = read_variants(family / "arrays.csv", "parallel", "simulate")
    assert np.array_equal(variant.ps["motor_vol"], [220.0, 300.0, 360.0])
    (family / "bad.csv").write_text("variant,motor_vol\nvolts,@nowhere.csv\n")
    with pytest.raises(ValidationError, match="nowhere.csv: cannot read"):
        read_variants(family / "bad.csv", "parallel", "simulate")
    table = run_batch(family / "arrays.csv", base="parallel", procedure="simulate", scheduler="none",
                      options={"cycle": str(family / "short.csv")})
    assert table.num_rows == 1 and table.column("variant").to_pylist() == ["volts"]
    assert table.column("fuel_l").to_pylist()[0] > 0


def test_the_shipped_family_reads_as_four_variants():
    from conftest import ROOT

    variants = read_variants(ROOT / "examples" / "batch" / "family.csv", "parallel", "fuel-economy")
    assert [(v.name, v.category, v.ps["nf"]) for v in variants] == [
        ("t5-nf4.5", "T5", 4.5), ("t5-base", "T5", 4.9), ("t6-nf4.5", "T6", 4.5), ("t6-base", "T6", 4.9)]
