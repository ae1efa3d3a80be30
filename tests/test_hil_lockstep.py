"""A HILS run in lock-step against the reference ECU emulator over python-can's virtual bus (one
process, no network): the same run as the SILS one but for the frame's delay, for both models;
fail release when the ECU stops, sends values beyond the limits or garbage; the motor mode the
ECU sends acting frame by frame."""
import numpy as np
import pytest

from hdhils.cycles import load_cycle
from hdhils.hil.emulator import FaultyEcu, reference_ecu
from hdhils.hil.interface import default_interface
from hdhils.hil.lockstep import run_lockstep
from hdhils.params import reference
from hdhils.sim.parallel_sils import simulate

PS = reference("parallel")
JE05 = load_cycle("je05")
T, V = JE05.time_s[:121], JE05.speed_kmh[:121]  # JE05's first 120 s: a start, shifts 2 to 4, braking


@pytest.fixture(scope="module")
def sils():
    return simulate(PS, T, V)


def test_lockstep_gives_the_sils_run_but_for_the_frame(sils):
    """10 ms frames through the default DBC: vehicle speed r² >= 0.999 and fuel within 1 % of the
    SILS run (the issue's equivalence); measured here: r² 0.99999+, |dv| 0.3 km/h, fuel 0.03 %
    over JE05's first 300 s. No fail release: the run is valid."""
    result = run_lockstep(PS, T, V, channel="test-equivalence")
    run = result.run
    assert result.frames == 12000 and result.valid and result.state.events == []
    assert np.array_equal(run.time_s, sils.time_s)
    r2 = np.corrcoef(run.channels["Speed_Out"], sils.channels["Speed_Out"])[0, 1] ** 2
    assert r2 >= 0.999 and abs(run.fuel_l / sils.fuel_l - 1.0) <= 0.01, (r2, run.fuel_l, sils.fuel_l)


@pytest.mark.parametrize("fault, port, cause", [("stop", "ACCkaido", "timeout"), ("range", "ACCkaido", "out of limits"),
                                                ("garbage", "Tq_Ref", "undecodable frame")])
def test_fail_release_keeps_the_run_going_and_marks_it_invalid(fault, port, cause):
    ecu = FaultyEcu(reference_ecu(PS, 0.01), fault, 30.0, default_interface("parallel"))
    result = run_lockstep(PS, T[:41], V[:41], ecu=ecu, channel=f"test-{fault}")
    events = {(e.port, e.cause) for e in result.state.events}
    assert not result.valid and (port, cause) in events, events
    first = min(e.time_s for e in result.state.events)
    assert 30.0 <= first <= 30.0 + 0.05 + 0.02  # the fault, and (stop) the 50 ms timeout
    assert result.run.time_s[-1] == pytest.approx(40.0)  # the log goes on to the end
    released = result.run.channels["Eng_Tq"][result.run.time_s > 31.0]
    assert np.all(released <= 1.0)  # fuel cut, throttle 0: the engine no longer drives


def test_the_series_model_in_lockstep_gives_its_sils_run():
    """The series model against its reference ECU outside the loop, through the default series
    DBC, JE05's first 120 s: vehicle speed r² >= 0.999, fuel within 1 % (measured over 300 s: r²
    0.9999993, |dv| 0.33 km/h, fuel +0.004 %)."""
    from hdhils.sim.series_sils import simulate as series_simulate

    ps = reference("series")
    sils = series_simulate(ps, T, V)
    result = run_lockstep(ps, T, V, channel="test-series")
    run = result.run
    assert result.valid and np.array_equal(run.time_s, sils.time_s)
    r2 = np.corrcoef(run.channels["Vehicle_Speed"], sils.channels["Vehicle_Speed"])[0, 1] ** 2
    assert r2 >= 0.999 and abs(run.fuel_l / sils.fuel_l - 1.0) <= 0.01, (r2, run.fuel_l, sils.fuel_l)


def test_the_series_model_beyond_its_rotation_limit_in_lockstep_gives_its_sils_run():
    """80 km/h asked of the series bus, whose motor reaches upper_rev at ~61 km/h, for 50 s: the
    SOC at the end within 0.1 percentage point of the SILS run's (measured 0.02: 35.27 and 35.25 %).
    With the hard cut at upper_rev (``upper_rev_taper_rpm`` 0) the ECU's rate decides the energy of
    a full/none limit cycle: 34.98 % in SILS, 50.25 % with 10 ms frames (docs/hil.md)."""
    from hdhils.sim.series_sils import simulate as series_simulate

    ps, t = reference("series"), np.arange(0.0, 91.0)
    v = np.minimum(2.0 * t, 80.0)
    sils = series_simulate(ps, t, v, soc_pct=51.0).channels["RESS_SOC"][-1]
    hil = run_lockstep(ps, t, v, soc_pct=51.0, channel="test-series-limit").run.channels["RESS_SOC"][-1]
    assert sils < 40.0 and abs(hil - sils) <= 0.1, (hil, sils)


class OverrideFrom:
    """The reference ECU, but for ``commands`` (by port) from ``after_s`` on."""

    def __init__(self, after_s, **commands):
        self.ecu, self.after_s, self.commands, self.t = reference_ecu(PS, 0.01), after_s, commands, 0.0
        self.frame_s = 0.01

    def step(self, values):
        now, self.t = self.t, self.t + self.frame_s
        commands = self.ecu.step(values)
        return {**commands, **self.commands} if now >= self.after_s - 1e-9 else commands


def test_the_motor_mode_is_the_ecus_frame_by_frame(sils):
    """Reduction_ON from the bus acts in the frame it comes: the motor gives torque until 60 s and
    none after (mode 0), while the reference ECU goes on asking for it."""
    result = run_lockstep(PS, T, V, ecu=OverrideFrom(60.0, Reduction_ON=0.0), channel="test-motor-mode")
    run = result.run
    before, after = run.time_s < 59.9, run.time_s > 60.1
    assert np.max(np.abs(run.channels["Motor_Tq"][before])) > 50.0
    assert np.max(np.abs(run.channels["Motor_Tq"][after])) < 1e-6
    assert np.max(np.abs(run.channels["Motor_Tq_ref"][after])) > 50.0  # still commanded
    assert result.valid  # a command within its limits: no fail release


def test_the_exhaust_brake_is_the_ecus_frame_by_frame():
    """EXHB_In from the bus switches the engine to eg_tq_exbr_map from 60 s: while the engine is
    driven at closed throttle (fuel cut) it brakes harder than the same run's without it."""
    plain = run_lockstep(PS, T, V, channel="test-exhb-off").run
    braked = run_lockstep(PS, T, V, ecu=OverrideFrom(60.0, EXHB_In=1.0), channel="test-exhb-on").run
    early = plain.time_s < 59.9
    assert np.array_equal(plain.channels["Eng_Tq"][early], braked.channels["Eng_Tq"][early])
    motoring = (plain.time_s > 60.1) & (plain.channels["Eng_Tq"] < -1.0)
    assert motoring.sum() > 10
    assert np.mean(braked.channels["Eng_Tq"][motoring]) < np.mean(plain.channels["Eng_Tq"][motoring]) - 10.0


def test_a_run_is_valid_only_within_every_criterion():
    """docs/hil.md "When a run is valid": fail release (a late ECU's included), overruns beyond the
    limit, a frame started later than the jitter limit each make it invalid, named in its reasons.
    (Before, a run with jitter p99 2.3 ms and max 8.3 ms was "valid".)"""
    from hdhils.hil.interface import LATE, CommandState
    from hdhils.hil.loop import HilResult, Timing

    def result(jitter_us, overruns=0, late=False):
        timing = Timing(True, 1000.0, jitter_us=list(jitter_us), io_us=[100.0] * len(jitter_us),
                        model_us=[50.0] * len(jitter_us), overruns=overruns)
        timing.late_starts = sum(j > 1000.0 for j in jitter_us)
        state = CommandState(default_interface("parallel"))
        state.fault = LATE if late else None
        state.commands(0.0)  # a late ECU: every command released, an event each
        return HilResult(None, state, timing.summary(0), len(jitter_us))

    assert result([3.0] * 99 + [900.0]).valid
    slow = result([3.0] * 98 + [2300.0, 8300.0])
    assert not slow.valid and slow.reasons == ["frames started later than 1 ms (jitter): 2 (limit 0)"]
    assert not result([3.0] * 100, overruns=1).valid
    late = result([3.0] * 100, late=True)
    assert not late.valid and {e.cause for e in late.state.events} == {LATE}
    assert late.reasons[0].startswith("fail-release events (timeouts, limits, undecodable frames, late answers): ")


@pytest.mark.parametrize("model", ["parallel", "series"])
def test_the_j1939_default_gives_the_11_bit_run(model):
    """The same messages on J1939's 29-bit identifiers (proprietary B parameter groups, the HILS at
    source address 0x80, the ECU at 0x81): the run is the 11-bit one, sample for sample."""
    ps, t, v = reference(model), T[:61], V[:61]
    j1939 = run_lockstep(ps, t, v, interface=default_interface(model, j1939=True), channel=f"test-j1939-{model}")
    plain = run_lockstep(ps, t, v, channel=f"test-11-bit-{model}")
    assert j1939.valid and j1939.state.events == [] and j1939.run.channels["Distance"][-1] > 0.2
    for name, values in plain.run.channels.items():
        assert np.array_equal(values, j1939.run.channels[name], equal_nan=True), name


def test_a_converted_invalid_run_keeps_its_events_and_frames(tmp_path):
    """convert writes what a table cannot hold beside it: the events of a run whose ECU stopped at
    10 s (before, the CSV of an invalid run showed none of them) and the CAN frames both ways."""
    import csv

    from hdhils.cli import main
    from hdhils.hil.log import PieceLog
    from hdhils.sim.signals import channel_units

    out = tmp_path / "stopped.mf4"
    log = PieceLog(out, channel_units("parallel"), "a test run")
    ecu = FaultyEcu(reference_ecu(PS, 0.01), "stop", 10.0, default_interface("parallel"))
    result = run_lockstep(PS, T[:16], V[:16], ecu=ecu, channel="test-convert", log=log)
    log.close(result.run.time_s, result.run.channels)
    assert not result.valid
    assert main(["convert", str(out), "-o", str(tmp_path / "stopped.csv")]) == 0
    with open(tmp_path / "stopped.events.csv") as f:
        events = list(csv.DictReader(f))
    assert len(events) == len(result.state.events) > 0
    assert {e["event"] for e in events} >= {"ACCkaido (ThrottleCmd): timeout"}
    with open(tmp_path / "stopped.frames.csv") as f:
        frames = list(csv.DictReader(f))
    sent = [r for r in frames if r["direction"] == "tx"]
    assert len(sent) == 5 * 1500 and sent[0]["id"] == "0x100" and len(sent[0]["data"]) == 16
    assert all(float(r["time_s"]) < 10.05 for r in frames if r["direction"] == "rx")  # none after the ECU stopped


def test_a_can_fd_message_of_64_bytes_runs_and_is_logged_whole(tmp_path):
    """The driver's message as a 64-byte CAN FD frame: the run is the classic one's, the log keeps
    its 64 bytes (DLC 15) and the 8 of the others."""
    from asammdf import MDF

    from hdhils.hil.defaults import default_dbc, default_toml
    from hdhils.hil.interface import load_interface
    from hdhils.hil.log import PieceLog
    from hdhils.sim.signals import channel_units
    from test_hil_interface import can_fd

    dbc = default_dbc("parallel").replace("BO_ 256 HILS_Driver: 8 HILS", "BO_ 256 HILS_Driver: 64 HILS")
    (tmp_path / "fd.dbc").write_text(dbc.replace("\r\n", "\n") + can_fd(256))
    (tmp_path / "fd.toml").write_text(default_toml("parallel", "fd.dbc"))
    interface = load_interface(tmp_path / "fd.toml")
    assert interface.data_bytes == 64
    log = PieceLog(tmp_path / "fd.mf4", channel_units("parallel"), "a test run", data_bytes=interface.data_bytes)
    t, v = T[:31], V[:31]
    run = run_lockstep(PS, t, v, interface=interface, channel="test-fd", log=log)
    log.close(run.run.time_s, run.run.channels)
    plain = run_lockstep(PS, t, v, channel="test-fd-plain")
    assert run.valid and np.array_equal(run.run.channels["Speed_Out"], plain.run.channels["Speed_Out"])
    with MDF(tmp_path / "fd.mf4") as f:
        frames = f.get("CAN_DataFrame").samples
    driver = frames[frames["CAN_DataFrame.ID"] == 0x100]
    assert frames["CAN_DataFrame.DataBytes"].shape[1] == 64 and len(driver) == 3000
    assert set(driver["CAN_DataFrame.DLC"]) == {15} and set(driver["CAN_DataFrame.DataLength"]) == {64}
    assert set(frames[frames["CAN_DataFrame.ID"] == 0x101]["CAN_DataFrame.DataLength"]) == {8}
