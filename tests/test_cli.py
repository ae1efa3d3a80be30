"""The command line as a user runs it: output, exit codes, messages, no partial files."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import MATLAB_FIXTURES
from hdhils import __version__
from hdhils.params import SCHEMAS, load_toml, reference


def hdhils(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdhils", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd)


def assert_user_error(result, *words):
    assert result.returncode == 1, result
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("hdhils: error: ")
    for w in words:
        assert w in result.stderr, result.stderr


def test_version():
    r = hdhils("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"hdhils {__version__}"


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_params_show_and_json(model):
    r = hdhils("params", "show", model)
    assert r.returncode == 0
    assert f"{model} HEV model parameter set" in r.stdout and "[engine]" in r.stdout
    r = hdhils("params", "show", model, "--json", "-")
    doc = json.loads(r.stdout)
    assert doc["model"] == model and list(doc["parameters"]) == list(SCHEMAS[model])
    assert np.array_equal(np.array(doc["parameters"]["eg_tq_map"]), reference(model)["eg_tq_map"])
    assert doc["sha256"] == reference(model).sha256()


def test_import_m_writes_the_embedded_set_and_notes_spellings(tmp_path):
    out = tmp_path / "vehicle.toml"
    r = hdhils("params", "import-m", MATLAB_FIXTURES / "set_parame_p.m", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "note: " in r.stderr and "'Ia' read as 'la'" in r.stderr
    assert load_toml(out).diff(reference("parallel")) == []
    assert hdhils("params", "validate", out).returncode == 0


def test_export_m_then_import_m_is_identical(tmp_path):
    r = hdhils("params", "export-m", "series", "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map_para_s.m", "set_parame_s.m"]
    r = hdhils("params", "diff", tmp_path / "set_parame_s.m", "series")
    assert r.returncode == 0 and r.stdout.strip() == "identical"


def test_validate_reports_every_problem_one_per_line(tmp_path, reference_toml_text):
    text = reference_toml_text("parallel").replace("ms = 6000.0", "ms = 0.0").replace("rd = 0.4", "rdd = 0.4")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    r = hdhils("params", "validate", path)
    assert_user_error(r, "ms: expected > 0 [kg], found 0", "rdd: unknown parameter", "rd: missing required")
    assert len(r.stderr.strip().splitlines()) == 3
    assert all(line.startswith(f"hdhils: error: {path}") for line in r.stderr.strip().splitlines())


def test_validate_accepts_m_files():
    r = hdhils("params", "validate", MATLAB_FIXTURES / "set_parame_s.m")
    assert r.returncode == 0 and "valid series parameter set" in r.stdout


def test_import_m_error_leaves_no_output(tmp_path):
    bad = tmp_path / "set_parame_p.m"
    bad.write_text((MATLAB_FIXTURES / "set_parame_p.m").read_text().replace("Ia * g * rd", "1a * g * rd"))
    out = tmp_path / "vehicle.toml"
    r = hdhils("params", "import-m", bad, "-o", out)
    assert_user_error(r, f"{bad}:", "'1a' is neither a number nor a name")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]  # no temporary left behind either


def test_unknown_set_name_and_missing_folder():
    assert_user_error(hdhils("params", "show", "hybrid"), "hybrid: no such file")
    assert_user_error(hdhils("params", "export-m", "parallel", "-o", "/nonexistent/dir"),
                      "the folder /nonexistent does not exist")


def test_hermite_cli_writes_table_and_refuses_bad_data(tmp_path):
    pts = tmp_path / "points.csv"
    rows = ["speed,cmd,torque"]
    for c in (0, 50, 100):
        for n in (600, 1200, 1800, 2400):
            rows.append(f"{n},{c},{c * 4 + n / 100}")
    pts.write_text("\n".join(rows) + "\n")
    out = tmp_path / "table.csv"
    r = hdhils("hermite", pts, "--x", "speed", "--y", "cmd", "--z", "torque", "--x-grid", "600,900,1800,2400",
               "--y-grid", "0,25,50,100", "-o", out)
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "speed\\cmd,0.0,25.0,50.0,100.0"
    assert [float(v) for v in lines[2].split(",")] == pytest.approx([900, 9.0, 109.0, 209.0, 409.0])
    assert "10 or more speeds" in r.stderr  # a 4 x 4 grid is smaller than Ch.2 §3-5-2 (4) asks

    out2 = tmp_path / "t2.csv"
    r = hdhils("hermite", pts, "--x", "speed", "--y", "cmd", "--z", "torque", "--x-grid", "600,3000",
               "--y-grid", "0,100", "-o", out2)
    assert_user_error(r, "speed grid value 3000 is outside its data [600, 2400]")
    assert not out2.exists()
    r = hdhils("hermite", pts, "--x", "speed", "--y", "cmd", "--z", "torque", "--x-grid", "600,3000",
               "--y-grid", "0,100", "-o", out2, "--extrapolate")
    assert r.returncode == 0 and out2.exists()
    r = hdhils("hermite", pts, "--x", "speed", "--y", "cmd", "--z", "torque", "--x-grid", "600,a",
               "--y-grid", "0,100", "-o", out2)
    assert_user_error(r, "--x-grid: expected comma-separated numbers, found '600,a'")


_RAGGED_ROW = "    [0.0, 0.0, 3.0, 40.0, 78.0, 116.0, 153.0, 191.0, 228.0, 266.0, 304.0],\n"


@pytest.mark.parametrize("old, new, words", [
    (_RAGGED_ROW, _RAGGED_ROW.replace(" 304.0]", "]"), "ragged array"),  # first match: eg_tq_exbr_map
    ("eg_max_trq = [0.1, 380.0", "eg_max_trq = [380.0", "does not match its axes"),
    ("eg_tq = [0.0, 10.0, 20.0", "eg_tq = [0.0, 20.0, 10.0", "axis must be strictly increasing"),
    ("ms = 6000.0", "ms = nan", "expected a finite number"),
    ("rd = 0.4", "rd = -inf", "expected a finite number"),
    ("nf = 4.9", "", "nf: missing required parameter"),
    ("nf = 4.9", "nf = 4.9\nnf_x = 1.0", "nf_x: unknown parameter"),
    ("ms = 6000.0", "ms = true", "ms: expected a number, found a boolean"),
])
def test_each_bad_input_exits_1_with_one_message_and_no_output(tmp_path, reference_toml_text, old, new, words):
    text = reference_toml_text("parallel").replace(old, new, 1)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    r = hdhils("params", "validate", bad)
    assert_user_error(r, str(bad), words)
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    out = tmp_path / "out"
    out.mkdir()
    r = hdhils("params", "export-m", bad, "-o", out)
    assert_user_error(r, words)
    assert list(out.iterdir()) == []
