"""The default interface of each model: a DBC (built with cantools) and the TOML that binds its
signals to the Table 2 / 3 ports, covering every signal the reference ECU model reads and every
command it gives (:mod:`hdhils.control.ecu_parallel`, :mod:`hdhils.control.ecu_series`).

The HILS sends the model's state every 10 ms (sender ``HILS``); the ECU answers with its commands
every 10 ms (sender ``ECU``), each command with its limits, a safe default and a 50 ms timeout. The
driver model's demand travels as ``accelerator_pct`` and ``brake_pct`` (the pedals of
:mod:`hdhils.control.pedals`) and its reference speed as ``v_ref_kmh``: Table 2 / 3 name no driver
ports; ``twist_rate_rad_s`` is the drive shaft's twist rate that the reference ECU's active damping
reads; ``shift_p_in`` is Table 2's shift pattern input (an MT's or AT's gear positions, a record's),
with ``shift_pattern`` 1 when the run has one (:func:`hdhils.sim.parallel_sils.pattern_ports`).

Two variants of the same messages and signals: 11-bit identifiers (``dbc = "default"``), and
J1939's 29-bit ones (``dbc = "default-j1939"``, :data:`J1939`), as a heavy-duty ECU speaks: each
message a proprietary-B parameter group (PGN 0xFF00 + n, priority 6), the HILS at source address
0x80 and the ECU at 0x81 (self-configurable addresses, 128-247 in J1939-81: a lab sets its ECU's
own in its DBC). A received J1939 frame is matched by its parameter group, whatever its priority
and source address (:meth:`hdhils.hil.interface.Interface.message_name`).
"""
from __future__ import annotations

from dataclasses import dataclass

PERIOD_MS, TIMEOUT_MS = 10, 50
HOLD = "hold"  # fail release keeps the last valid value (the gear)


@dataclass(frozen=True)
class Sig:
    """One signal: its DBC name, the port it carries, ``length`` bits little-endian at ``factor``
    per bit, placed after the message's previous signal."""
    name: str
    port: str
    unit: str
    factor: float
    minimum: float
    maximum: float
    signed: bool = False
    default: float | str | None = None  # commands only: the safe default (or HOLD)
    initial: float | None = None  # with HOLD: the value before any valid one
    length: int = 16


def switch(name: str, default: float) -> Sig:
    """An ON/OFF command of one bit."""
    return Sig(name, name, "", 1, 0, 1, default=default, length=1)


def driver_message(speed_port: str):
    """The driver model's frame, the same for both models but for the name of the vehicle speed."""
    return ("HILS_Driver", 0x100, "HILS", [Sig("AccelPedal", "accelerator_pct", "%", 0.01, 0, 100),
                                           Sig("BrakePedal", "brake_pct", "%", 0.01, 0, 100),
                                           Sig("VehicleSpeed", speed_port, "km/h", 0.01, 0, 655),
                                           Sig("RefSpeed", "v_ref_kmh", "km/h", 0.01, 0, 655)])


# (message, frame id, sender, signals) in 8-byte frames. Safe defaults: no torque, clutch open,
# motor off (mode 0), ignition off and fuel cut, exhaust brake off, the gear held
PARALLEL = [
    driver_message("Speed_Out"),
    ("HILS_Powertrain", 0x101, "HILS", [Sig("EngineSpeed", "Ne_out", "r/min", 0.25, 0, 16000),
                                        Sig("InputSpeed", "Ni_rpm", "r/min", 0.25, -8000, 8000, True),
                                        Sig("OutputSpeed", "No_rpm", "r/min", 0.25, -8000, 8000, True),
                                        Sig("EngineTorque", "Eng_Tq", "Nm", 0.1, -3000, 3000, True)]),
    ("HILS_Motor", 0x102, "HILS", [Sig("MotorSpeed", "Motor_Rev", "r/min", 0.5, -16000, 16000, True),
                                   Sig("MotorDriveMax", "MotorDriveTqMax", "Nm", 0.1, 0, 6000),
                                   Sig("MotorRegenMax", "MotorRegenTqMax", "Nm", 0.1, 0, 6000),
                                   Sig("SOC", "RESS_SOC", "%", 0.01, 0, 100)]),
    ("HILS_RESS", 0x103, "HILS", [Sig("RESSVoltage", "RESS_Voltage", "V", 0.1, 0, 6000),
                                  Sig("RESSCurrent", "RESS_Current", "A", 0.1, -3000, 3000, True),
                                  Sig("GearPosition", "shift_p", "", 1, 0, 20),
                                  Sig("ShaftTwistRate", "twist_rate_rad_s", "rad/s", 0.001, -32, 32, True)]),
    ("HILS_Shift", 0x104, "HILS", [Sig("ShiftPattern", "shift_p_in", "", 1, -1, 20, True, length=8),
                                   Sig("ShiftPatternOn", "shift_pattern", "", 1, 0, 1, length=1)]),
    ("ECU_Engine", 0x200, "ECU", [Sig("ThrottleCmd", "ACCkaido", "%", 0.01, 0, 100, default=0.0),
                                  Sig("RevDemand", "Rev_demand", "r/min", 0.25, 0, 16000, default=0.0),
                                  Sig("MotorTorqueCmd", "Tq_Ref", "Nm", 0.1, -3000, 3000, True, default=0.0),
                                  switch("IG_In", 0.0), switch("ST_In", 0.0), switch("Fuel_cut", 1.0),
                                  switch("Rev_control_demand", 0.0), switch("EXHB_In", 0.0)]),
    ("ECU_Driveline", 0x201, "ECU", [Sig("ClutchCmd", "CL_q_1", "%", 0.01, 0, 100, default=0.0),
                                     Sig("BrakeCmd", "BR_TQ_N", "N", 1.0, 0, 65000, default=0.0),
                                     Sig("GearCmd", "shift_p", "", 1, 0, 20, default=HOLD, initial=2.0),
                                     Sig("MotorMode", "Reduction_ON", "", 1, 0, 3, default=0.0)]),
]

SERIES = [
    driver_message("Vehicle_Speed"),
    ("HILS_Powertrain", 0x101, "HILS", [Sig("EngineSpeed", "Eng_Ne", "r/min", 0.25, 0, 16000),
                                        Sig("GeneratorSpeed", "Gen_speed", "r/min", 0.5, -16000, 16000, True),
                                        Sig("MotorSpeed", "Motor_Speed", "r/min", 0.5, -16000, 16000, True),
                                        Sig("SOC", "RESS_SOC", "%", 0.01, 0, 100)]),
    ("HILS_Motor", 0x102, "HILS", [Sig("MotorDriveMax", "MotorDriveTqMax", "Nm", 0.1, 0, 6000),
                                   Sig("MotorRegenMax", "MotorRegenTqMax", "Nm", 0.1, 0, 6000),
                                   Sig("ShaftTwistRate", "twist_rate_rad_s", "rad/s", 0.001, -32, 32, True)]),
    ("HILS_RESS", 0x103, "HILS", [Sig("RESSVoltage", "RESS_Voltage", "V", 0.1, 0, 6000),
                                  Sig("RESSCurrent", "RESS_Current", "A", 0.1, -3000, 3000, True)]),
    ("ECU_Engine", 0x200, "ECU", [Sig("RevDemand", "Rev_demand", "r/min", 0.25, 0, 16000, default=0.0),
                                  Sig("GenPowerCmd", "ECU_ref_Power", "kW", 0.01, -300, 300, True, default=0.0),
                                  Sig("GenSpeedCmd", "Gen_ref_rev", "r/min", 0.5, 0, 16000, default=0.0),
                                  switch("Keyon_In", 0.0), switch("Fuel_cut", 1.0), switch("Rev_control_demand", 0.0),
                                  switch("Engine_Start_active", 0.0), switch("EXHB_In", 0.0)]),
    ("ECU_Drive", 0x201, "ECU", [Sig("MotorTorqueCmd", "ECU_Tq_ref_In", "Nm", 0.1, -3000, 3000, True, default=0.0),
                                 Sig("BrakeCmd", "BR_TQ_In", "N", 1.0, 0, 65000, default=0.0),
                                 Sig("MotorMode", "Reduction_ON", "", 1, 0, 3, default=0.0)]),
]
MESSAGES = {"parallel": PARALLEL, "series": SERIES}
# the J1939 identifiers: priority 6, PGN 0xFF00 + n (proprietary B), the sender's source address
J1939 = {"priority": 6, "HILS": (0x00, 0x80), "ECU": (0x10, 0x81)}  # sender: (first group extension, address)


def j1939_id(sender: str, k: int) -> int:
    """The 29-bit identifier of the sender's ``k``-th message (J1939: priority, PGN, source address)."""
    extension, address = J1939[sender]
    return J1939["priority"] << 26 | 0xFF << 16 | (extension + k) << 8 | address


def default_database(model: str, j1939: bool = False):
    """The default DBC of ``model`` as a cantools database: 11-bit identifiers, or (``j1939``)
    J1939's 29-bit ones."""
    from cantools.database import Database, Message, Node, Signal
    from cantools.database.can.formats.dbc import DbcSpecifics
    from cantools.database.can.formats.dbc.dbc_loader import ATTRIBUTE_DEFINITION_VFRAMEFORMAT
    from cantools.database.conversion import LinearConversion

    messages, count = [], {"HILS": 0, "ECU": 0}
    for name, frame_id, sender, signals in MESSAGES[model]:
        starts = [sum(x.length for x in signals[:k]) for k in range(len(signals))]
        built = [Signal(s.name, start, s.length, "little_endian", s.signed,
                        conversion=LinearConversion(s.factor, 0.0, is_float=False),
                        minimum=s.minimum, maximum=s.maximum, unit=s.unit or None,
                        receivers=["ECU" if sender == "HILS" else "HILS"])
                 for start, s in zip(starts, signals)]
        if j1939:
            frame_id = j1939_id(sender, count[sender])
            count[sender] += 1
        messages.append(Message(frame_id, name, 8, built, senders=[sender], cycle_time=PERIOD_MS,
                                is_extended_frame=j1939, protocol="j1939" if j1939 else None))
    # the DBC names a J1939 message's format (VFrameFormat J1939PG), so that cantools reads it back as one
    specifics = DbcSpecifics(attribute_definitions={"VFrameFormat": ATTRIBUTE_DEFINITION_VFRAMEFORMAT}) \
        if j1939 else None
    return Database(messages, [Node("HILS"), Node("ECU")], dbc_specifics=specifics)


def default_dbc(model: str, j1939: bool = False) -> str:
    return default_database(model, j1939).as_dbc_string()


def default_toml(model: str, dbc: str | None = None, j1939: bool = False) -> str:
    """The interface TOML of ``model`` (``dbc``: the DBC file it names; else the built-in one, of
    J1939's identifiers with ``j1939``)."""
    lines = [f"# hdhils interface conversion model (Kokujikan No. 281, Ch.1 §9) for the {model} HEV model:",
             "# each DBC signal bound to a Table 2 / 3 port; model value = scale x bus value + offset.",
             f'model = "{model}"', f'dbc = "{dbc or ("default-j1939" if j1939 else "default")}"', ""]
    for name, _, sender, signals in MESSAGES[model]:
        lines += [f"[messages.{name}]", f"period_ms = {PERIOD_MS}", ""]
    for name, _, sender, signals in MESSAGES[model]:
        for s in signals:
            lines += ["[[to_ecu]]" if sender == "HILS" else "[[from_ecu]]", f'port = "{s.port}"',
                      f'signal = "{s.name}"', "scale = 1.0", "offset = 0.0"]
            if sender == "ECU":
                default = f'"{s.default}"' if isinstance(s.default, str) else f"{s.default:g}"
                lines += [f"min = {s.minimum:g}", f"max = {s.maximum:g}", f"default = {default}",
                          f"timeout_ms = {TIMEOUT_MS}"]
                if s.initial is not None:
                    lines.append(f"initial = {s.initial:g}")
            lines.append("")
    return "\n".join(lines)
