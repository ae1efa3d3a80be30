"""The interface conversion model (Kokujikan No. 281, Ch.1 §9: "level tuning of the signal and the
fail release correspondence ... by using a unique interface conversion model"): a TOML file that
binds the signals of a DBC (read with cantools) to the ports of Table 2 / Table 3.

    model = "parallel"
    dbc = "vehicle.dbc"            # beside this file; "default": hdhils's (hdhils.hil.defaults)

    [messages.HILS_Driver]
    period_ms = 10                 # how often the HILS sends it (to_ecu) or expects it (from_ecu)

    [[to_ecu]]                     # model -> ECU: a Table 2 / 3 output, or the driver model's
    port = "Speed_Out"             #   accelerator_pct, brake_pct, v_ref_kmh
    signal = "VehicleSpeed"        # bus value = (model value - offset) / scale
    scale = 1.0
    offset = 0.0

    [[from_ecu]]                   # ECU -> model: a Table 2 / 3 input
    port = "ACCkaido"
    signal = "ThrottleCmd"         # model value = scale x bus value + offset
    min = 0.0                      # beyond the limits: fail release
    max = 100.0
    default = 0.0                  # the safe value, or "hold" (the last valid one; "initial" before any)
    timeout_ms = 50                # no frame for longer: fail release

Fail release (:class:`CommandState`): a command whose message is missing beyond its timeout, whose
value is outside its limits, whose frame cannot be decoded, or that comes from an ECU whose
answers lag the frames beyond the latency limit (:mod:`hdhils.hil.loop`) takes its safe default; each onset
and each recovery is an event (time, port, signal, cause), and a run with any event is invalid.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from hdhils.errors import HdhilsError

# ports to the ECU that Table 2 / 3 do not have: the driver model's pedals and reference speed, and the
# drive shaft's twist rate the reference ECU's active damping reads (an actual ECU has its own sensors)
DRIVER_PORTS = ("accelerator_pct", "brake_pct", "v_ref_kmh", "twist_rate_rad_s")
# the parallel model's gear pattern (shift_p_in, "inputting shift pattern" among its inputs; with
# shift_pattern 1 when a run has one), which the HILS tells the ECU (hdhils.sim.parallel_sils.pattern_ports)
PATTERN_PORTS = ("shift_p_in", "shift_pattern")
HOLD = "hold"


class Frame(NamedTuple):
    """A CAN frame as the DBC's message makes it: its identifier, 29-bit (``extended``) or 11-bit,
    and CAN FD where the DBC says so."""
    frame_id: int
    data: bytes
    extended: bool = False
    fd: bool = False


def j1939_pgn(frame_id: int) -> int:
    """The parameter group number of a 29-bit J1939 identifier (priority and source address
    dropped; a PDU1 format's destination address too)."""
    pdu_format, pdu_specific = (frame_id >> 16) & 0xFF, (frame_id >> 8) & 0xFF
    return ((frame_id >> 16) & 0x300) << 8 | pdu_format << 8 | (pdu_specific if pdu_format >= 240 else 0)


@dataclass(frozen=True)
class Binding:
    port: str
    signal: str
    message: str
    scale: float = 1.0
    offset: float = 0.0
    minimum: float = -math.inf
    maximum: float = math.inf
    default: float | str = 0.0  # a number, or HOLD
    initial: float = 0.0  # with HOLD: before any valid value
    timeout_s: float = math.inf

    def model_value(self, bus_value) -> float:
        """The level tuning: model value = scale x bus value + offset."""
        return self.scale * float(bus_value) + self.offset

    def bus_value(self, model_value) -> float:
        return (float(model_value) - self.offset) / self.scale


@dataclass(frozen=True)
class Interface:
    model: str
    source: str
    database: object  # cantools.database.can.Database
    to_ecu: tuple[Binding, ...]
    from_ecu: tuple[Binding, ...]
    periods_s: dict  # message name -> period

    def sha256(self) -> str:
        """The interface's identity: its bindings and the DBC's messages (as cantools writes them)."""
        import hashlib

        text = repr((self.model, self.to_ecu, self.from_ecu, sorted(self.periods_s.items())))
        return hashlib.sha256((text + self.database.as_dbc_string()).encode()).hexdigest()

    @property
    def data_bytes(self) -> int:
        """The longest of its messages' data (8; up to 64 with CAN FD): the log's frame width."""
        names = set(self.messages("to_ecu") + self.messages("from_ecu"))
        return max([8] + [m.length for m in self.database.messages if m.name in names]) if self.database else 8

    def messages(self, direction: str) -> list[str]:
        bindings = self.to_ecu if direction == "to_ecu" else self.from_ecu
        return list(dict.fromkeys(b.message for b in bindings))

    def encode(self, values: dict, direction: str = "to_ecu") -> list[Frame]:
        """The frames of ``direction`` for ``values`` by port. The model's own (to_ecu) are sent at
        their DBC signal's range's end when beyond it; an ECU's (from_ecu, the emulator's) go as
        given, so that the fail release sees a value beyond the limits; either within what the
        signal's bits can carry (:func:`carried_range`)."""
        frames = []
        for frame_id, extended, fd, encode, unbound, bound in self._encode_plan[direction]:
            bus = dict(unbound)
            for port, signal, scale, offset, low, high in bound:
                value = values.get(port)
                if value is None:
                    raise HdhilsError(f"{self.source}: port {port!r} (signal {signal}): no value given")
                bus[signal] = min(max((float(value) - offset) / scale, low), high)
            frames.append(Frame(frame_id, encode(bus, strict=False), extended, fd))
        return frames

    def message_name(self, frame_id: int, extended: bool = False) -> str | None:
        """The name of the DBC message a received frame is (None: not one of the DBC's): by its
        identifier and format, or, for a 29-bit frame of a J1939 DBC, by its parameter group (an
        ECU at another source address or priority)."""
        by_id, by_pgn = self._message_lookup
        name = by_id.get((frame_id, bool(extended)))
        return name if name is not None or not extended else by_pgn.get(j1939_pgn(frame_id))

    @functools.cached_property
    def _message_lookup(self) -> tuple[dict, dict]:
        by_id = {(m.frame_id, bool(m.is_extended_frame)): m.name for m in self.database.messages}
        by_pgn = {j1939_pgn(m.frame_id): m.name for m in self.database.messages
                  if m.is_extended_frame and getattr(m, "protocol", None) == "j1939"}
        return by_id, by_pgn

    @functools.cached_property
    def _encode_plan(self) -> dict:
        """Per direction, per message: its frame id, its cantools encode, its signals no port is
        bound to (sent as 0), and each bound port's signal, level tuning and range (the model's own
        clamped to the DBC signal's range, an ECU's not): worked out once, not every frame."""
        plan = {}
        for direction, bindings in (("to_ecu", self.to_ecu), ("from_ecu", self.from_ecu)):
            plan[direction] = []
            for name in self.messages(direction):
                message = self.database.get_message_by_name(name)
                bound = []
                for b in (b for b in bindings if b.message == name):
                    signal = message.get_signal_by_name(b.signal)
                    low, high = carried_range(signal)
                    if direction == "to_ecu":
                        low, high = signal_limits(signal, low, high)
                    bound.append((b.port, b.signal, b.scale, b.offset, low, high))
                plan[direction].append((message.frame_id, bool(message.is_extended_frame), bool(message.is_fd),
                                        message.encode, {s.name: 0 for s in message.signals}, tuple(bound)))
        return plan

    @functools.cached_property
    def decode_plan(self) -> dict:
        """Per name of the model's messages (to_ecu): the message's cantools decode and each bound
        port's (port, signal, scale, offset), for an ECU reading them (the emulator)."""
        plan = {}
        for name in self.messages("to_ecu"):
            message = self.database.get_message_by_name(name)
            plan[name] = (message.decode, tuple((b.port, b.signal, b.scale, b.offset)
                                                for b in self.to_ecu if b.message == name))
        return plan


def carried_range(signal) -> tuple[float, float]:
    """The physical values a DBC signal's bits can carry (its raw range through scale and offset;
    a float signal: unbounded)."""
    if signal.is_float:
        return -math.inf, math.inf
    raw = (-(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1) if signal.is_signed else \
        (0, (1 << signal.length) - 1)
    ends = sorted(signal.scale * r + signal.offset for r in raw)
    return ends[0], ends[1]


def signal_limits(signal, low: float, high: float) -> tuple[float, float]:
    """The DBC signal's own [minimum|maximum] within ``low`` .. ``high`` (what it can carry); a
    DBC's ``[0|0]`` says "no limits", as DBC editors write it."""
    minimum, maximum = signal.minimum, signal.maximum
    if minimum is None or maximum is None or minimum == maximum == 0:
        return low, high
    return max(low, minimum), min(high, maximum)


def _number(where: str, key: str, value, default=None):
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise HdhilsError(f"{where}: {key}: expected a finite number, found {value!r}")
    return float(value)


def load_interface(path) -> Interface:
    """The interface of a TOML file and the DBC it names, checked against the model's ports."""
    import tomllib

    from hdhils.fileio import read_text

    path = Path(path)
    try:
        doc = tomllib.loads(read_text(path, "TOML"))
    except tomllib.TOMLDecodeError as e:
        raise HdhilsError(f"{path}: expected TOML, {e}") from None
    model = doc.get("model")
    if model not in ("parallel", "series"):
        raise HdhilsError(f"{path}: model: expected 'parallel' or 'series', found {model!r}")
    dbc = doc.get("dbc", "default")
    return parse_interface(doc, str(path), _database(model, dbc, path))


def default_interface(model: str, j1939: bool = False) -> Interface:
    """hdhils's default interface of ``model`` (:mod:`hdhils.hil.defaults`), of 11-bit
    identifiers or (``j1939``) J1939's 29-bit ones."""
    import tomllib

    from hdhils.hil.defaults import default_database, default_toml

    return parse_interface(tomllib.loads(default_toml(model, j1939=j1939)),
                           f"the default {model} {'J1939 ' if j1939 else ''}interface", default_database(model, j1939))


DEFAULT_NAMES = {"default": False, "default-j1939": True}  # --interface NAME, dbc = "NAME": the built-in ones


def interface_for(model: str, path=None) -> Interface:
    """The interface of the file ``path`` (hdhils's default for ``model`` without one, or of the
    name ``default`` / ``default-j1939``), refused if it is another model's."""
    if path is None or str(path) in DEFAULT_NAMES:
        interface = default_interface(model, DEFAULT_NAMES.get(str(path), False))
    else:
        interface = load_interface(path)
    if interface.model != model:
        raise HdhilsError(f"{path}: an interface of the {interface.model} model; the vehicle is {model}")
    return interface


def _database(model: str, dbc: str, path: Path):
    import cantools

    if dbc in DEFAULT_NAMES:
        from hdhils.hil.defaults import default_database

        return default_database(model, DEFAULT_NAMES[dbc])
    file = path.parent / dbc
    try:
        return cantools.database.load_file(str(file), database_format="dbc")
    except FileNotFoundError:
        raise HdhilsError(f"{path}: dbc: {file} does not exist") from None
    except Exception as e:  # cantools raises its parser's own errors, all user mistakes in the file
        raise HdhilsError(f"{file}: expected a DBC file, {str(e).splitlines()[0]}") from None


def parse_interface(doc: dict, source: str, database, *, signals: dict | None = None,
                    where_signals: str = "the DBC", directions: dict | None = None) -> Interface:
    """The interface of ``doc`` over the DBC ``database``; or, with ``signals`` (name -> its
    "message") in place of a DBC, over another carrier's signals (an FMU's variables,
    :mod:`hdhils.fmi.ecu`), each direction's signals in its message of ``directions``."""
    from hdhils.sim.signals import signals as model_signals

    model = doc["model"]
    ports = {(s.key, s.direction) for s in model_signals(model)}
    signal_message = signals if signals is not None else \
        {s.name: m.name for m in database.messages for s in m.signals}
    periods = {}
    for name, table in (doc.get("messages") or {}).items():
        if database is None or name not in {m.name for m in database.messages}:
            raise HdhilsError(f"{source}: messages.{name}: no such message in the DBC")
        periods[name] = _number(f"{source}: messages.{name}", "period_ms", table.get("period_ms"), 10.0) / 1000.0
    state_ports, frame_inputs = frame_ports(model)
    out = {}
    for direction, kind in (("to_ecu", "output"), ("from_ecu", "input")):
        bindings = []
        for k, entry in enumerate(doc.get(direction) or []):
            where = f"{source}: {direction}[{k}]"
            port, signal = entry.get("port"), entry.get("signal")
            extra = DRIVER_PORTS + (PATTERN_PORTS if model == "parallel" else ()) if direction == "to_ecu" else ()
            if (port, kind) not in ports and port not in extra:
                also = f" or a port of the driver or the gear pattern ({', '.join(extra)})" if extra else ""
                raise HdhilsError(f"{where}: port {port!r} is not an {kind} of the {model} model (hdhils signals "
                                  f"{model}){also}")
            if direction == "to_ecu" and port not in state_ports:
                raise HdhilsError(f"{where}: port {port!r}: an output the {model} model derives after the run; the "
                                  "HILS cannot send it frame by frame")
            if direction == "from_ecu" and port not in frame_inputs:
                raise HdhilsError(f"{where}: port {port!r}: an input the {model} model holds for the run (an option "
                                  f"of the run); an ECU commands frame by frame: {', '.join(frame_inputs)}")
            if signal not in signal_message:
                raise HdhilsError(f"{where}: signal {signal!r} is not in {where_signals}")
            if directions is not None and signal_message[signal] != directions[direction]:
                raise HdhilsError(f"{where}: signal {signal!r} is one of {where_signals} but not among its "
                                  f"{directions[direction]}")
            scale = _number(where, "scale", entry.get("scale"), 1.0)
            if scale == 0.0:
                raise HdhilsError(f"{where}: scale: expected a number other than 0, found 0")
            default = entry.get("default", 0.0)
            if default != HOLD:
                default = _number(where, "default", default)
            binding = Binding(port, signal, signal_message[signal], scale, _number(where, "offset", entry.get("offset"),
                                                                                    0.0),
                              _number(where, "min", entry.get("min"), -math.inf),
                              _number(where, "max", entry.get("max"), math.inf), default,
                              _number(where, "initial", entry.get("initial"), 0.0),
                              _number(where, "timeout_ms", entry.get("timeout_ms"), math.inf) / 1000.0)
            if binding.minimum > binding.maximum:
                raise HdhilsError(f"{where}: min {binding.minimum:g} is above max {binding.maximum:g}")
            if database is not None:
                _check_signal(where, binding, database.get_message_by_name(binding.message), direction)
            if default != HOLD and not binding.minimum <= default <= binding.maximum:
                raise HdhilsError(f"{where}: default {default:g} is outside min-max")
            bindings.append(binding)
        out[direction] = tuple(bindings)
    missing = [p for p in frame_inputs if p not in {b.port for b in out["from_ecu"]}]
    if missing:
        raise HdhilsError(f"{source}: from_ecu: no binding for {', '.join(missing)}; the {model} model takes "
                          "every one of its frame commands from the ECU")
    both = {b.message for b in out["to_ecu"]} & {b.message for b in out["from_ecu"]}
    if both:
        raise HdhilsError(f"{source}: message {sorted(both)[0]} carries signals both ways; expected one direction")
    return Interface(model, source, database, out["to_ecu"], out["from_ecu"],
                     {m: periods.get(m, 0.01) for m in [b.message for b in out["to_ecu"] + out["from_ecu"]]})


def _check_signal(where: str, b: Binding, message, direction: str) -> None:
    """What of a DBC signal would fail at run time, refused at load: a multiplexed message (not
    supported), a scale of 0 (no value can be read or sent), a command whose limits the signal
    cannot carry (every frame would be released)."""
    signal = message.get_signal_by_name(b.signal)
    if message.is_multiplexed():
        raise HdhilsError(f"{where}: signal {b.signal!r}: its message {message.name} is multiplexed; hdhils's "
                          "interface takes messages of plain signals only")
    if signal.scale == 0:
        raise HdhilsError(f"{where}: signal {b.signal!r}: the DBC's scale is 0 (its factor in '(factor,offset)'): "
                          "no value can be carried")
    if direction == "from_ecu":
        low, high = sorted(b.model_value(v) for v in carried_range(signal))
        if high < b.minimum or low > b.maximum:
            raise HdhilsError(f"{where}: signal {b.signal!r} carries {low:g} .. {high:g} (its bits, scale and "
                              f"offset, and the binding's), outside min-max {b.minimum:g} .. {b.maximum:g}: every "
                              "command would be released")


def frame_ports(model: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(what the model sends an external ECU, the inputs it takes from it frame by frame)."""
    if model == "parallel":
        from hdhils.sim.parallel_sils import FRAME_INPUTS, STATE_PORTS
    else:
        from hdhils.sim.series_sils import FRAME_INPUTS, STATE_PORTS
    return STATE_PORTS, FRAME_INPUTS


LATE = "late answer"  # the cause of a release for an ECU whose answers lag the frames (hdhils.hil.loop)


@dataclass(frozen=True)
class Event:
    time_s: float
    port: str
    signal: str
    cause: str  # "timeout", "out of limits", "undecodable frame", "late answer", or "recovered"

    def to_json(self) -> dict:
        return {"time_s": self.time_s, "port": self.port, "signal": self.signal, "cause": self.cause}


@dataclass
class CommandState:
    """The ECU's newest commands and their fail release."""
    interface: Interface
    started_s: float = 0.0  # before a message's first frame its timeout counts from here
    received: dict = field(default_factory=dict)  # message name -> (time, decoded signals)
    last_valid: dict = field(default_factory=dict)  # port -> value
    failed: dict = field(default_factory=dict)  # port -> cause, while failed
    events: list = field(default_factory=list)
    undecodable: dict = field(default_factory=dict)  # message name -> time of its last bad frame
    fault: str | None = None  # while set, every command is released with this cause (a late ECU, a failed FMU)

    @property
    def valid(self) -> bool:
        """No command has been released to its default (a run is invalid after the first)."""
        return not self.events

    def receive(self, frame_id: int, data: bytes, time_s: float, extended: bool = False) -> None:
        """A frame from the bus; frames of other messages are ignored."""
        name = self.interface.message_name(frame_id, extended)
        if name is None or name not in self.interface.messages("from_ecu"):
            return
        message = self.interface.database.get_message_by_name(name)
        try:
            decoded = message.decode(bytes(data), decode_choices=False)
        except Exception:  # cantools' decode errors (wrong length, bad multiplexer): a frame that cannot be read
            self.undecodable[message.name] = time_s
            return
        self.undecodable.pop(message.name, None)
        self.received[message.name] = (time_s, decoded)

    def commands(self, time_s: float) -> dict:
        """Every command port's value at ``time_s``: the newest valid, or its safe default."""
        out = {}
        for b in self.interface.from_ecu:
            cause, value = self._check(b, time_s)
            if cause is None:
                self.last_valid[b.port] = value
                if b.port in self.failed:
                    del self.failed[b.port]
                    self.events.append(Event(time_s, b.port, b.signal, "recovered"))
            else:
                if cause != "waiting" and self.failed.get(b.port) != cause:
                    self.failed[b.port] = cause
                    self.events.append(Event(time_s, b.port, b.signal, cause))
                value = self.last_valid.get(b.port, b.initial) if b.default == HOLD else b.default
            out[b.port] = value
        return out

    def _check(self, b: Binding, time_s: float):
        if self.fault is not None:
            return self.fault, None
        if b.message in self.undecodable:
            return "undecodable frame", None
        got = self.received.get(b.message)
        if time_s - (self.started_s if got is None else got[0]) > b.timeout_s + 1e-9:
            return "timeout", None
        if got is None:  # not yet due: the safe value, no event
            return "waiting", None
        value = b.model_value(got[1][b.signal])
        if not b.minimum <= value <= b.maximum:
            return "out of limits", None
        return None, value
