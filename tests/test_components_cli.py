"""'hdhils components' on the shipped examples, as a user runs it; failures write nothing."""
import importlib.util
import json

from conftest import ROOT
from hdhils.params import load_toml, reference
from test_cli import assert_user_error, hdhils

EXAMPLES = ROOT / "examples" / "components"
ENGINE = ["components", "engine", "--torque", EXAMPLES / "engine_torque.csv", "--friction",
          EXAMPLES / "engine_friction.csv", "--fuel", EXAMPLES / "engine_fuel.csv", "--idle-rpm", "600",
          "--density-15", "0.835", "--zero-speed-row"]
BATTERY = ["components", "battery", EXAMPLES / "battery.csv", "--capacity-ah", "6", "--hour-rate", "3",
           "--chemistry", "nimh", "--v-min", "9", "--v-max", "13", "--units", "25",
           "--connection-resistance-ohm", "0.0002"]


def test_examples_are_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name, text in module.generate().items():
        assert (EXAMPLES / name).read_text() == text, f"regenerate: python {EXAMPLES / 'make_examples.py'}"


def test_engine_merged_into_a_vehicle_with_report(tmp_path):
    out, rep = tmp_path / "vehicle.toml", tmp_path / "report"
    r = hdhils(*ENGINE, "--merge", "parallel", "-o", out, "--report", rep)
    assert r.returncode == 0, r.stderr
    assert "pass  Ch.2 §3-5-2 (3)" in r.stdout and "FAIL" not in r.stdout
    ps = load_toml(out)
    assert ps["iil_eg_rev_acc"] == len(ps["eg_rev_acc"]) == 11
    assert ps["eg_tq_limit_map"].shape == (11, 2)  # resampled onto the new eg_rev, and said so
    assert "eg_tq_limit_map resampled" in r.stdout
    html = (rep / "index.html").read_text()
    assert "Ch.2 §3-7-2 (3)" in html and html.count("data:image/png;base64,") == 2 and "FAIL" not in html
    manifest = json.loads((rep / "manifest.json").read_text())
    assert manifest["pass"] is True and len(manifest["inputs"]) == 3


def test_fragments_then_params_merge(tmp_path):
    motor, battery = tmp_path / "motor.toml", tmp_path / "battery.toml"
    assert hdhils("components", "motor", EXAMPLES / "motor.csv", "--max-speed-rpm", "9000", "-o", motor).returncode == 0
    assert hdhils(*BATTERY, "-o", battery).returncode == 0
    assert_user_error(hdhils("params", "validate", battery), "is a fragment")
    out = tmp_path / "vehicle.toml"
    r = hdhils("params", "merge", "parallel", motor, battery, "-o", out)
    assert r.returncode == 0, r.stderr
    ps = load_toml(out)
    assert ps["SOC"].tolist() == [20.0, 40.0, 60.0, 80.0]
    assert "reiji resampled" not in r.stdout  # the motor speed axis is unchanged
    assert ps["batt_capacity"] == reference("parallel")["batt_capacity"]


def test_rule_failure_exits_1_names_rule_and_writes_nothing(tmp_path):
    out, rep = tmp_path / "vehicle.toml", tmp_path / "report"
    r = hdhils(*ENGINE, "--merge", "parallel", "-o", out, "--report", rep, "--governor", "--unloaded-max-rpm",
               "3500")
    # with a governor the fuel map must reach the loaded maximum speed, which must then be given
    assert_user_error(r, "--loaded-max-rpm")
    r = hdhils(*ENGINE[:-1], "--merge", "parallel", "-o", out, "--report", rep, "--governor",
               "--unloaded-max-rpm", "3500", "--loaded-max-rpm", "3300")
    assert_user_error(r, "Ch.2 §3-7-1 (2): fuel speeds: up to at least 3300 r/min")
    assert not out.exists() and not rep.exists()
    bad = tmp_path / "battery.csv"
    bad.write_text((EXAMPLES / "battery.csv").read_text())
    args = [bad if a == EXAMPLES / "battery.csv" else a for a in BATTERY]
    args[args.index("--capacity-ah") + 1] = "20"  # the currents are those of a 6 Ah battery
    r = hdhils(*args, "-o", out)
    assert_user_error(r, "Ch.2 §5-1-4 (6), Table 1: currents are those of Table 1", "is not a level of >= 20 Ah")
    assert not out.exists()


def test_model_disagreeing_with_merge_target(tmp_path):
    r = hdhils(*BATTERY, "--merge", "parallel", "--model", "series", "-o", tmp_path / "x.toml")
    assert_user_error(r, "--model series disagrees with --merge parallel")


def _edited(tmp_path, name, edit):
    folder = tmp_path / f"case{len(list(tmp_path.glob('case*')))}"
    folder.mkdir()
    path = folder / name
    path.write_text(edit((EXAMPLES / name).read_text()))
    return path


def _shift_first_speed(text):
    lines = text.splitlines()
    cells = lines[1].split(",")
    cells[4] = str(float(cells[3]) + 200.0)
    lines[1] = ",".join(cells)
    return "\n".join(lines) + "\n"


def test_each_bad_input_exits_1_naming_rule_or_place_and_writes_nothing(tmp_path):
    out = tmp_path / "out.toml"
    cases = [
        (["components", "motor", _edited(tmp_path, "motor.csv", lambda t: t.replace("torque_nm", "torque_kgm")),
          "--max-speed-rpm", "9000"], "column 'torque_kgm': unit not accepted for torque"),
        (["components", "motor", _edited(tmp_path, "motor.csv", lambda t: t.replace(",mode,", ",regime,")),
          "--max-speed-rpm", "9000"], "missing column 'mode'"),
        (["components", "motor", _edited(tmp_path, "motor.csv", _shift_first_speed), "--max-speed-rpm", "9000"],
         "Ch.2 §4-4-1 (2): each speed within +-1 % or +-10 r/min"),
        (["components", "battery", _edited(tmp_path, "battery.csv",
                                           lambda t: "\n".join(t.splitlines()[:9]) + "\n"), *BATTERY[3:]],
         "Ch.2 §5-1-4 (1): depth of discharge at 3 levels or more — 2 levels"),
        (["components", "battery", _edited(tmp_path, "battery.csv", lambda t: t.replace("voltage_v", "voltage_mv")),
          *BATTERY[3:]], "unit not accepted for voltage"),
    ]
    for args, words in cases:
        r = hdhils(*args, "-o", out, "--report", tmp_path / "rep")
        assert_user_error(r, words)
        assert not out.exists() and not (tmp_path / "rep").exists()
