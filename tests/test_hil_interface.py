"""The interface conversion model (Ch.1 §9, hdhils.hil.interface): DBC signals bound to the Table 2 /
3 ports, level tuning and fail release, over python-can's virtual bus (one process, no network)."""
import re

import can
import numpy as np
import pytest

from hdhils.errors import HdhilsError
from hdhils.hil.bus import send
from hdhils.hil.defaults import default_dbc, default_toml
from hdhils.hil.interface import CommandState, default_interface, load_interface

PARALLEL_COMMANDS = {"ACCkaido", "Rev_demand", "Tq_Ref", "IG_In", "ST_In", "Fuel_cut", "Rev_control_demand", "CL_q_1",
                     "BR_TQ_N", "shift_p", "Reduction_ON", "EXHB_In"}  # what the reference ECU gives, and EXHB
SERIES_COMMANDS = {"Rev_demand", "ECU_ref_Power", "Gen_ref_rev", "Keyon_In", "Fuel_cut", "Rev_control_demand",
                   "Engine_Start_active", "ECU_Tq_ref_In", "BR_TQ_In", "Reduction_ON", "EXHB_In"}  # no ST_In: the
# generator cranks


def test_the_defaults_cover_the_reference_ecus_commands_and_inputs():
    p, s = default_interface("parallel"), default_interface("series")
    assert {b.port for b in p.from_ecu} == PARALLEL_COMMANDS and {b.port for b in s.from_ecu} == SERIES_COMMANDS
    assert {"accelerator_pct", "brake_pct", "Speed_Out", "Ne_out", "Ni_rpm", "No_rpm", "Eng_Tq", "MotorDriveTqMax",
            "MotorRegenTqMax", "RESS_SOC"} <= {b.port for b in p.to_ecu}
    assert all(b.timeout_s == 0.05 for b in p.from_ecu) and all(v == 0.01 for v in p.periods_s.values())


def test_the_frame_commands_are_the_models_own_and_all_bound(tmp_path):
    """An ECU commands frame by frame what the model takes per frame (the defaults: all of it); an
    input the model holds for a run, a missing command, an output derived after the run: refused."""
    from hdhils.sim.parallel_sils import FRAME_INPUTS
    from hdhils.sim.series_sils import FRAME_INPUTS as SERIES_INPUTS

    assert set(FRAME_INPUTS) == PARALLEL_COMMANDS and set(SERIES_INPUTS) == SERIES_COMMANDS
    (tmp_path / "v.dbc").write_text(default_dbc("parallel"))
    text = default_toml("parallel", "v.dbc")
    cases = [(text.replace('port = "CL_q_1"', 'port = "Tq_limit_switch"'), "port 'Tq_limit_switch': an input the parallel model "
              "holds for the run"),
             (text.replace('port = "CL_q_1"', 'port = "BR_TQ_N"'), "from_ecu: no binding for CL_q_1"),
             (text.replace('port = "No_rpm"', 'port = "Nc_rpm"'), "port 'Nc_rpm': an output the parallel model "
              "derives after the run")]
    for k, (doc, words) in enumerate(cases):
        (tmp_path / f"i{k}.toml").write_text(doc)
        with pytest.raises(HdhilsError, match=words.replace("(", r"\(").replace(")", r"\)")):
            load_interface(tmp_path / f"i{k}.toml")


def sent_to_ecu(iface, values: dict, channel: str) -> list:
    """The frames the HILS sends for ``values``, as an ECU on python-can's virtual bus receives them."""
    with can.Bus(interface="virtual", channel=channel, receive_own_messages=False) as hils, \
            can.Bus(interface="virtual", channel=channel) as ecu:
        send(hils, iface.encode(values))
        return [ecu.recv(timeout=1.0) for _ in iface.messages("to_ecu")]


def test_a_frame_round_trip_over_the_virtual_bus():
    iface = default_interface("parallel")
    values = {b.port: 0.0 for b in iface.to_ecu} | {"Speed_Out": 42.37, "Ne_out": 1234.5, "Eng_Tq": -56.7,
                                                   "RESS_Current": 123.4, "shift_p": 4}
    got = {}
    for msg in sent_to_ecu(iface, values, "hdhils-test"):
        got.update(iface.database.decode_message(msg.arbitration_id, msg.data))
    assert got["VehicleSpeed"] == pytest.approx(42.37, abs=0.005)  # 0.01 km/h per bit
    assert got["EngineSpeed"] == pytest.approx(1234.5, abs=0.125) and got["EngineTorque"] == pytest.approx(-56.7)
    assert got["RESSCurrent"] == pytest.approx(123.4) and got["GearPosition"] == 4


def ecu_frame(iface, message, **signals):
    m = iface.database.get_message_by_name(message)
    full = {s.name: 0 for s in m.signals} | signals
    return m.frame_id, m.encode(full)


def test_fail_release_timeout_limits_garbage_and_recovery():
    iface = default_interface("parallel")
    state = CommandState(iface)
    assert state.commands(0.0)["Fuel_cut"] == 1.0 and state.valid  # nothing due yet: the safe values, no event
    state.receive(*ecu_frame(iface, "ECU_Engine", ThrottleCmd=50, IG_In=1, Fuel_cut=0, MotorTorqueCmd=80), 0.01)
    state.receive(*ecu_frame(iface, "ECU_Driveline", ClutchCmd=100, GearCmd=3), 0.01)
    c = state.commands(0.02)
    assert (c["ACCkaido"], c["IG_In"], c["Fuel_cut"], c["Tq_Ref"], c["shift_p"]) == (50.0, 1.0, 0.0, 80.0, 3.0)
    assert state.valid
    # the engine message stops: after its 50 ms timeout its commands take their safe defaults
    state.receive(*ecu_frame(iface, "ECU_Driveline", ClutchCmd=100, GearCmd=3), 0.05)
    c = state.commands(0.07)
    assert (c["ACCkaido"], c["Fuel_cut"], c["Tq_Ref"], c["CL_q_1"]) == (0.0, 1.0, 0.0, 100.0)
    assert not state.valid and {(e.port, e.cause) for e in state.events} >= {("ACCkaido", "timeout"),
                                                                             ("Tq_Ref", "timeout")}
    assert all(e.time_s == 0.07 for e in state.events)
    # garbage (a frame too short to decode): the gear is held, the clutch opens
    state.receive(iface.database.get_message_by_name("ECU_Driveline").frame_id, b"\x01", 0.08)
    c = state.commands(0.08)
    assert c["shift_p"] == 3.0 and c["CL_q_1"] == 0.0
    assert ("shift_p", "undecodable frame") in {(e.port, e.cause) for e in state.events}
    # a value beyond the interface's limits (the DBC allows up to 65000 N, the TOML here 40000)
    doc = default_toml("parallel").replace('signal = "BrakeCmd"\nscale = 1.0\noffset = 0.0\nmin = 0\nmax = 65000',
                                           'signal = "BrakeCmd"\nscale = 1.0\noffset = 0.0\nmin = 0\nmax = 40000')
    import tomllib

    from hdhils.hil.defaults import default_database
    from hdhils.hil.interface import parse_interface

    limited = CommandState(parse_interface(tomllib.loads(doc), "t.toml", default_database("parallel")))
    limited.receive(*ecu_frame(iface, "ECU_Driveline", BrakeCmd=50000, GearCmd=2), 0.0)
    assert limited.commands(0.0)["BR_TQ_N"] == 0.0 and limited.events[0].cause == "out of limits"
    limited.receive(*ecu_frame(iface, "ECU_Driveline", BrakeCmd=3000, GearCmd=2), 0.01)
    assert limited.commands(0.01)["BR_TQ_N"] == 3000.0 and limited.events[-1].cause == "recovered"


def test_level_tuning_scale_and_offset(tmp_path):
    """model value = scale x bus value + offset (from the ECU); bus value = (model - offset) / scale."""
    dbc = tmp_path / "v.dbc"
    dbc.write_text(default_dbc("parallel"))
    binding = 'port = "ACCkaido"\nsignal = "ThrottleCmd"\nscale = {}\noffset = {}'
    text = default_toml("parallel", "v.dbc").replace(binding.format(1.0, 0.0), binding.format(0.5, 10.0))
    path = tmp_path / "v.toml"
    path.write_text(text)
    iface = load_interface(path)
    state = CommandState(iface)
    state.receive(*ecu_frame(iface, "ECU_Engine", ThrottleCmd=60), 0.0)
    assert state.commands(0.0)["ACCkaido"] == pytest.approx(0.5 * 60 + 10)


@pytest.mark.parametrize("edit, words", [
    (('port = "ACCkaido"', 'port = "Throttle"'), "from_ecu[0]: port 'Throttle' is not an input of the parallel model"),
    (('signal = "ThrottleCmd"', 'signal = "Nope"'), "from_ecu[0]: signal 'Nope' is not in the DBC"),
    (('model = "parallel"', 'model = "hybrid"'), "model: expected 'parallel' or 'series'"),
    (('dbc = "default"', 'dbc = "none.dbc"'), "none.dbc does not exist"),
    (("timeout_ms = 50", "timeout_ms = \"soon\""), "timeout_ms: expected a finite number"),
    (('port = "Speed_Out"', 'port = "ACCkaido"'), "to_ecu[2]: port 'ACCkaido' is not an output of the parallel model"),
])
def test_bad_interfaces_are_named(tmp_path, edit, words):
    path = tmp_path / "i.toml"
    path.write_text(default_toml("parallel").replace(*edit, 1))
    with pytest.raises(HdhilsError, match=words.replace("[", r"\[").replace("(", r"\(")):
        load_interface(path)


def test_a_malformed_dbc_is_named(tmp_path):
    (tmp_path / "bad.dbc").write_text('VERSION ""\nBO_ abc\n')
    path = tmp_path / "i.toml"
    path.write_text(default_toml("parallel", "bad.dbc"))
    with pytest.raises(HdhilsError, match=r"bad.dbc: expected a DBC file, .*line 2"):
        load_interface(path)
    # a DBC that parses but lacks the interface's messages: named by the interface's entry
    (tmp_path / "bad.dbc").write_text("BO_ 256 HILS_Driver: 8 HILS\n")
    with pytest.raises(HdhilsError, match=r"i.toml: messages.HILS_Powertrain: no such message in the DBC"):
        load_interface(path)


def test_a_29_bit_message_of_a_dbc_goes_as_an_extended_frame(tmp_path):
    """A DBC's 0x18FF0100 is sent with a 29-bit identifier (python-can refuses it as an 11-bit
    one: "Normal arbitration IDs must be less than 2^11") and read back by its identifier."""
    # a DBC writes a 29-bit identifier with bit 31 set: 0x18FF0100 | 0x80000000 = 2566848768
    dbc = default_dbc("parallel").replace("BO_ 256 HILS_Driver: 8 HILS", "BO_ 2566848768 HILS_Driver: 8 HILS")
    (tmp_path / "v.dbc").write_text(dbc)
    (tmp_path / "v.toml").write_text(default_toml("parallel", "v.dbc"))
    iface = load_interface(tmp_path / "v.toml")
    values = {b.port: 0.0 for b in iface.to_ecu} | {"Speed_Out": 42.37}
    got = {iface.message_name(msg.arbitration_id, msg.is_extended_id): msg
           for msg in sent_to_ecu(iface, values, "hdhils-29")}
    driver = got["HILS_Driver"]
    assert driver.is_extended_id and driver.arbitration_id == 0x18FF0100
    assert not got["HILS_Powertrain"].is_extended_id and got["HILS_Powertrain"].arbitration_id == 0x101
    assert iface.message_name(0x100, False) is None  # the 11-bit 0x100 is no longer the driver's frame


def test_a_j1939_ecu_at_another_source_address_or_priority_is_read_by_its_parameter_group():
    iface = default_interface("parallel", j1939=True)
    engine = iface.database.get_message_by_name("ECU_Engine")
    assert engine.frame_id == 0x18FF1081 and engine.is_extended_frame
    other_ecu = (engine.frame_id & ~0xFF) | 0x27  # source address 0x27
    urgent = (engine.frame_id & ~(0x7 << 26)) | (3 << 26)  # priority 3
    assert iface.message_name(other_ecu, True) == iface.message_name(urgent, True) == "ECU_Engine"
    assert iface.message_name(engine.frame_id, False) is None  # an 11-bit frame of that number is not it
    state = CommandState(iface)
    state.receive(other_ecu, engine.encode({s.name: 0 for s in engine.signals} | {"ThrottleCmd": 37.5}), 0.0, True)
    assert state.commands(0.0)["ACCkaido"] == pytest.approx(37.5)


@pytest.mark.parametrize("line, edited, words", [
    (' SG_ ThrottleCmd : 0|16@1+ (0.01,0.0) [0|100]', ' SG_ ThrottleCmd : 0|16@1+ (0,0.0) [0|100]',
     "from_ecu[0]: signal 'ThrottleCmd': the DBC's scale is 0"),
    (' SG_ ThrottleCmd : 0|16@1+ (0.01,0.0) [0|100]', ' SG_ ThrottleCmd : 0|16@1+ (0.01,200.0) [0|100]',
     "from_ecu[0]: signal 'ThrottleCmd' carries 200 .. 855.35 (its bits, scale and offset, and the binding's), "
     "outside min-max 0 .. 100"),
    (' SG_ ThrottleCmd : 0|16@1+', ' SG_ Mux M : 63|1@1+ (1,0) [0|1] "" HILS\n SG_ ThrottleCmd m0 : 0|16@1+',
     "its message ECU_Engine is multiplexed"),
])
def test_a_dbc_that_would_fail_at_run_time_is_refused_at_load(tmp_path, line, edited, words):
    dbc = default_dbc("parallel").replace("\r\n", "\n")
    assert line in dbc
    (tmp_path / "v.dbc").write_text(dbc.replace(line, edited))
    (tmp_path / "v.toml").write_text(default_toml("parallel", "v.dbc"))
    with pytest.raises(HdhilsError, match=re.escape(words)):
        load_interface(tmp_path / "v.toml")


def test_a_value_beyond_what_a_signal_carries_is_sent_at_its_end(tmp_path):
    """A DBC signal of 8 bits at 1 km/h per bit and the DBC editors' [0|0] (no limits): 300 km/h
    goes as 255, not as cantools' OverflowError in the middle of a run; a signal with limits at
    them; an ECU's command beyond its bits (the emulator's) at what the bits carry, 655.35 %."""
    dbc = default_dbc("parallel").replace(' SG_ VehicleSpeed : 32|16@1+ (0.01,0.0) [0|655]',
                                          ' SG_ VehicleSpeed : 32|8@1+ (1,0) [0|0]')
    (tmp_path / "v.dbc").write_text(dbc)
    (tmp_path / "v.toml").write_text(default_toml("parallel", "v.dbc"))
    iface = load_interface(tmp_path / "v.toml")
    frames = iface.encode({b.port: 0.0 for b in iface.to_ecu} | {"Speed_Out": 300.0, "v_ref_kmh": 700.0})
    driver = iface.database.get_message_by_name("HILS_Driver")
    decoded = driver.decode(next(f.data for f in frames if f.frame_id == driver.frame_id))
    assert decoded["VehicleSpeed"] == 255 and decoded["RefSpeed"] == 655  # its DBC limits [0|655]
    commands = {b.port: 0.0 for b in iface.from_ecu} | {"ACCkaido": 1e6}
    engine = iface.database.get_message_by_name("ECU_Engine")
    sent = next(f.data for f in iface.encode(commands, "from_ecu") if f.frame_id == engine.frame_id)
    assert engine.decode(sent)["ThrottleCmd"] == pytest.approx(655.35)


def test_the_bus_takes_its_settings_from_the_command_line_alone(tmp_path, monkeypatch):
    """python-can's environment (CAN_CONFIG, ~/.canrc) only with --can-config env; a file of its
    format only when named: a receive_own_messages there made the HILS's frames come back."""
    from hdhils.hil.bus import open_bus

    monkeypatch.setenv("CAN_CONFIG", '{"receive_own_messages": true}')

    def echoes(**config) -> bool:
        with open_bus("virtual", f"hdhils-config-{len(config)}-{config.get('config')}", **config) as bus:
            send(bus, [(0x123, b"\x01")])
            return bus.recv(timeout=0.05) is not None

    assert not echoes() and echoes(config="env")
    monkeypatch.delenv("CAN_CONFIG")
    (tmp_path / "can.ini").write_text("[default]\nreceive_own_messages = True\n")
    assert echoes(config=str(tmp_path / "can.ini"))
    (tmp_path / "bad.ini").write_text("[other]\nbitrate = 500000\n")
    for path, words in ((tmp_path / "bad.ini", "expected a [default] section (python-can's format), found other"),
                        (tmp_path / "none.ini", "no such file (or give 'env'")):
        with pytest.raises(HdhilsError, match=re.escape(f"--can-config {path}: {words}")):
            open_bus("virtual", "hdhils-config-bad", config=str(path))


class _Log:
    """What a HILS side logs, kept in memory (the PieceLog's calls)."""

    def __init__(self):
        self.frames, self.rows = [], []

    def tick(self, t):
        pass

    def add_frames(self, t, direction, frames):
        self.frames += [(t, direction, f) for f in frames]

    def add(self, group, t, values):
        self.rows.append((group, t, values))

    def add_event(self, t, text):
        pass


def test_received_frames_are_logged_at_their_arrival_and_commands_with_their_age():
    """Frames the ECU sends 2 ms apart between two frame starts of a real-time run: each logged at
    its arrival on the run's clock (bus timestamps; before, all at the next frame's start), in
    order and at least 2 ms apart; the commands logged with the age of the frame they come from."""
    import time

    from hdhils.hil.loop import HilsSide

    iface = default_interface("parallel")
    values = {b.port: 0.0 for b in iface.to_ecu}
    log = _Log()
    with can.Bus(interface="virtual", channel="hdhils-arrival", receive_own_messages=False) as hils, \
            can.Bus(interface="virtual", channel="hdhils-arrival") as ecu:
        side = HilsSide(iface, hils, CommandState(iface), frame_s=0.05, realtime=True, log=log, log_every=1)
        side(0.0, values)
        engine = ecu_frame(iface, "ECU_Engine", ThrottleCmd=10)
        for _ in range(4):
            send(ecu, [engine])
            time.sleep(0.002)
        side(0.05, values)
    arrivals = [t for t, direction, _ in log.frames if direction == 0]
    assert len(arrivals) == 4 and all(0.0 < t < 0.05 for t in arrivals), arrivals
    assert np.all(np.diff(arrivals) >= 0.0019), arrivals
    ages = [values for group, t, values in log.rows if group == "commands" and t == 0.05][0]
    assert ages["age_ms_ECU_Engine"] == pytest.approx((0.05 - arrivals[-1]) * 1000.0)
    assert np.isnan(ages["age_ms_ECU_Driveline"])  # no frame of it yet


def can_fd(frame_id: int) -> str:
    """DBC text making message ``frame_id`` a CAN FD one (VFrameFormat StandardCAN_FD, as cantools reads it)."""
    return ('BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN","reserved","J1939PG","reserved","reserved",'
            '"reserved","reserved","reserved","reserved","reserved","reserved","reserved","reserved","StandardCAN_FD",'
            f'"ExtendedCAN_FD";\nBA_DEF_DEF_ "VFrameFormat" "StandardCAN";\nBA_ "VFrameFormat" BO_ {frame_id} 14;\n')


def test_a_can_fd_message_of_the_dbc_goes_as_an_fd_frame(tmp_path):
    dbc = default_dbc("parallel").replace("\r\n", "\n") + can_fd(256)
    (tmp_path / "v.dbc").write_text(dbc)
    (tmp_path / "v.toml").write_text(default_toml("parallel", "v.dbc"))
    iface = load_interface(tmp_path / "v.toml")
    with can.Bus(interface="virtual", channel="hdhils-fd", receive_own_messages=False, protocol=can.CanProtocol.CAN_FD) \
            as hils, can.Bus(interface="virtual", channel="hdhils-fd", protocol=can.CanProtocol.CAN_FD) as ecu:
        send(hils, iface.encode({b.port: 0.0 for b in iface.to_ecu}))
        got = {iface.message_name(m.arbitration_id, m.is_extended_id): m
               for m in (ecu.recv(timeout=1.0) for _ in iface.messages("to_ecu"))}
    assert got["HILS_Driver"].is_fd and got["HILS_Driver"].bitrate_switch and not got["HILS_Motor"].is_fd
