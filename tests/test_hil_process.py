"""The HILS against the reference ECU emulator in a process of its own, over python-can-remote on
127.0.0.1 (the loopback bus of ``hdhils hil --with-emulator``): lock-step runs (deterministic) give
the SILS run; the emulator's faults are released; the MDF4 log holds the signals, the commands,
the CAN frames both ways and the events, and survives a killed run. Real time is run once, short,
for its outputs only: its timing is the benchmark's (benchmarks/hil_timing.py), never asserted."""
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from asammdf import MDF

from hdhils import provenance
from hdhils.cycles import load_cycle
from hdhils.hil.bus import loopback_bus
from hdhils.hil.interface import default_interface
from hdhils.hil.loop import run_hil
from hdhils.params import reference
from hdhils.procedures.prerequisites import hils_run_reasons
from hdhils.sim.parallel_sils import simulate
from test_cli import assert_user_error, hdhils

PS = reference("parallel")
JE05 = load_cycle("je05")


def test_lockstep_against_the_emulator_process_gives_the_sils_run(tmp_path):
    """JE05's first 60 s (the start at 22 s, shifts) through the default DBC over the loopback bus:
    vehicle speed r² >= 0.999 and fuel within 1 % of the SILS run (measured: r² 0.9999993, fuel
    +0.08 %); the log's groups as documented (hdhils.hil.log); the log converts to CSV."""
    out, summary = tmp_path / "run.mf4", tmp_path / "s.json"
    r = hdhils("hil", "--cycle", "je05", "--duration", "60", "--lockstep", "--with-emulator", "-o", out,
               "--json", summary)
    assert r.returncode == 0 and "run valid" in r.stdout, r.stdout + r.stderr
    doc = json.loads(summary.read_text())
    assert doc["frames"] == 6000 and doc["valid"] is True and doc["events"] == [] and doc["mode"] == "lock-step"
    assert doc["jitter_p99_us"] is None and doc["compute_p99_us"] > 0  # no wall clock in lock-step
    keep = JE05.time_s <= 60.0
    sils = simulate(PS, JE05.time_s[keep], JE05.speed_kmh[keep])
    with MDF(out) as f:
        speed = f.get("Speed_Out")
        assert speed.unit == "km/h" and speed.samples.size == 601
        r2 = np.corrcoef(speed.samples, sils.channels["Speed_Out"])[0, 1] ** 2
        fuel = f.get("Fuel_Consumption").samples[-1]
        assert r2 >= 0.999 and abs(fuel / sils.fuel_l - 1.0) <= 0.01, (r2, fuel, sils.fuel_l)
        assert f.get("rx_ACCkaido").samples.size == f.get("applied_ACCkaido").samples.size == 600
        direction = f.get("CAN_DataFrame.Dir").samples
        sent = len(default_interface("parallel").messages("to_ecu"))  # 5: the gear pattern's among them
        assert np.sum(direction == 1) == sent * 6000 and np.sum(direction == 0) >= 2 * 6000 - 2
        assert f.get("event").samples.size == 0 and f.get("frame_io_us").samples.size == 5999
        assert [g.channel_group.acq_name for g in f.groups] == ["signals", "commands", "timing", "CAN", "events"]
    csv = tmp_path / "run.csv"
    assert hdhils("convert", out, "-o", csv).returncode == 0 and "Speed_Out" in csv.read_text().splitlines()[0]
    # the provenance, in the log's header, in the summary and carried by convert: the emulator is no actual ECU
    for path in (out, summary, csv):
        made, why = provenance.read(path)
        assert made is not None, why
        assert made["artefact"] == "hil-run" and made["ecu"]["kind"] == "emulator" and made["mode"] == "lock-step"
        assert made["valid"] is True and made["parameters_sha256"] == PS.sha256()
        assert made["ecu"]["interface_sha256"] == default_interface("parallel").sha256()
    assert hils_run_reasons(made, PS) == ["ECU: hdhils's reference ECU model as an ECU on a bus (the emulator), not "
                                          "an actual ECU over CAN", "run in lock-step, not in real time"]


def test_the_j1939_default_across_processes(tmp_path):
    """The emulator process on J1939's 29-bit identifiers (python-can-remote carries the format):
    valid, the same run as on 11-bit ones, every frame of the log marked 29-bit."""
    runs = {}
    for name, extra in (("j1939", ["--interface", "default-j1939"]), ("plain", [])):
        out = runs[name] = tmp_path / f"{name}.mf4"
        r = hdhils("hil", "--cycle", "je05", "--duration", "30", "--lockstep", "--with-emulator", *extra, "-o", out)
        assert r.returncode == 0 and "run valid" in r.stdout, r.stdout + r.stderr
    with MDF(runs["j1939"]) as a, MDF(runs["plain"]) as b:
        assert np.array_equal(a.get("Eng_Tq").samples, b.get("Eng_Tq").samples)
        assert np.all(a.get("CAN_DataFrame.IDE").samples == 1) and np.all(b.get("CAN_DataFrame.IDE").samples == 0)
        assert set(a.get("CAN_DataFrame.ID").samples >> 8 & 0xFFFF) == {0xFF00, 0xFF01, 0xFF02, 0xFF03, 0xFF04,
                                                                        0xFF10, 0xFF11}


def test_the_series_model_against_its_emulator_process(tmp_path):
    out = tmp_path / "run.mf4"
    r = hdhils("hil", "series", "--cycle", "je05", "--duration", "30", "--lockstep", "--with-emulator", "-o", out)
    assert r.returncode == 0 and "run valid" in r.stdout, r.stdout + r.stderr
    with MDF(out) as f:
        assert f.get("Vehicle_Speed").samples.size == 301 and f.get("rx_ECU_Tq_ref_In").samples.size == 300


def test_pedals_from_a_file_through_the_default_interface_written_back(tmp_path):
    """--driver-file in place of the driver model (30 % accelerator from 5 to 20 s, then braking),
    through the default interface and DBC written to files and read back."""
    iface, dbc, pedals = tmp_path / "iface.toml", tmp_path / "v.dbc", tmp_path / "pedals.csv"
    assert hdhils("hil", "--write-default-dbc", "parallel", dbc).returncode == 0
    iface.write_text(hdhils("hil", "--print-default-interface", "parallel").stdout.replace('dbc = "default"',
                                                                                         'dbc = "v.dbc"'))
    t = np.arange(0.0, 25.05, 0.1)
    rows = [f"{x:.1f},{30.0 if 5 < x < 20 else 0.0},{20.0 if x > 21 else 0.0}" for x in t]
    pedals.write_text("time_s,accelerator_pct,brake_pct\n" + "\n".join(rows) + "\n")
    out = tmp_path / "run.mf4"
    r = hdhils("hil", "--driver-file", pedals, "--lockstep", "--with-emulator", "--interface", iface, "-o", out)
    assert r.returncode == 0, r.stderr
    with MDF(out) as f:
        speed = f.get("Speed_Out").samples
    assert speed[50] < 0.1 and speed[200] > 30.0 and speed[-1] < speed[210]  # off, away, braking
    # Ch.5 §5-2 (1)'s one heap of a manual gearbox: the file's gear imposed on the model (the ECU told
    # it as the shift pattern), its clutch in place of the ECU's
    gear = np.where(t < 12.0, 2, 4)  # 4th: not the ECU's own choice at that speed
    rows = [f"{x:.1f},{30.0 if 5 < x < 20 else 0.0},0,{g},{100.0 if x < 11.8 or x > 12.5 else 0.0}"
            for x, g in zip(t, gear)]
    pedals.write_text("time_s,accelerator_pct,brake_pct,shift_p,clutch_pct\n" + "\n".join(rows) + "\n")
    r = hdhils("hil", "--driver-file", pedals, "--lockstep", "--with-emulator", "--interface", iface, "-o", out)
    assert r.returncode == 0, r.stderr
    with MDF(out) as f:
        shift, clutch, told = (f.get(name) for name in ("shift_p", "CL_q_1", "rx_shift_p"))
    at = np.searchsorted(shift.timestamps, [11.0, 13.0])
    assert list(shift.samples[at]) == [2, 4]
    assert list(told.samples[np.searchsorted(told.timestamps, [11.0, 13.0])]) == [2, 4]  # the ECU shifted with it
    assert clutch.samples[np.searchsorted(clutch.timestamps, 12.2)] < 1.0  # the file's, not the ECU's


def test_user_errors_of_the_hil_command(tmp_path):
    out = tmp_path / "r.mf4"
    assert_user_error(hdhils("hil", "--cycle", "je05", "-o", out), "--can-interface NAME --channel CH",
                      "--with-emulator")
    assert_user_error(hdhils("hil", "--cycle", "je05", "--with-emulator", "-o", tmp_path / "r.csv"),
                      "hil logs to ASAM MDF4 (.mf4)", "hdhils convert")
    assert_user_error(hdhils("hil", "--cycle", "je05", "--can-interface", "nosuch", "--channel", "x", "-o", out),
                      "--can-interface nosuch --channel x: python-can could not open the bus", "socketcan")
    r = hdhils("hil", "--cycle", "je05", "--can-interface", "virtual", "--channel", "nobody-here",
               "--wait-for-ecu", "0.3", "-o", out)
    assert r.returncode == 1 and "Traceback" not in r.stderr  # after the stage's line, the error's
    assert r.stderr.splitlines()[-1].startswith("hdhils: error: no answer from the ECU within 0.3 s (--wait-for-ecu)")
    assert_user_error(hdhils("hil", "--write-default-dbc", "hybrid", tmp_path / "h.dbc"),
                      "--write-default-dbc: expected the model parallel or series, found 'hybrid'")
    iface = tmp_path / "p.toml"
    iface.write_text(hdhils("hil", "--print-default-interface", "parallel").stdout)
    assert_user_error(hdhils("hil", "series", "--cycle", "je05", "--with-emulator", "--interface", iface, "-o", out),
                      "an interface of the parallel model; the vehicle is series")
    assert_user_error(hdhils("ecu-emulator", "parallel", "--can-interface", "virtual", "--channel", "x",
                             "--fault", "melt"), "--fault", "melt")
    assert not out.exists() and not list(tmp_path.glob(".*")) and not list(tmp_path.glob("*.mf4"))


@pytest.mark.parametrize("fault, cause", [("stop", "timeout"), ("range", "out of limits"),
                                          ("garbage", "undecodable frame"), ("late", "timeout")])
def test_the_emulator_process_misbehaving_is_released(fault, cause):
    """``hdhils ecu-emulator --fault`` in a second process from 10 s on: the HILS in lock-step sees
    the fault, releases the commands to their safe defaults, goes on to the end and marks the run
    invalid. "late": each answer 0.2 s late, beyond the lock-step's 0.05 s wait: the model goes on
    without it and the 50 ms timeout (model time) acts."""
    t, v = JE05.time_s[:13], JE05.speed_kmh[:13]
    with loopback_bus(f"test-fault-{fault}") as (bus, url):
        child = subprocess.Popen([sys.executable, "-m", "hdhils", "ecu-emulator", "parallel", "--can-interface",
                                  "remote", "--channel", url, "--fault", fault, "--fault-after", "10",
                                  "--late-ms", "200", "--idle-exit", "2"], stderr=subprocess.PIPE, text=True)
        try:
            result = run_hil(PS, t, v, bus=bus, interface=default_interface("parallel"), realtime=False,
                             wait_for_ecu_s=120.0, answer_timeout_s=0.05)
        finally:
            child.terminate()
            child.wait(10)
    causes = {e.cause for e in result.state.events}
    assert not result.valid and cause in causes, causes
    # the emulator's clock is the frames it answered, counting the one or two sent while the HILS waited for it
    assert min(e.time_s for e in result.state.events) >= 10.0 - 0.05
    assert result.frames == 1200 and result.run.time_s[-1] == pytest.approx(12.0)


def test_a_late_ecu_is_released_in_real_time():
    """An ECU whose every answer comes 30 ms late from 1 s on (three 10 ms frames) falls behind the
    frames: its commands are released ("late answer") and the run is invalid. (Before, a late
    ECU was never released: 0 events and a "valid" run, the vehicle standing.) How far behind it
    falls, and from when (a slow machine's emulator lags before its fault), is this machine's;
    that it does is not."""
    t, v = JE05.time_s[:4], JE05.speed_kmh[:4]
    with loopback_bus("test-late-real-time") as (bus, url):
        child = subprocess.Popen([sys.executable, "-m", "hdhils", "ecu-emulator", "parallel", "--can-interface",
                                  "remote", "--channel", url, "--fault", "late", "--fault-after", "1",
                                  "--late-ms", "30", "--idle-exit", "2"], stderr=subprocess.PIPE, text=True)
        try:
            result = run_hil(PS, t, v, bus=bus, interface=default_interface("parallel"), realtime=True,
                             wait_for_ecu_s=120.0)
        finally:
            child.terminate()
            child.wait(10)
    late = [e for e in result.state.events if e.cause == "late answer"]
    assert late and not result.valid
    assert result.timing["answers_behind_max"] >= 2 and result.timing["latency_max_us"] > 20000
    assert any(r.startswith("fail-release events") for r in result.reasons)


def test_a_killed_run_leaves_a_readable_log(tmp_path):
    """SIGKILL in the middle of a run logging in 1 s pieces: the MDF4 file opens with asammdf and
    holds the run up to its last piece; no temporary file is left behind."""
    out = tmp_path / "run.mf4"
    run = subprocess.Popen([sys.executable, "-m", "hdhils", "hil", "--cycle", "je05", "--lockstep", "--with-emulator",
                            "--log-piece-s", "1", "-o", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while not out.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(3.0)
    run.send_signal(signal.SIGKILL)
    run.wait()
    time.sleep(3.0)  # the writer saves what it has been sent, then ends
    with MDF(out) as f:
        speed = f.get("Speed_Out")
        assert speed.timestamps[-1] >= 1.0 and speed.samples.size == round(speed.timestamps[-1] * 10) + 1
        assert f.get("CAN_DataFrame.ID").samples.size > 0
    assert [p.name for p in tmp_path.iterdir()] == ["run.mf4"]


def test_a_short_real_time_run_reports_its_timing(tmp_path):
    """3 s against the wall clock: the summary's timing keys and the log's per-frame timing (their
    values are this machine's: not asserted)."""
    out, summary = tmp_path / "run.mf4", tmp_path / "s.json"
    r = hdhils("hil", "--cycle", "je05", "--duration", "3", "--with-emulator", "-o", out, "--json", summary)
    assert r.returncode in (0, 3), r.stderr
    doc = json.loads(summary.read_text())
    assert doc["mode"] == "real time" and doc["frames"] == 300
    assert all(doc[k] is not None for k in ("overruns", "jitter_p50_us", "jitter_p99_us", "jitter_max_us",
                                            "compute_p99_us"))
    assert [c["limit"] for c in doc["criteria"]] == [0, 0, 0] and doc["max_jitter_us"] == 1000.0
    assert doc["valid"] == all(c["ok"] for c in doc["criteria"]) == (doc["reasons"] == [])
    assert doc["valid"] == (doc["fail_release_valid"] and doc["overruns"] <= doc["overrun_limit"]
                            and doc["late_starts"] == 0)
    assert (r.returncode == 0) == doc["valid"] == doc["provenance"]["valid"]
    assert doc["latency_p50_us"] > 0 and doc["answers_behind_max"] is not None
    with MDF(out) as f:
        assert f.get("frame_jitter_us").samples.size == 299 and f.get("frame_overrun").samples.size == 299
