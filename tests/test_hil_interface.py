"""The interface conversion model (Ch.1 §9, hdhils.hil.interface): DBC signals bound to the Table 2 /
3 ports, level tuning and fail release, over python-can's virtual bus (one process, no network)."""
import can
import pytest

from hdhils.errors import HdhilsError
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


def test_a_frame_round_trip_over_the_virtual_bus():
    iface = default_interface("parallel")
    values = {b.port: 0.0 for b in iface.to_ecu} | {"Speed_Out": 42.37, "Ne_out": 1234.5, "Eng_Tq": -56.7,
                                                   "RESS_Current": 123.4, "shift_p": 4}
    with can.Bus(interface="virtual", channel="hdhils-test", receive_own_messages=False) as hils, \
            can.Bus(interface="virtual", channel="hdhils-test") as ecu:
        for frame_id, data in iface.encode(values):
            hils.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
        got = {}
        for _ in iface.messages("to_ecu"):
            msg = ecu.recv(timeout=1.0)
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
