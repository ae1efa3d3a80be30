"""A procedure's runs on the HILS loop (hdhils.hil.runs, #31's first part): every run of the SOC
search a lock-step HIL run against the reference ECU emulator (in this process, or a process of its
own on a loopback bus), its log kept by name; the figures those of SILS; an injected fault makes the
mode not valid, naming the run; an ECU that does not answer is tried once more, then named."""
import numpy as np
import pytest

from hdhils import provenance
from hdhils.cycles import Cycle, load_cycle
from hdhils.hil.runs import HilRuns
from hdhils.params import reference
from hdhils.procedures.fuel_economy import Mode, nominal_voltage_v, run_mode
from hdhils.sim import simulator
from test_cli import assert_user_error, hdhils

JE05 = load_cycle("je05")


def _mode(seconds: float) -> Mode:
    keep = JE05.time_s <= seconds
    return Mode("city", Cycle(f"je05-{seconds:g}", JE05.time_s[keep], JE05.speed_kmh[keep], JE05.grade_pct[keep],
                              f"JE05's first {seconds:g} s"), True)


def _settings(ps):
    return dict(nominal_v=nominal_voltage_v(ps), density_kg_l=0.83, lower_heating_value_j_kg=43.0e6)


def test_a_mode_of_hil_runs_gives_the_sils_figures_and_keeps_each_runs_log(tmp_path):
    """JE05's first 240 s as a mode: the SOC search's runs as lock-step HIL runs against the
    emulator (the reference ECU at a 10 ms frame, its commands through the DBC's scaling) give the
    SILS mode's figures within the issue's limits (km/L within 1 %, the SOC found within 0.5
    point); each run's MDF4 log is kept as city-N.mf4, its provenance a valid lock-step HIL run."""
    ps = reference("parallel")
    mode = _mode(240)
    runs = HilRuns(0.01, tmp_path / "runs", "test")
    hil = run_mode(ps, mode, "AMT", simulate=runs, **_settings(ps))
    sils = run_mode(ps, mode, "AMT", simulate=simulator("parallel"), **_settings(ps))
    assert abs(hil.km_per_l / sils.km_per_l - 1.0) <= 0.01
    assert abs(hil.initial_soc_pct - sils.initial_soc_pct) <= 0.5
    assert hil.released == 0
    assert [r["run"] for r in runs.records] == [f"city-{k + 1}" for k in range(len(hil.iterations))]
    for record in runs.records:
        made, why = provenance.read(record["log"])
        assert record["valid"] and made["valid"] is True and made["mode"] == "lock-step", why
        assert made["ecu"]["kind"] == "emulator"


def test_a_manual_gearboxs_positions_are_imposed_and_told_the_ecu(tmp_path):
    """An MT's gear positions (Ch.1 §11 (1), hdhils's full-load schedule) in HIL runs: the model
    runs in the schedule's gears, the emulator shifts with them (the shift pattern on the bus) and the
    mode's figures are the SILS mode's with the same schedule (km/L within 1 %, SOC within 0.5 point:
    the issue's limits)."""
    from asammdf import MDF

    from hdhils.procedures.gears import full_load_schedule

    ps = reference("parallel")
    mode = _mode(180)
    schedule = full_load_schedule(ps, mode.cycle)
    runs = HilRuns(0.01, tmp_path / "runs", "test")
    hil = run_mode(ps, mode, "MT", simulate=runs, gear_schedule=schedule, **_settings(ps))
    sils = run_mode(ps, mode, "MT", simulate=simulator("parallel"), gear_schedule=schedule, **_settings(ps))
    assert abs(hil.km_per_l / sils.km_per_l - 1.0) <= 0.01
    assert abs(hil.initial_soc_pct - sils.initial_soc_pct) <= 0.5
    mid = mode.cycle.time_s[1:-1] + 0.5  # mid-sample: past a change's one step and the ECU's frame
    with MDF(runs.records[-1]["log"]) as f:
        for name in ("shift_p", "rx_shift_p"):  # the model's gear and the ECU's
            signal = f.get(name)
            assert np.array_equal(signal.samples[np.searchsorted(signal.timestamps, mid)], schedule[1:-1]), name


def test_a_fault_in_one_run_makes_the_mode_not_valid_and_names_the_run(tmp_path):
    """The emulator made to send a throttle beyond its limits from 50 s on in every run: each run's
    commands are released (the fail release of a HIL run), the run records say which and why, and
    the mode counts the released runs (not valid)."""
    from hdhils.hil.emulator import FaultyEcu, reference_ecu
    from hdhils.hil.interface import default_interface

    ps = reference("parallel")
    runs = HilRuns(0.01, None, "test", make_ecu=lambda ps_, frame_s, constants: FaultyEcu(
        reference_ecu(ps_, frame_s, constants), "range", 50.0, default_interface(ps_.model)))
    result = run_mode(ps, _mode(100), "AMT", simulate=runs, **_settings(ps))
    assert result.released > 0 and all(i.released > 0 for i in result.iterations)
    first = runs.records[0]
    assert first["run"] == "city-1" and first["valid"] is False and first["events"]
    assert "ACCkaido" in first["events"][0]["port"] and first["events"][0]["time_s"] >= 50.0


def test_procedures_with_the_emulator_refuse_what_a_hil_run_cannot_take(tmp_path):
    assert_user_error(hdhils("fuel-economy", "--ecu", "emulator", "--ecu-fmu", tmp_path / "x.fmu"),
                      "--ecu emulator runs hdhils's model against that ECU")


def test_the_runs_against_the_emulators_process_give_the_in_process_runs():
    """The emulator as a process of its own on a loopback bus (python-can-remote on 127.0.0.1), a
    new one for each run (the ECU starts anew with the model), the runs in lock-step: the SOC search
    of JE05's first 60 s gives the in-process runs' figures (the same ECU, the same frames: the SOC
    found within 0.01 point, km/L within 0.1 %)."""
    from hdhils.hil.interface import default_interface
    from hdhils.hil.runs import EmulatorRig

    ps = reference("parallel")
    mode = _mode(60)
    # an answer waited for up to 30 s of wall time (1 s by default): a loaded machine's child can lag a
    # frame's answer beyond 1 s, which in lock-step is a missed answer (released), not determinism lost
    rig = EmulatorRig("parallel", None, 10.0, None, default_interface("parallel"), realtime=False,
                      wait_for_ecu_s=120.0, answer_timeout_s=30.0)
    runs = HilRuns(0.01, None, "test", rig=rig, settle_s=0.0)
    on_bus = run_mode(ps, mode, "AMT", simulate=runs, **_settings(ps))
    here = run_mode(ps, mode, "AMT", simulate=HilRuns(0.01), **_settings(ps))
    assert on_bus.released == 0 and all(r["valid"] for r in runs.records), [r["events"][:2] for r in runs.records]
    assert on_bus.initial_soc_pct == pytest.approx(here.initial_soc_pct, abs=0.01)
    assert on_bus.km_per_l == pytest.approx(here.km_per_l, rel=1e-3)


def test_an_ecu_that_does_not_answer_is_tried_once_more_then_the_run_is_named():
    """No ECU on the bus: the run's wait for the first answer ends, the run is made once more after
    the settle time, and the procedure stops naming the run."""
    import can

    from hdhils.errors import HdhilsError
    from hdhils.hil.interface import default_interface
    from hdhils.hil.runs import BusRig

    ps = reference("parallel")
    with can.Bus(interface="virtual", channel="hdhils-silent", receive_own_messages=False) as bus:
        runs = HilRuns(0.01, None, "test", rig=BusRig(bus, default_interface("parallel"), realtime=False,
                                                      wait_for_ecu_s=0.2), settle_s=0.1)
        with pytest.raises(HdhilsError,
                           match=r"run city-1: no answer from the ECU within 0.2 s .*\(after one repeat\)"):
            run_mode(ps, _mode(20), "AMT", simulate=runs, **_settings(ps))


def test_an_interrupted_procedure_resumes_at_its_first_unfinished_run(tmp_path):
    """The SOC search interrupted in its third run (Ctrl-C in the ECU's start): the two finished
    runs' logs are kept, the third leaves none. Resumed, the two are taken from their logs (no new
    ECU made for them) and the search goes on from the third: the same mode, to the bit, as the
    search that was not interrupted."""
    from hdhils.hil.emulator import reference_ecu

    ps = reference("parallel")
    mode = _mode(80)  # JE05's first 80 s: a search of 4 runs (of its first 100 s, 3 before session 16's ECU, now 1)
    made = []

    def ecu(interrupt_at=None):
        def make(ps_, frame_s, constants):
            made.append(1)
            if interrupt_at is not None and len(made) == interrupt_at:
                raise KeyboardInterrupt
            return reference_ecu(ps_, frame_s, constants)
        return make

    whole = run_mode(ps, mode, "AMT", simulate=HilRuns(0.01, tmp_path / "whole", "t", make_ecu=ecu()), **_settings(ps))
    assert len(whole.iterations) >= 3
    runs_dir = tmp_path / "runs"
    made.clear()
    with pytest.raises(KeyboardInterrupt):
        run_mode(ps, mode, "AMT", simulate=HilRuns(0.01, runs_dir, "t", make_ecu=ecu(interrupt_at=3)), **_settings(ps))
    assert sorted(p.name for p in runs_dir.glob("*.mf4")) == ["city-1.mf4", "city-2.mf4"]
    made.clear()
    resumed_runs = HilRuns(0.01, runs_dir, "t", make_ecu=ecu(), resume=True)
    resumed = run_mode(ps, mode, "AMT", simulate=resumed_runs, **_settings(ps))
    assert [r.get("resumed", False) for r in resumed_runs.records][:3] == [True, True, False]
    assert len(made) == len(whole.iterations) - 2
    assert resumed.initial_soc_pct == whole.initial_soc_pct and resumed.km_per_l == whole.km_per_l
    assert [i.initial_soc_pct for i in resumed.iterations] == [i.initial_soc_pct for i in whole.iterations]


def test_the_hils_running_prerequisite_is_shown_by_valid_real_time_runs_with_an_actual_ecu():
    """Ch.3 §3-3 / Ch.4 §8-1-3 by the procedure's own HIL runs: shown when every run is a valid
    real-time run of this set against an actual ECU over CAN with its log kept; a run against the
    emulator, in lock-step, invalid, or without its log is named."""
    from hdhils.procedures import prerequisites as pr
    from test_verification import hil_run

    ps = reference("parallel")

    def run(name, log=True, **kwargs):
        return {**hil_run(ps=ps, **kwargs), "run": name, "log": f"r/runs/{name}.mf4" if log else None}

    shown = pr.hils_running("Ch.3 §3-3", "x", [run("city-1"), run("city-2")], ps)
    assert shown.status == pr.PASS and "every run (2)" in shown.evidence
    for bad, says in ((run("city-2", ecu="emulator"), "not an actual ECU over CAN"),
                      (run("city-2", mode="lock-step"), "not in real time"),
                      (run("city-2", valid=False), "INVALID"), (run("city-2", log=False), "its log not kept")):
        found = pr.hils_running("Ch.3 §3-3", "x", [run("city-1"), bad], ps)
        assert found.status == pr.NOT_SHOWN and "1 of 2 run(s)" in found.evidence and says in found.evidence
        assert "city-2:" in found.evidence
    assert pr.hils_running("Ch.3 §3-3", "hdhils's model (SILS)").status == pr.NOT_SHOWN


def test_verify_with_the_emulator_makes_its_hils_side_as_hil_runs_and_logs_them(tmp_path):
    """``verify --ecu emulator --lockstep --report DIR``: the one heap and the entire JE05 as HIL
    runs against the emulator (in the record's gears, told the ECU), logged as DIR/runs/one-heap.mf4
    and full.mf4; the HILS side judged from those runs' provenance: not shown, an emulator is not an
    actual ECU."""
    import json

    from test_verification import FULL, ONE_HEAP

    out, report = tmp_path / "v.json", tmp_path / "report"
    r = hdhils("verify", "--one-heap", ONE_HEAP, "--full", FULL, "--max-lag-s", "0.5", "--ecu", "emulator",
               "--lockstep", "--json", out, "--report", report)
    assert r.returncode == 3, r.stderr
    doc = json.loads(out.read_text())
    assert sorted(p.name for p in (report / "runs").glob("*.mf4")) == ["full.mf4", "one-heap.mf4"]
    assert [run["run"] for run in doc["provenance"]["hil_runs"]] == ["one-heap", "full"]
    side = next(p for p in doc["prerequisites"] if p["short"] == "HILS side")
    assert side["status"] == "not shown" and "not an actual ECU over CAN" in side["evidence"]
    assert doc["full"]["items"]["vehicle_speed"]["r2"] > 0.999
    assert doc["full"]["gear_mismatch_points"] == 0 and doc["one_heap"]["gear_mismatch_points"] == 0
    page = (report / "index.html").read_text()
    assert "Runs on the HILS loop" in page and "one-heap.mf4" in page and "full.mf4" in page


def test_a_procedure_on_a_can_bus_without_an_ecu_stops_naming_its_first_run(tmp_path):
    """``fuel-economy --ecu can`` on a bus with no ECU on it (python-can's virtual bus): the first
    run waits for the ECU's first answer, is made once more after the settle time, and the command
    stops with one line naming the run, exit 1, nothing written."""
    out = tmp_path / "fe.json"
    r = hdhils("fuel-economy", "--ecu", "can", "--can-interface", "virtual", "--channel", "hdhils-nobody", "--lockstep",
               "--wait-for-ecu", "0.2", "--ecu-settle-s", "0.1", "--json", out)
    last = r.stderr.strip().splitlines()[-1]  # after the kernel's compile note, on a cold cache
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert last.startswith("hdhils: error: city mode, SOC search run 1 (initial SOC 60.00 %): run city-1: no "
                           "answer from the ECU within 0.2 s") and last.endswith("(after one repeat)")
    assert not out.exists()


def test_the_invalid_runs_are_named_with_their_first_event_and_log():
    """The procedure's warnings after HIL runs: per mode the runs released, then each invalid run
    by name with its reasons, its first event and its log."""
    from types import SimpleNamespace

    from hdhils.cli.procedure import released_warnings

    city = SimpleNamespace(released=3, iterations=[SimpleNamespace(released=3), SimpleNamespace(released=0)])
    runs = [{"run": "city-1", "valid": False, "reasons": ["fail-release events: 3 (limit 0)"],
             "events": [{"port": "ACCkaido", "cause": "out of limits", "time_s": 50.0}], "log": "r/runs/city-1.mf4"},
            {"run": "city-2", "valid": True, "reasons": [], "events": [], "log": "r/runs/city-2.mf4"}]
    lines = released_warnings(SimpleNamespace(modes={"city": city}), runs)
    assert lines[0].startswith("city: the ECU's commands were released in 1 of 2 run(s) (3 event(s)): not valid")
    assert lines[1] == ("run city-1 INVALID: fail-release events: 3 (limit 0) (first: ACCkaido, out of limits at "
                        "50.00 s); its log r/runs/city-1.mf4")
    assert len(lines) == 2


def test_lock_step_runs_in_this_process_take_the_procedures_interface(tmp_path):
    """--ecu emulator --lockstep --interface default-j1939: the runs are made on it (before, the
    in-process runs took the default whatever --interface said, while the record named it)."""
    from asammdf import MDF

    from hdhils.hil.interface import default_interface

    ps = reference("parallel")
    runs = HilRuns(0.01, tmp_path / "runs", "test", interface=default_interface("parallel", j1939=True))
    runs(ps, JE05.time_s[:11], JE05.speed_kmh[:11], run_name="city-1")
    with MDF(tmp_path / "runs" / "city-1.mf4") as f:
        assert set(f.get("CAN_DataFrame.IDE").samples) == {1}
