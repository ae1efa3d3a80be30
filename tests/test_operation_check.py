"""The operation check (Ch.1 §8, Table 1) on results tables."""
import json

import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.procedures.operation_check import ITEMS, check_results, results_csv
from hdhils.procedures.reference_results import reference_results
from test_cli import assert_user_error, hdhils


def _sheet_as_results(model, scale=None):
    ref = reference_results(model)
    cols = {n: ref[n].copy() for n in ref.names}
    if scale:
        for n, f in scale.items():
            cols[n] = cols[n] * f
    return ref.time_s, cols


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_the_reference_itself_passes_exactly(model):
    check = check_results(model, *_sheet_as_results(model))
    assert check.passed and len(check.items) == len(ITEMS[model])
    for item in check.items:
        assert item.regression.slope == pytest.approx(1.0, abs=1e-12)
        assert item.regression.r2 == pytest.approx(1.0, abs=1e-12)


def test_a_result_one_per_mille_fast_fails_the_slope_only():
    check = check_results("parallel", *_sheet_as_results("parallel", {"Speed Out": 1.001}))
    speed = next(i for i in check.items if i.item == "vehicle speed")
    assert not speed.slope_ok and speed.intercept_ok and speed.r2_ok and not check.passed
    assert all(i.passed for i in check.items if i.item != "vehicle speed")


def test_finer_time_base_is_interpolated_onto_the_sheet():
    """Results at 0.5 ms are read at the sheet's 0.1 s times: the sheet's own values, resampled,
    pass; the same 0.1 s late (read one sheet row off) do not: the check reads the times, not the
    rows."""
    ref = reference_results("series")
    fine_t = np.arange(0.0, ref.time_s[-1] + 1e-9, 0.0005)
    cols = {n: np.interp(fine_t, ref.time_s, ref[n]) for n in ref.names}
    assert check_results("series", fine_t, cols).passed
    late = {n: np.interp(fine_t - 0.1, ref.time_s, ref[n]) for n in ref.names}
    assert not check_results("series", fine_t, late).passed


def test_bad_results_tables():
    t, cols = _sheet_as_results("parallel")
    with pytest.raises(HdhilsError, match="missing column.*Motor Rev"):
        check_results("parallel", t, {k: v for k, v in cols.items() if k != "Motor Rev"})
    with pytest.raises(HdhilsError, match="does not cover the reference"):
        check_results("parallel", t[:100], {k: v[:100] for k, v in cols.items()})


def test_cli_writes_csv_and_json_and_exit_codes(tmp_path):
    t, cols = _sheet_as_results("parallel")
    path = tmp_path / "run.csv"
    check = check_results("parallel", t, cols)
    path.write_text(results_csv(check))
    out_csv, out_json = tmp_path / "checked.csv", tmp_path / "check.json"
    r = hdhils("check", "parallel", "--results", path, "--csv", out_csv, "--json", out_json)
    assert r.returncode == 0, r.stderr
    assert "overall: PASS" in r.stdout and "vehicle speed" in r.stdout
    doc = json.loads(out_json.read_text())
    assert doc["pass"] is True and len(doc["items"]) == 8
    assert out_csv.read_text().splitlines()[0].startswith("TIME sec,Speed Out")
    bad = tmp_path / "bad.csv"
    bad.write_text(path.read_text().replace("\n0.5,", "\n0.5x,", 1))
    assert_user_error(hdhils("check", "parallel", "--results", bad), "bad.csv:6: column 'TIME sec': expected a number, found '0.5x'")
    slow = tmp_path / "slow.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    j = header.index("Speed Out")
    rows = [lines[0]] + [",".join(c if k != j else str(float(c) * 0.99) for k, c in enumerate(ln.split(",")))
                         for ln in lines[1:]]
    slow.write_text("\n".join(rows) + "\n")
    r = hdhils("check", "parallel", "--results", slow)
    assert r.returncode == 3 and "overall: FAIL" in r.stdout and "FAIL (slope)" in r.stdout


def test_cli_replay_mode(tmp_path):
    out = tmp_path / "replay.json"
    r = hdhils("check", "parallel", "--mode", "replay", "--json", out)
    assert r.returncode == 3 and "motor torque" in r.stdout  # the first plant does not pass yet
    doc = json.loads(out.read_text())
    assert doc["pass"] is False
    # the torques are the sheet's own, fed in: shown as inputs, never as a pass
    fed = {i["item"]: i for i in doc["items"] if i["input"]}
    assert set(fed) == {"engine torque"} and all(i["pass"] is None for i in fed.values())
    assert [line for line in r.stdout.splitlines() if line.startswith("engine torque")] and all(
        line.endswith("input (fed from the sheet: not a verdict)")
        for line in r.stdout.splitlines() if line.startswith("engine torque"))
    # the motor torque is the model's, from its command in % (issue 26 cause 1): judged
    assert [i["pass"] for i in doc["items"] if i["item"] == "motor torque"] == [False]


def test_cli_sils_in_both_reference_ecu_configurations(tmp_path):
    """--shifts matched checks the configuration behind the fuel-economy figures; the default the
    one that follows Sheet 3's clutch: the two verdicts fuel-economy's prerequisite reports."""
    from hdhils.procedures import prerequisites

    counts = {}
    for shifts in ("sheet", "matched"):
        out = tmp_path / f"{shifts}.json"
        assert hdhils("check", "parallel", "--mode", "sils", "--shifts", shifts, "--json", out).returncode == 3
        counts[shifts] = sum(i["pass"] for i in json.loads(out.read_text())["items"])
    # the vehicle speed passed with the sheet's clutch until session 16 (slope 1.00011 -> 1.00075 with the
    # clutch closed through the shifts, as the sheet's: docs/parallel_model_notes.md)
    assert counts == {"sheet": 0, "matched": 0}
    evidence = prerequisites.operation_check("parallel").evidence
    assert "'--shifts sheet', the default): 0 of 8" in evidence and "--shifts matched'): 0 of 8" in evidence


def test_explain_names_each_items_largest_residual_its_phase_and_what_remains(tmp_path):
    """check --explain (issue 26): the parallel replay's motor speed and current are worst at a gear
    change, the shifts named as what remains; the motor torque is the model's (its command in %),
    explained; the fed-in engine torque is not; the JSON carries the same."""
    import json

    from test_cli import hdhils

    r = hdhils("check", "parallel", "--mode", "replay", "--explain", "--json", tmp_path / "c.json")
    assert r.returncode == 3, r.stderr
    entries = {e["item"]: e for e in json.loads((tmp_path / "c.json").read_text())["explain"]}
    assert set(entries) == {"vehicle speed", "motor speed", "motor torque", "RESS voltage", "RESS current", "RESS SOC",
                            "engine speed"}
    motor = entries["motor speed"]
    assert motor["phase"] == "gear change" and 9.6 <= motor["at_s"] <= 10.0 and abs(motor["residual"]) > 400.0
    assert "shifts" in motor["remains"] and entries["vehicle speed"]["phase"] == "gear change"
    assert "issue 26 cause 1" in entries["RESS current"]["remains"]
    assert ("  motor speed      slope 1.00870, r2 0.99838: fails slope, intercept; largest residual -493.3 at 9.8 s "
            "(gear change)") in r.stdout
